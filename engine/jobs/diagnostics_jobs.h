// Job kinds of the representation diagnostics (engine/diagnostics):
//   diagnostics.sweep        rotation sweep surfaces (X-Y, Y-Z, Z-X heat maps)
//   diagnostics.axis_cosine  axis-delta cosine curves
//   diagnostics.tsne         Barnes-Hut t-SNE of single-axis rotation samples
//   diagnostics.symmetry     symmetry stress search + point-cloud renders of the top pairs
//   diagnostics.calibration  latent distance vs geodesic angle per object
//
// Every kind embeds with one source: `checkpoint` (an encoder.train checkpoint, or a distilled
// student's policy checkpoint: its point-cloud tower, diagnostics::StudentEmbedder), or
// `untrained: true` with an architecture `preset` and `torch_seed` (the paper's "untrained"
// comparison), or `analytic: true` (z = scale·vec(R), a test embedder that ignores the points).
// Artifacts per object: `<kind>_<object>.json` (self-describing, format in the header of
// rotation_diagnostics.h / rotation_tsne.h) and `<kind>_<object>.png`, published as Snapshot
// kPlot; the summary holds the headline numbers and the list of artifacts.
#pragma once

#include <string>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/diagnostics/rotation_diagnostics.h"
#include "engine/diagnostics/rotation_tsne.h"
#include "engine/nn/encoder.h"

namespace reorient {

class JobRegistry;

/// Which embedder a diagnostics job runs on (see the file comment) and how.
struct DiagnosticsSource {
  std::string checkpoint;
  bool untrained = false;
  Preset preset = Preset::kSmall;
  std::uint64_t torch_seed = 0;
  bool analytic = false;
  double analytic_scale = 1.0;
  int analytic_points = 256;
  int batch_size = 64;
  int threads = 0;
  std::string label;

  template <class V>
  void visit_source(V& v) {
    v("checkpoint", checkpoint,
      "encoder checkpoint (.pt written by encoder.train), or a student policy checkpoint (its "
      "point-cloud tower's descriptor)",
      Rule().path());
    v("untrained", untrained, "use an untrained encoder of `preset` instead of a checkpoint");
    v("preset", preset, "architecture preset of the untrained encoder");
    v("torch_seed", torch_seed, "torch seed of the untrained encoder's initialisation");
    v("analytic", analytic, "test embedder z = analytic_scale * vec(R) (ignores the points)");
    v("analytic_scale", analytic_scale, "scale of the analytic embedder", Rule().gt(0));
    v("analytic_points", analytic_points, "points per cloud for the analytic embedder",
      Rule().ge(1));
    v("batch_size", batch_size, "clouds per forward pass", Rule().ge(1));
    v("threads", threads, "torch threads (0 = all cores)", Rule().ge(0));
    v("label", label, "name of the embedder in titles (default: trained / untrained / analytic)");
  }
  /// Exactly one source; throws ConfigError naming `path.checkpoint`.
  void validate_source(const std::string& path) const;
};

inline const std::vector<std::string>& diagnostics_default_objects() {
  static const std::vector<std::string> k = {"peach", "pear", "rubiks_cube", "tuna_can"};
  return k;
}

struct DiagSweepJobConfig : DiagnosticsSource {
  std::vector<std::string> objects = diagnostics_default_objects();
  diagnostics::SweepSettings sweep;
  template <class V>
  void visit(V& v) {
    visit_source(v);
    v("objects", objects, "library objects", Rule().one_of(object_names()).non_empty());
    v("sweep", sweep, "grid and resamplings");
  }
  void validate(const std::string& path) const { validate_source(path); }
};

struct DiagAxisCosineJobConfig : DiagnosticsSource {
  std::vector<std::string> objects = diagnostics_default_objects();
  diagnostics::AxisCosineSettings axis_cosine;
  template <class V>
  void visit(V& v) {
    visit_source(v);
    v("objects", objects, "library objects", Rule().one_of(object_names()).non_empty());
    v("axis_cosine", axis_cosine, "angles and resamplings");
  }
  void validate(const std::string& path) const { validate_source(path); }
};

struct DiagTsneJobConfig : DiagnosticsSource {
  std::vector<std::string> objects = diagnostics_default_objects();
  diagnostics::RotationSamplesSettings samples;
  diagnostics::TsneOptions tsne;
  template <class V>
  void visit(V& v) {
    visit_source(v);
    v("objects", objects, "library objects", Rule().one_of(object_names()).non_empty());
    v("samples", samples, "the rotation samples embedded");
    v("tsne", tsne, "Barnes-Hut t-SNE options");
  }
  void validate(const std::string& path) const { validate_source(path); }
};

struct DiagSymmetryJobConfig : DiagnosticsSource {
  std::vector<std::string> objects = {"medium_clamp", "scissors", "large_marker"};
  diagnostics::SymmetrySettings symmetry;
  int render_pairs = 3;
  int render_points = 2048;
  template <class V>
  void visit(V& v) {
    visit_source(v);
    v("objects", objects, "library objects", Rule().one_of(object_names()).non_empty());
    v("symmetry", symmetry, "search grid, threshold and resamplings");
    v("render_pairs", render_pairs, "top pairs rendered as point-cloud images (0 = none)",
      Rule().ge(0));
    v("render_points", render_points, "points per rendered cloud", Rule().ge(16));
  }
  void validate(const std::string& path) const { validate_source(path); }
};

struct DiagCalibrationJobConfig : DiagnosticsSource {
  std::vector<std::string> objects = diagnostics_default_objects();
  diagnostics::CalibrationSettings calibration;
  template <class V>
  void visit(V& v) {
    visit_source(v);
    v("objects", objects, "library objects", Rule().one_of(object_names()).non_empty());
    v("calibration", calibration, "pairs and bins");
  }
  void validate(const std::string& path) const { validate_source(path); }
};

void run_diagnostics_sweep(const DiagSweepJobConfig& config, RunContext& ctx);
void run_diagnostics_axis_cosine(const DiagAxisCosineJobConfig& config, RunContext& ctx);
void run_diagnostics_tsne(const DiagTsneJobConfig& config, RunContext& ctx);
void run_diagnostics_symmetry(const DiagSymmetryJobConfig& config, RunContext& ctx);
void run_diagnostics_calibration(const DiagCalibrationJobConfig& config, RunContext& ctx);

void register_diagnostics_kinds(JobRegistry* registry);

}  // namespace reorient
