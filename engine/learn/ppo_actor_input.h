// The "method switch" of the policies: what the PPO actor reads. PPO, its storage and its runner
// only see ActorInput::features(step) -> (E, dim()); the critic always reads
// VecStep::critic_obs (asymmetric actor-critic). A method is a new ActorInput, nothing else.
//
//   method             ActorInput                      features
//   teacher            IdentityActorInput             VecStep::actor_obs (154-dim teacher)
//   ours               FrozenEncoderActorInput        [proprio 133, z_cur, z_goal, c_cur, c_goal]
//                      (frozen_encoder_input.h): the env's proprio layout + its point clouds
//                      (VecStep::clouds) through the frozen PointNet++ under NoGradGuard
//   flow / Point-MAE   (later) the same pattern with their encoders
//   student            (later) the distilled student's input (its own layout)
//
// How another method plugs in: implement the three functions below (features() must not keep
// autograd history: wrap encoders in torch::NoGradGuard and keep them frozen), give the env the
// actor layout the input expects (VecEnvSpec::actor_layout, checked in the constructor), and
// construct PpoRunner with it. Learnable parts of an input are not supported on purpose: PPO's
// optimiser only holds the actor-critic, so a frozen input cannot drift.
//
// Example:
//   learn::IdentityActorInput input(env.spec());
//   learn::PpoRunner runner(env, input, cfg);
#pragma once

#include <torch/torch.h>

#include <string>

#include "engine/learn/vec_env.h"

namespace reorient::learn {

class ActorInput {
 public:
  virtual ~ActorInput() = default;
  /// Method name ("teacher", "frozen_encoder", ...), written into checkpoints.
  virtual std::string name() const = 0;
  /// Width of features(): the actor network's input.
  virtual int dim() const = 0;
  /// The actor's input for every env of `step`: (E, dim()) float32, no autograd history.
  virtual torch::Tensor features(const VecStep& step) = 0;
  /// What a checkpoint must record to rebuild this input (written into the policy header as
  /// "actor_input_config"; the encoder checkpoint of a frozen-encoder input, ...).
  virtual json describe() const { return json::object(); }
};

/// The teacher: the actor reads the env's actor observation unchanged.
class IdentityActorInput : public ActorInput {
 public:
  /// `expected_layout` empty accepts any layout; otherwise spec.actor_layout must match
  /// (RunError naming both).
  explicit IdentityActorInput(const VecEnvSpec& spec, std::string expected_layout = "");
  std::string name() const override { return "identity"; }
  int dim() const override { return dim_; }
  torch::Tensor features(const VecStep& step) override;

 private:
  int dim_;
};

}  // namespace reorient::learn
