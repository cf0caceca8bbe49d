#include "engine/learn/ppo_actor_input.h"

#include "engine/core/error.h"

namespace reorient::learn {

IdentityActorInput::IdentityActorInput(const VecEnvSpec& spec, std::string expected_layout)
    : dim_(spec.actor_dim) {
  if (!expected_layout.empty() && spec.actor_layout != expected_layout)
    throw RunError("the actor input expects the '" + expected_layout +
                   "' observation layout but the environment provides '" + spec.actor_layout +
                   "'");
  if (dim_ <= 0) throw RunError("the environment reports no actor observation (actor_dim 0)");
}

torch::Tensor IdentityActorInput::features(const VecStep& step) {
  if (!step.actor_obs.defined() || step.actor_obs.dim() != 2 || step.actor_obs.size(1) != dim_)
    throw RunError("actor observation has shape " +
                   (step.actor_obs.defined() ? c10::str(step.actor_obs.sizes()) : "undefined") +
                   ", expected (E, " + std::to_string(dim_) + ")");
  return step.actor_obs.detach().to(torch::kFloat32);
}

}  // namespace reorient::learn
