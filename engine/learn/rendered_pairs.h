// Pairs of rendered clouds (engine/geometry/rendered_dataset.h) for the encoder's metric loop
// (EncoderTrainer with this PairSource is encoder.finetune).
//
// Split: per object, the samples with at least one visible point are shuffled and
// `holdout_fraction` of them held out. Training pairs: each epoch draws `pairs_per_epoch` pairs
// of two distinct training samples of one object (a random object that has two), the target the
// geodesic angle between their orientations; each cloud's visible rows are resampled to the
// encoder's point count. Held-out pairs are drawn once, the same way, from the held-out samples.
//
// Determinism: one stream seeded with `seed` drives the split, the held-out pairs, then each
// epoch's pairs and resampling in the order the trainer asks for them (epochs in order, steps in
// order from 0); the held-out evaluation resamples from its own stream (seed + 7919), so it sees
// the same clouds before and after training.
#pragma once

#include <cstdint>
#include <vector>

#include "engine/core/rng.h"
#include "engine/geometry/rendered_dataset.h"
#include "engine/learn/encoder_trainer.h"
#include "engine/nn/encoder.h"

namespace reorient::learn {

class RenderedPairs : public PairSource {
 public:
  struct Settings {
    int num_points = 512;        ///< the encoder's input rows
    int pairs_per_epoch = 256;
    int batch_pairs = 8;
    double holdout_fraction = 0.25;
    int eval_pairs = 128;
    std::uint64_t seed = 0;
  };
  /// Throws RunError when no object has two usable training (or held-out) samples.
  RenderedPairs(RenderedDataset data, const Settings& settings);

  std::int64_t steps_per_epoch() const override;
  PairBatch batch(int epoch, std::int64_t step) override;

  /// Samples skipped because no point of them was visible.
  std::size_t skipped() const { return skipped_; }
  std::size_t heldout_pairs() const { return eval_pairs_.size(); }
  /// Pearson correlation of the latent distance against the geodesic angle over the held-out
  /// pairs (the model in eval mode, no gradient; its training mode is restored).
  double heldout_pearson(nn::PointNet2Encoder& model) const;

 private:
  struct Pair {
    std::size_t a, b;
    double angle;
  };
  std::vector<Pair> make_pairs(const std::vector<std::vector<std::size_t>>& groups, int count);
  PairBatch make_batch(const std::vector<Pair>& pairs, std::size_t begin, std::size_t end,
                       Rng& rng) const;

  RenderedDataset data_;
  Settings settings_;
  Rng rng_;
  std::vector<std::vector<std::size_t>> train_, held_;
  std::size_t skipped_ = 0;
  std::vector<Pair> eval_pairs_;
  int pairs_epoch_ = -1;
  std::vector<Pair> epoch_pairs_;
};

}  // namespace reorient::learn
