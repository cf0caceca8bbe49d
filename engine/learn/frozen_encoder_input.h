// The paper's policy input ("ours", Section 2.2): the actor reads
//
//   [proprio P | z_cur D | z_goal D | c_cur 3 | c_goal 3]     (P = 133, D = 128: 395 dims)
//
// proprio is the env's "proprio" actor layout (hand joints, velocities, fingertips, last
// actions); z_cur = phi(current cloud) and z_goal = phi(goal cloud) are embeddings of the frozen
// rotation-aware encoder; c_cur and c_goal are the clouds' centroids before the encoder
// normalises them (VecStep::clouds). The critic reads the privileged state, as for the teacher.
//
// Frozen: the encoder is in eval mode (BatchNorm uses its running statistics), its parameters do
// not require gradients and every forward runs under NoGradGuard, so PPO cannot move it (its
// optimiser never sees it). Cost: the current clouds of all envs are encoded in one batch per
// step; the goal embedding of an env is computed once per goal (when VecStep::clouds.goal_version
// changes) and cached. The features are what PPO's rollout stores, so an update never
// re-encodes.
//
// Example:
//   nn::PointNet2Encoder enc = learn::load_encoder("encoder.pt");
//   learn::FrozenEncoderActorInput input(env.spec(), enc, "encoder.pt");
//   learn::PpoRunner runner(env, input, cfg);
#pragma once

#include <torch/torch.h>

#include <string>

#include "engine/learn/ppo_actor_input.h"
#include "engine/nn/encoder.h"

namespace reorient::learn {

/// Offsets of the blocks of the actor input (in floats).
struct FrozenEncoderLayout {
  int proprio = 133, embedding = 128;
  int z_cur() const { return proprio; }
  int z_goal() const { return proprio + embedding; }
  int c_cur() const { return proprio + 2 * embedding; }
  int c_goal() const { return proprio + 2 * embedding + 3; }
  int dim() const { return proprio + 2 * embedding + 6; }
};

/// A fingerprint of a module's weights: [sum, sum of |w|] in double over its parameters.
json parameter_fingerprint(const torch::nn::Module& module);
/// The encoder's: a policy trained on one encoder's embeddings is evaluated with that encoder.
json encoder_fingerprint(const nn::PointNet2Encoder& encoder);

class FrozenEncoderActorInput : public ActorInput {
 public:
  /// The env must give the "proprio" actor layout (RunError otherwise). `encoder_path` is
  /// recorded in checkpoints (describe()). The encoder is switched to eval mode and its
  /// parameters to requires_grad = false.
  FrozenEncoderActorInput(const VecEnvSpec& spec, nn::PointNet2Encoder encoder,
                          std::string encoder_path);

  std::string name() const override { return "ours"; }
  int dim() const override { return layout_.dim(); }
  /// RunError when the step has no clouds, or clouds of another size than the encoder's.
  torch::Tensor features(const VecStep& step) override;
  json describe() const override;

  const FrozenEncoderLayout& layout() const { return layout_; }
  nn::PointNet2Encoder encoder() const { return encoder_; }
  /// ||z_cur - z_goal|| per env of the last features() call, (E) float32.
  const torch::Tensor& last_latent_distance() const { return latent_distance_; }
  /// Goal clouds encoded so far (one per goal change, per env).
  long goals_encoded() const { return goals_encoded_; }

 private:
  nn::PointNet2Encoder encoder_;
  std::string encoder_path_;
  FrozenEncoderLayout layout_;
  torch::Tensor goal_z_;                   ///< (E, D) cached goal embeddings
  std::vector<std::int64_t> goal_version_; ///< the version each cached row encodes
  torch::Tensor latent_distance_;
  long goals_encoded_ = 0;
};

}  // namespace reorient::learn
