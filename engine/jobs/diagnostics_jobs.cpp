#include "engine/nn/threads.h"
#include "engine/jobs/diagnostics_jobs.h"

#include <torch/torch.h>

#include <cmath>
#include <limits>
#include <memory>

#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/diagnostics/embedder.h"
#include "engine/diagnostics/figures.h"
#include "engine/jobs/registry.h"
#include "engine/learn/checkpoint.h"
#include "engine/plot/plot.h"

namespace reorient {
namespace {

using namespace diagnostics;

struct Session {
  std::unique_ptr<Embedder> embedder;
  json info;
  std::string label;
  json summary = json::object();
  json artifacts = json::array();
};

Session open(const DiagnosticsSource& src, RunContext& ctx) {
  nn::set_torch_threads(src.threads);
  Session s;
  if (src.analytic) {
    s.embedder = std::make_unique<AnalyticEmbedder>(src.analytic_scale, src.analytic_points);
    s.label = "analytic";
  } else if (src.untrained) {
    s.embedder = EncoderEmbedder::untrained(src.preset, src.torch_seed, src.batch_size);
    s.label = std::string("untrained ") + enum_name(src.preset);
  } else if (learn::read_checkpoint_meta(src.checkpoint).value("format", std::string()) ==
             learn::kStudentCheckpointFormat) {
    s.embedder = StudentEmbedder::from_checkpoint(src.checkpoint, src.batch_size);
    s.label = "student";
  } else {
    s.embedder = EncoderEmbedder::from_checkpoint(src.checkpoint, src.batch_size);
    s.label = "trained";
  }
  if (!src.label.empty()) s.label = src.label;
  s.info = s.embedder->describe();
  s.info["label"] = s.label;
  s.summary["embedder"] = s.info;
  s.summary["objects"] = json::object();
  ctx.log("diagnostics on " + s.info.dump());
  return s;
}

void write_json(Session& s, RunContext& ctx, const std::string& name, const json& j) {
  write_file_atomic(ctx.artifacts_dir() / name, j.dump(1));
  ctx.artifact(name);
  s.artifacts.push_back(name);
}

void write_plot(Session& s, RunContext& ctx, const std::string& name, const cv::Mat& img) {
  publish_image(ctx, Snapshot::Kind::kPlot, name, plot::encode_png(img));
  s.artifacts.push_back(name);
}

void finish(Session& s, RunContext& ctx) {
  s.summary["artifacts"] = s.artifacts;
  ctx.summary(s.summary);
  ctx.progress(1.0, "done");
}

// Runs `each(object, index)` over the objects with progress; false when asked to stop.
template <class F>
bool for_objects(const std::vector<std::string>& objects, RunContext& ctx, const char* what, F each) {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (ctx.should_stop()) return false;
    ctx.progress(static_cast<double>(i) / objects.size(), std::string(what) + " " + objects[i]);
    each(library_object(objects[i]), i);
  }
  return true;
}

double finite_max(const std::vector<std::vector<double>>& m) {
  double hi = 0;
  for (const auto& row : m)
    for (double v : row)
      if (std::isfinite(v)) hi = std::max(hi, v);
  return hi;
}

double finite_mean(const std::vector<double>& v) {
  double s = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) s += x, ++n;
  return n ? s / n : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

void DiagnosticsSource::validate_source(const std::string& path) const {
  const int sources = (!checkpoint.empty()) + untrained + analytic;
  if (sources == 0)
    throw ConfigError(path + ".checkpoint",
                      "required: give a checkpoint, or untrained: true (with preset), or analytic: true");
  if (sources > 1)
    throw ConfigError(path + ".checkpoint",
                      "give exactly one of checkpoint, untrained: true, analytic: true");
}

void run_diagnostics_sweep(const DiagSweepJobConfig& cfg, RunContext& ctx) {
  Session s = open(cfg, ctx);
  for_objects(cfg.objects, ctx, "sweep", [&](const ObjectModel& obj, std::size_t) {
    const SweepResult r = rotation_sweep(*s.embedder, obj, cfg.sweep, cfg.batch_size);
    write_json(s, ctx, "sweep_" + obj.name + ".json", r.to_json(s.info, cfg.sweep));
    write_plot(s, ctx, "sweep_" + obj.name + ".png", sweep_figure(r, s.label));
    json h = json::object();
    for (const auto& surf : r.surfaces)
      h[std::string(axis_name(surf.axis_x)) + axis_name(surf.axis_y) + "_max"] = finite_max(surf.mean);
    s.summary["objects"][obj.name] = h;
  });
  finish(s, ctx);
}

void run_diagnostics_axis_cosine(const DiagAxisCosineJobConfig& cfg, RunContext& ctx) {
  Session s = open(cfg, ctx);
  for_objects(cfg.objects, ctx, "axis cosine", [&](const ObjectModel& obj, std::size_t) {
    const AxisCosineResult r = axis_delta_cosine(*s.embedder, obj, cfg.axis_cosine, cfg.batch_size);
    write_json(s, ctx, "axis_cosine_" + obj.name + ".json", r.to_json(s.info, cfg.axis_cosine));
    write_plot(s, ctx, "axis_cosine_" + obj.name + ".png", axis_cosine_figure(r, s.label));
    double cross = 0, same = 0;
    for (int i = 0; i < 3; ++i) cross += finite_mean(r.cross[i].mean) / 3, same += finite_mean(r.same[i].mean) / 3;
    s.summary["objects"][obj.name] = {{"mean_cross_axis_cosine", number_or_null(cross)},
                                      {"mean_same_axis_adjacent_cosine", number_or_null(same)}};
  });
  finish(s, ctx);
}

void run_diagnostics_tsne(const DiagTsneJobConfig& cfg, RunContext& ctx) {
  Session s = open(cfg, ctx);
  for_objects(cfg.objects, ctx, "t-SNE", [&](const ObjectModel& obj, std::size_t i) {
    auto on_report = [&](const TsneReport& rep) {
      ctx.metric(static_cast<std::int64_t>(i) * cfg.tsne.iterations + rep.iteration,
                 "tsne_kl_" + obj.name, rep.kl);
      return !ctx.should_stop();
    };
    const RotationTsneResult r =
        rotation_tsne(*s.embedder, obj, cfg.samples, cfg.tsne, cfg.batch_size, on_report);
    write_json(s, ctx, "tsne_" + obj.name + ".json", r.to_json(s.info, cfg.samples, cfg.tsne));
    write_plot(s, ctx, "tsne_" + obj.name + ".png",
               colored_scatter(r.tsne.embedding, r.deg, r.axis,
                               {"X axis", "Y axis", "Z axis"}, 0, cfg.samples.max_degrees,
                               s.label + " " + obj.name + ": t-SNE of rotation samples",
                               "angle (deg)"));
    s.summary["objects"][obj.name] = {
        {"points", r.tsne.embedding.rows()},
        {"final_kl", r.tsne.kl.empty() ? json(nullptr) : json(r.tsne.kl.back().kl)},
        {"seconds", r.tsne.affinity_seconds + r.tsne.optimise_seconds}};
  });
  finish(s, ctx);
}

void run_diagnostics_symmetry(const DiagSymmetryJobConfig& cfg, RunContext& ctx) {
  Session s = open(cfg, ctx);
  for_objects(cfg.objects, ctx, "symmetry", [&](const ObjectModel& obj, std::size_t) {
    const SymmetryResult r = symmetry_stress(*s.embedder, obj, cfg.symmetry, cfg.batch_size);
    json j = r.to_json(s.info, cfg.symmetry);
    j["renders"] = json::array();
    // Render the top pairs, or the best one when none reaches the threshold.
    std::vector<SymmetryPair> shown(r.pairs.begin(),
                                    r.pairs.begin() + std::min<std::size_t>(cfg.render_pairs, r.pairs.size()));
    if (shown.empty() && cfg.render_pairs > 0 && std::isfinite(r.best.cosine)) shown.push_back(r.best);
    for (std::size_t k = 0; k < shown.size(); ++k) {
      const std::string name = "symmetry_" + obj.name + "_pair" + std::to_string(k) + ".png";
      write_plot(s, ctx, name, symmetry_figure(obj, shown[k], cfg.render_points, cfg.symmetry.seed));
      json pj = shown[k].to_json();
      pj["image"] = name;
      j["renders"].push_back(pj);
    }
    write_json(s, ctx, "symmetry_" + obj.name + ".json", j);
    s.summary["objects"][obj.name] = {{"pairs_above_threshold", r.above_threshold},
                                      {"best", r.best.to_json()}};
  });
  finish(s, ctx);
}

void run_diagnostics_calibration(const DiagCalibrationJobConfig& cfg, RunContext& ctx) {
  Session s = open(cfg, ctx);
  std::vector<CalibrationResult> all;
  const bool done = for_objects(cfg.objects, ctx, "calibration", [&](const ObjectModel& obj, std::size_t) {
    CalibrationResult r = calibration(*s.embedder, obj, cfg.calibration, cfg.batch_size);
    write_json(s, ctx, "calibration_" + obj.name + ".json", r.to_json(s.info, cfg.calibration));
    write_plot(s, ctx, "calibration_" + obj.name + ".png", calibration_figure({r}, s.label));
    s.summary["objects"][obj.name] = {{"r2", number_or_null(r.fit.r2)},
                                      {"slope", number_or_null(r.fit.slope)},
                                      {"pearson", number_or_null(r.pearson)},
                                      {"spearman", number_or_null(r.spearman)}};
    all.push_back(std::move(r));
  });
  if (done && all.size() > 1) write_plot(s, ctx, "calibration_all.png", calibration_figure(all, s.label));
  finish(s, ctx);
}

void register_diagnostics_kinds(JobRegistry* r) {
  r->add<DiagSweepJobConfig>(
      "diagnostics.sweep",
      "Rotation sweep surfaces: embedding distance over X-Y, Y-Z, Z-X rotation grids (JSON + heat maps)",
      run_diagnostics_sweep);
  r->add<DiagAxisCosineJobConfig>(
      "diagnostics.axis_cosine",
      "Axis-delta cosine: cross-axis and same-axis cosines of embedding displacements",
      run_diagnostics_axis_cosine);
  r->add<DiagTsneJobConfig>(
      "diagnostics.tsne",
      "Barnes-Hut t-SNE of single-axis rotation embeddings, coloured by angle, marker by axis",
      run_diagnostics_tsne);
  r->add<DiagSymmetryJobConfig>(
      "diagnostics.symmetry",
      "Symmetry stress: cross-axis rotation pairs with near-parallel displacements, with renders",
      run_diagnostics_symmetry);
  r->add<DiagCalibrationJobConfig>(
      "diagnostics.calibration",
      "Calibration: latent distance vs geodesic angle for random pairs (fit, R2, Pearson, Spearman)",
      run_diagnostics_calibration);
}

}  // namespace reorient
