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

/// What the paper's policy needs of an encoder near the goal, on in-hand pairs (partial fused
/// cloud vs full goal cloud, engine/scene/in_hand_pairs.h): the latent distance against d_R over
/// all pairs and over the small angles, how well it separates d_R < 0.1 (reached) from
/// 0.2 < d_R < 0.4 (not yet), and its noise floors.
struct InHandResolution {
  long pairs = 0;
  double pearson = 0, spearman = 0, mae = 0;  ///< all pairs
  double spearman_small = 0;                  ///< pairs with d_R <= 0.5
  /// ROC AUC of the latent distance separating d_R in (0.2, 0.4) from d_R < 0.1: the chance
  /// that a pair of the first kind is the farther (ties count half).
  double auc = 0;
  long auc_near = 0, auc_far = 0;  ///< pairs of each kind
  double latent_at_0_1 = 0;        ///< mean latent distance of pairs with d_R in [0.05, 0.15]
  double self_noise = 0, self_noise_p95 = 0;  ///< two observations of one state
  double zero_gap = 0;  ///< current vs the goal cloud at the object's own orientation (d_R = 0)
  stats::Binned calibration;
  json to_json() const;
};

/// Encodes the four clouds of every pair (eval mode, no gradient, `batch_size` clouds per
/// forward) and measures the resolution. Shapes as InHandPairs: (B, N, 6) clouds, (B) angles.
InHandResolution in_hand_resolution(nn::PointNet2Encoder& model, const torch::Tensor& current,
                                    const torch::Tensor& current2, const torch::Tensor& goal,
                                    const torch::Tensor& goal_same, const torch::Tensor& angle,
                                    int batch_size = 64);

/// ROC AUC of scores: P(score of a positive > score of a negative) + P(equal) / 2. NaN when a
/// side is empty.
double roc_auc(const std::vector<double>& positives, const std::vector<double>& negatives);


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
