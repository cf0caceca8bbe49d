// The policy checkpoint of PpoRunner::save ("reorient.ppo/1"): the actor-critic with its
// normalisers, the runner's RNG state and last observations (RunnerState), the optimiser, and a
// JSON header (dimensions, layouts, the PPO config, the episode window, the env state).
// load_policy reads back only what evaluation needs: the actor-critic.
#pragma once

#include <torch/torch.h>

#include <filesystem>

#include "engine/core/config.h"
#include "engine/learn/ppo_modules.h"

namespace reorient::learn {

/// The header's "format".
inline constexpr const char* kPolicyCheckpointFormat = "reorient.ppo/1";

/// What a checkpoint holds besides the optimiser: the actor-critic ("policy") and the runner's
/// tensors (buffers "rng_state", "actor_obs", "critic_obs").
class RunnerStateImpl : public torch::nn::Module {
 public:
  RunnerStateImpl(ActorCritic model, torch::Tensor rng, torch::Tensor actor_obs,
                  torch::Tensor critic_obs);
};
TORCH_MODULE(RunnerState);

/// The header of a policy checkpoint; throws RunError naming the file when it is not one.
json read_policy_header(const std::filesystem::path& path);

/// The actor-critic (with its normalisers) of a checkpoint written by PpoRunner::save, for
/// evaluation; `meta` (optional) receives the header. Throws RunError for another file.
ActorCritic load_policy(const std::filesystem::path& path, json* meta = nullptr);

}  // namespace reorient::learn
