#include "engine/learn/policy_checkpoint.h"

#include "engine/core/error.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/ppo_config.h"

namespace reorient::learn {

RunnerStateImpl::RunnerStateImpl(ActorCritic model, torch::Tensor rng, torch::Tensor actor_obs,
                                 torch::Tensor critic_obs) {
  register_module("policy", std::move(model));
  register_buffer("rng_state", std::move(rng));
  register_buffer("actor_obs", std::move(actor_obs));
  register_buffer("critic_obs", std::move(critic_obs));
}

json read_policy_header(const std::filesystem::path& path) {
  const json head = read_checkpoint_meta(path);
  if (head.value("format", "") != kPolicyCheckpointFormat)
    throw RunError("checkpoint " + path.string() + " is not a PPO checkpoint");
  return head;
}

ActorCritic load_policy(const std::filesystem::path& path, json* meta) {
  const json head = read_policy_header(path);
  const auto cfg = config::parse<PpoConfig>(head.at("ppo"), "checkpoint.ppo");
  ActorCritic model(head.at("actor_dim").get<int>(), head.at("critic_dim").get<int>(),
                    head.at("num_actions").get<int>(), cfg.policy);
  RunnerState state(model, torch::zeros({0}, torch::kUInt8), torch::zeros({0}),
                    torch::zeros({0}));
  load_checkpoint(path, *state, nullptr);
  if (meta) *meta = head;
  return model;
}

}  // namespace reorient::learn
