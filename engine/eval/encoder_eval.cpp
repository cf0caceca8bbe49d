#include "engine/eval/encoder_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <sstream>

#include "engine/core/fs.h"
#include "engine/core/numbers.h"
#include "engine/core/stats.h"
#include "engine/plot/plot.h"

namespace reorient::eval {

EvalReport evaluate_encoder(nn::PointNet2Encoder& model, const learn::PairSampler& sampler,
                            const EncoderEvalSettings& s) {
  torch::NoGradGuard no_grad;
  const bool was_training = model->is_training();
  model->eval();
  EvalReport report;
  for (std::size_t o = 0; o < sampler.num_objects(); ++o) {
    for (std::size_t li = 0; li < s.occlusion_levels.size(); ++li) {
      const double level = s.occlusion_levels[li];
      Rng rng(s.seed + 7919 * o + 104729 * li);
      std::vector<learn::PairPlan> plan;
      for (int i = 0; i < s.pairs_per_object; ++i)
        plan.push_back({static_cast<int>(o), i % sampler.angle_bins(), rng.bernoulli(level)});
      EvalCell cell;
      cell.object = sampler.object(o).name;
      cell.occlusion = level;
      const Rng base = rng.split(1);
      for (std::size_t b = 0; b < plan.size(); b += s.batch_size) {
        const std::size_t e = std::min(plan.size(), b + static_cast<std::size_t>(s.batch_size));
        const learn::PairBatch batch = sampler.make_batch(plan, b, e, base);
        const auto z = model->forward(torch::cat({batch.clouds1, batch.clouds2}, 0));
        const auto n = static_cast<std::int64_t>(e - b);
        const auto d = (z.slice(0, 0, n) - z.slice(0, n, 2 * n)).norm(2, 1).to(torch::kFloat64);
        const auto a = batch.angle.to(torch::kFloat64);
        for (std::int64_t k = 0; k < n; ++k) {
          cell.distance.push_back(d[k].item<double>());
          cell.angle.push_back(a[k].item<double>());
        }
      }
      cell.pearson = stats::pearson(cell.angle, cell.distance);
      cell.spearman = stats::spearman(cell.angle, cell.distance);
      cell.mae = stats::mean_absolute_error(cell.distance, cell.angle);
      cell.calibration = stats::bin_by(cell.angle, cell.distance, 0, M_PI, sampler.angle_bins());
      report.cells.push_back(std::move(cell));
    }
  }
  if (was_training) model->train();
  return report;
}

EvalCell EvalReport::pooled(double level, const std::vector<std::string>& objects) const {
  EvalCell p;
  p.object = "pooled";
  p.occlusion = level;
  int bins = 16;
  for (const auto& c : cells) {
    if (std::abs(c.occlusion - level) > 1e-12) continue;
    if (!objects.empty() && std::find(objects.begin(), objects.end(), c.object) == objects.end())
      continue;
    p.angle.insert(p.angle.end(), c.angle.begin(), c.angle.end());
    p.distance.insert(p.distance.end(), c.distance.begin(), c.distance.end());
    bins = static_cast<int>(c.calibration.centre.size());
  }
  p.pearson = stats::pearson(p.angle, p.distance);
  p.spearman = stats::spearman(p.angle, p.distance);
  p.mae = stats::mean_absolute_error(p.distance, p.angle);
  p.calibration = stats::bin_by(p.angle, p.distance, 0, M_PI, std::max(1, bins));
  return p;
}

namespace {

json nan_to_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json cell_json(const EvalCell& c) {
  json j = json::object();
  j["object"] = c.object;
  j["occlusion"] = c.occlusion;
  j["pairs"] = c.angle.size();
  j["pearson"] = nan_to_null(c.pearson);
  j["spearman"] = nan_to_null(c.spearman);
  j["mae_rad"] = nan_to_null(c.mae);
  json cal = json::array();
  for (std::size_t b = 0; b < c.calibration.centre.size(); ++b)
    cal.push_back({{"angle", c.calibration.centre[b]},
                   {"mean", nan_to_null(c.calibration.mean[b])},
                   {"std", nan_to_null(c.calibration.stddev[b])},
                   {"count", c.calibration.count[b]}});
  j["calibration"] = cal;
  return j;
}

}  // namespace

std::vector<double> EvalReport::levels() const {
  std::vector<double> out;
  for (const auto& c : cells)
    if (std::find(out.begin(), out.end(), c.occlusion) == out.end()) out.push_back(c.occlusion);
  return out;
}

json EvalReport::to_json() const {
  json out = json::object();
  json per = json::array();
  for (const auto& c : cells) per.push_back(cell_json(c));
  out["cells"] = per;
  json pooled_levels = json::array();
  for (double l : levels()) pooled_levels.push_back(cell_json(pooled(l)));
  out["pooled"] = pooled_levels;
  return out;
}

std::vector<std::string> write_eval_outputs(const EvalReport& report,
                                            const std::filesystem::path& dir,
                                            const std::string& prefix) {
  std::vector<std::string> written;
  std::ostringstream ev, cal;
  ev << "object,occlusion,pearson,spearman,mae_rad,pairs\n";
  cal << "object,occlusion,bin_centre_rad,mean_distance,std_distance,count\n";
  auto add = [&](const EvalCell& c) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s,%.3f,%.6f,%.6f,%.6f,%zu\n", c.object.c_str(), c.occlusion,
                  c.pearson, c.spearman, c.mae, c.angle.size());
    ev << buf;
    for (std::size_t b = 0; b < c.calibration.centre.size(); ++b) {
      std::snprintf(buf, sizeof buf, "%s,%.3f,%.6f,%.6f,%.6f,%zu\n", c.object.c_str(), c.occlusion,
                    c.calibration.centre[b], c.calibration.mean[b], c.calibration.stddev[b],
                    c.calibration.count[b]);
      cal << buf;
    }
  };
  for (const auto& c : report.cells) add(c);
  for (double l : report.levels()) add(report.pooled(l));
  write_file_atomic(dir / (prefix + "eval.csv"), ev.str());
  write_file_atomic(dir / (prefix + "calibration.csv"), cal.str());
  written.push_back(prefix + "eval.csv");
  written.push_back(prefix + "calibration.csv");

  for (double level : report.levels()) {
    plot::Figure fig;
    char title[128];
    std::snprintf(title, sizeof title, "Calibration: latent distance vs geodesic angle (occlusion p = %.1f)", level);
    fig.title = title;
    fig.xlabel = "geodesic angle between orientations (rad)";
    fig.ylabel = "embedding distance";
    fig.diagonal = true;
    fig.xlim = std::array<double, 2>{0, M_PI};
    int i = 0;
    for (const auto& c : report.cells) {
      if (std::abs(c.occlusion - level) > 1e-12) continue;
      plot::Series s;
      char name[128];
      std::snprintf(name, sizeof name, "%s (r = %.3f)", c.object.c_str(), c.pearson);
      s.name = name;
      s.x = c.calibration.centre;
      s.y = c.calibration.mean;
      s.yerr = c.calibration.stddev;
      s.marker = i++;
      fig.series.push_back(s);
    }
    char file[64];
    std::snprintf(file, sizeof file, "calibration_occ%.1f.png", level);
    plot::write_png(plot::render(fig), dir / (prefix + file));
    written.push_back(prefix + file);
  }
  return written;
}

double roc_auc(const std::vector<double>& positives, const std::vector<double>& negatives) {
  if (positives.empty() || negatives.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> all = positives;
  all.insert(all.end(), negatives.begin(), negatives.end());
  const std::vector<double> r = stats::ranks(all);  // average ranks of ties, 1-based
  double sum = 0;
  for (std::size_t i = 0; i < positives.size(); ++i) sum += r[i];
  const double np = static_cast<double>(positives.size()), nn = static_cast<double>(negatives.size());
  return (sum - np * (np + 1) / 2) / (np * nn);
}

namespace {

std::vector<double> to_vector(const torch::Tensor& t) {
  const auto c = t.to(torch::kFloat64).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

}  // namespace

InHandResolution in_hand_resolution(nn::PointNet2Encoder& model, const torch::Tensor& current,
                                    const torch::Tensor& current2, const torch::Tensor& goal,
                                    const torch::Tensor& goal_same, const torch::Tensor& angle,
                                    int batch_size) {
  InHandResolution r;
  r.pairs = current.size(0);
  if (r.pairs < 2) return r;
  torch::NoGradGuard no_grad;
  model->eval();
  const torch::Tensor z1 = nn::embed_clouds(model, current, batch_size);
  const torch::Tensor z2 = nn::embed_clouds(model, current2, batch_size);
  const torch::Tensor zg = nn::embed_clouds(model, goal, batch_size);
  const torch::Tensor z0 = nn::embed_clouds(model, goal_same, batch_size);
  const std::vector<double> d = to_vector((z2 - zg).norm(2, 1));
  const std::vector<double> a = to_vector(angle);
  r.pearson = stats::pearson(d, a);
  r.spearman = stats::spearman(d, a);
  r.mae = stats::mean_absolute_error(d, a);
  std::vector<double> ds, as, near, far, at01;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (a[i] <= 0.5) ds.push_back(d[i]), as.push_back(a[i]);
    if (a[i] < 0.1) near.push_back(d[i]);
    if (a[i] > 0.2 && a[i] < 0.4) far.push_back(d[i]);
    if (a[i] >= 0.05 && a[i] <= 0.15) at01.push_back(d[i]);
  }
  r.spearman_small = ds.size() >= 2 ? stats::spearman(ds, as) : std::nan("");
  r.auc = roc_auc(far, near);
  r.auc_near = static_cast<long>(near.size());
  r.auc_far = static_cast<long>(far.size());
  r.latent_at_0_1 = at01.empty() ? std::nan("") : stats::mean(at01);
  std::vector<double> noise = to_vector((z1 - z2).norm(2, 1));
  r.self_noise = stats::mean(noise);
  std::sort(noise.begin(), noise.end());
  r.self_noise_p95 = noise[static_cast<std::size_t>(0.95 * (noise.size() - 1))];
  r.zero_gap = stats::mean(to_vector((z1 - z0).norm(2, 1)));
  r.calibration = stats::bin_by(a, d, 0.0, kPi, 16);
  return r;
}

json InHandResolution::to_json() const {
  auto num = [](double x) { return std::isfinite(x) ? json(x) : json(); };
  return {{"pairs", pairs},
          {"pearson", num(pearson)},
          {"spearman", num(spearman)},
          {"mae_rad", num(mae)},
          {"spearman_small_angles", num(spearman_small)},
          {"auc_near_vs_far", num(auc)},
          {"auc_pairs", {{"near_below_0.1", auc_near}, {"far_0.2_to_0.4", auc_far}}},
          {"latent_at_0.1_rad", num(latent_at_0_1)},
          {"self_noise", num(self_noise)},
          {"self_noise_p95", num(self_noise_p95)},
          {"zero_angle_gap", num(zero_gap)},
          {"calibration", [&] {
             json bins = json::array();
             for (std::size_t b = 0; b < calibration.centre.size(); ++b)
               if (calibration.count[b] > 0)
                 bins.push_back({{"angle", calibration.centre[b]},
                                 {"mean", calibration.mean[b]},
                                 {"std", calibration.stddev[b]},
                                 {"count", calibration.count[b]}});
             return bins;
           }()}};
}

}  // namespace reorient::eval
