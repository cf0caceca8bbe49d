#include "engine/learn/frozen_encoder_input.h"

#include "engine/core/error.h"

namespace reorient::learn {
FrozenEncoderActorInput::FrozenEncoderActorInput(const VecEnvSpec& spec,
                                                 nn::PointNet2Encoder encoder,
                                                 std::string encoder_path)
    : encoder_(std::move(encoder)), encoder_path_(std::move(encoder_path)) {
  if (spec.actor_layout != "proprio")
    throw RunError("method 'ours' reads the 'proprio' actor layout but the environment provides '" +
                   spec.actor_layout + "'");
  layout_.proprio = spec.actor_dim;
  layout_.embedding = encoder_->config().embedding_dim;
  encoder_->eval();
  for (auto& p : encoder_->parameters()) p.set_requires_grad(false);
  goal_z_ = torch::zeros({spec.num_envs, layout_.embedding}, torch::kFloat32);
  goal_version_.assign(spec.num_envs, -1);
}

json encoder_fingerprint(const nn::PointNet2Encoder& encoder) {
  return parameter_fingerprint(*encoder);
}

json parameter_fingerprint(const torch::nn::Module& module) {
  double sum = 0, abs_sum = 0;
  for (const auto& p : module.parameters()) {
    const auto d = p.detach().to(torch::kFloat64);
    sum += d.sum().item<double>();
    abs_sum += d.abs().sum().item<double>();
  }
  return json::array({sum, abs_sum});
}

json FrozenEncoderActorInput::describe() const {
  return {{"encoder_checkpoint", encoder_path_},
          {"embedding_dim", layout_.embedding},
          {"num_points", encoder_->config().num_points},
          {"proprio_dim", layout_.proprio},
          {"encoder", config::to_json(encoder_->config())},
          {"encoder_fingerprint", encoder_fingerprint(encoder_)}};
}

torch::Tensor FrozenEncoderActorInput::features(const VecStep& step) {
  const CloudObs& c = step.clouds;
  if (!c.defined())
    throw RunError("method 'ours' needs point-cloud observations; this environment gives none");
  const std::int64_t E = goal_z_.size(0);
  const auto& ec = encoder_->config();
  if (c.current.dim() != 3 || c.current.size(0) != E || c.current.size(1) != ec.num_points ||
      c.current.size(2) != ec.in_channels || !c.goal.sizes().equals(c.current.sizes()))
    throw RunError("clouds of shape " + c10::str(c.current.sizes()) + " / goal " +
                   c10::str(c.goal.sizes()) + " for an encoder of (" + std::to_string(E) + ", " +
                   std::to_string(ec.num_points) + ", " + std::to_string(ec.in_channels) + ")");
  if (!step.actor_obs.defined() || step.actor_obs.size(1) != layout_.proprio)
    throw RunError("proprio observation has the wrong width for method 'ours'");
  torch::NoGradGuard no_grad;
  const torch::Tensor z_cur = nn::embed_clouds(encoder_, c.current.to(torch::kFloat32));
  // Goal embeddings: only the envs whose goal changed since they were encoded.
  const auto ver = c.goal_version.to(torch::kInt64).contiguous();
  const std::int64_t* v = ver.data_ptr<std::int64_t>();
  std::vector<std::int64_t> changed;
  for (std::int64_t e = 0; e < E; ++e)
    if (v[e] != goal_version_[e]) changed.push_back(e);
  if (!changed.empty()) {
    const torch::Tensor idx = torch::tensor(changed, torch::kInt64);
    const torch::Tensor z = nn::embed_clouds(encoder_, c.goal.index_select(0, idx).to(torch::kFloat32));
    goal_z_.index_copy_(0, idx, z);
    for (std::int64_t e : changed) goal_version_[e] = v[e];
    goals_encoded_ += static_cast<long>(changed.size());
  }
  latent_distance_ = (z_cur - goal_z_).norm(2, 1);
  return torch::cat({step.actor_obs.to(torch::kFloat32), z_cur, goal_z_.clone(),
                     c.current_centroid.to(torch::kFloat32), c.goal_centroid.to(torch::kFloat32)},
                    1);
}

}  // namespace reorient::learn
