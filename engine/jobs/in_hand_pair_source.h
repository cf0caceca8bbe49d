// encoder.finetune's in-hand pairs (source "in_hand"): the encoder trained on the comparison the
// paper's policy makes -- a fused in-hand cloud against a full goal cloud from the mesh
// (engine/scene/in_hand_pairs.h) -- with mesh pairs of the encoder's own objects mixed into every
// batch so that what it knew is not forgotten.
//
// Per epoch and in-hand object, `pairs.states` fresh in-hand states (seeded by the epoch) give two
// pairs each: (second observation, goal a drawn angle away; target that angle) and (first
// observation, goal cloud at the object's own orientation; target 0), the second teaching the
// encoder that a partial cloud and the full cloud of one orientation are one point. A batch is
// `in_hand_per_batch` of those (in a seeded random order) plus `mesh_per_batch` mesh pairs of the
// PairSampler (occluded with `mesh_occlusion`), so each optimiser step sees both.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "engine/learn/encoder_trainer.h"
#include "engine/scene/in_hand_pairs.h"

namespace reorient {

class InHandPairSource : public learn::PairSource {
 public:
  struct Settings {
    std::vector<std::string> objects;  ///< held by the hand
    InHandPairsConfig pairs;           ///< states per object and epoch
    VisionConfig vision;               ///< num_points resolved
    int in_hand_per_batch = 8;
    int mesh_per_batch = 8;
    double mesh_occlusion = 0.6;
    std::uint64_t seed = 0;
  };
  /// `mesh_objects` (the encoder's objects; may be empty: no mesh pairs) must outlive this.
  InHandPairSource(const Settings& settings, std::vector<const ObjectModel*> mesh_objects,
                   const learn::OcclusionConfig& occlusion, const learn::AugmentConfig& augment);

  std::int64_t steps_per_epoch() const override;
  learn::PairBatch batch(int epoch, std::int64_t step) override;
  std::string epoch_label(int epoch) const override { return "in-hand epoch " + std::to_string(epoch); }

 private:
  void prepare(int epoch);
  Settings settings_;
  std::unique_ptr<learn::PairSampler> mesh_;
  int epoch_ = -1;
  torch::Tensor clouds1_, clouds2_, angle_;  ///< this epoch's in-hand pairs, shuffled
  std::vector<learn::PairPlan> mesh_plan_;
};

}  // namespace reorient
