// Evaluation of a metric encoder on held-out pairs: per object and per occlusion level, the
// Pearson and Spearman correlation of latent distance ||z1 - z2|| against geodesic angle, the
// mean absolute error (rad) and the calibration curve (mean +- std of the latent distance in each
// angle bin). An occlusion level p means: with probability p one side of each pair is occluded,
// exactly as a stage of the training curriculum.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/stats.h"
#include "engine/learn/pair_sampler.h"
#include "engine/nn/encoder.h"

namespace reorient::eval {

struct EncoderEvalSettings {
  int pairs_per_object = 256;
  std::vector<double> occlusion_levels = {0.0, 0.3, 0.6, 0.8};
  int batch_size = 64;
  std::uint64_t seed = 1000003;  ///< distinct from training seeds: held-out pairs

  template <class V>
  void visit(V& v) {
    v("pairs_per_object", pairs_per_object, "held-out pairs per object and occlusion level",
      Rule().ge(2));
    v("occlusion_levels", occlusion_levels,
      "probabilities that one side of a pair is occluded (as the curriculum stages)",
      Rule().ge(0).le(1).non_empty());
    v("batch_size", batch_size, "pairs per forward pass", Rule().ge(1));
    v("seed", seed, "seed of the held-out pairs");
  }
};

struct EvalCell {
  std::string object;
  double occlusion = 0;
  double pearson = 0, spearman = 0, mae = 0;
  stats::Binned calibration;
  std::vector<double> angle, distance;  ///< the raw pairs
};

struct EvalReport {
  std::vector<EvalCell> cells;  ///< one per (object, level), objects outer
  /// Pooled over the given objects at one level (e.g. the four benchmark objects).
  EvalCell pooled(double level, const std::vector<std::string>& objects = {}) const;
  /// The occlusion levels of the cells, in order of first appearance.
  std::vector<double> levels() const;
  json to_json() const;
};

/// Runs the encoder (switched to eval mode, no grad) on held-out pairs from `sampler`.
EvalReport evaluate_encoder(nn::PointNet2Encoder& model, const learn::PairSampler& sampler,
                            const EncoderEvalSettings& settings);

/// Writes `<prefix>eval.csv` (object, occlusion, pearson, spearman, mae, pairs),
/// `<prefix>calibration.csv` (object, occlusion, bin_centre, mean, std, count) and one PNG
/// calibration plot per occlusion level `<prefix>calibration_occ<level>.png` into `dir`.
/// Returns the relative paths written.
std::vector<std::string> write_eval_outputs(const EvalReport& report, const std::filesystem::path& dir,
                                            const std::string& prefix = "");

}  // namespace reorient::eval
