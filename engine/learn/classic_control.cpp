#include "engine/learn/classic_control.h"

#include <algorithm>
#include <cmath>

#include "engine/core/error.h"

namespace reorient::learn {

PointReachEnv::PointReachEnv(const PointReachConfig& cfg) : cfg_(cfg) {
  const std::size_t n = cfg.num_envs;
  REORIENT_CHECK(n > 0, "PointReachEnv needs envs");
  const Rng root(cfg.seed);
  for (std::size_t e = 0; e < n; ++e) rng_.push_back(root.split(e));
  for (auto* v : {&px_, &py_, &vx_, &vy_, &gx_, &gy_, &ret_}) v->assign(n, 0.0);
  t_.assign(n, 0);
}

VecEnvSpec PointReachEnv::spec() const {
  return {cfg_.num_envs, 2, 4, 9, "point_reach.actor", "point_reach.critic"};
}

void PointReachEnv::reset_env(int e) {
  Rng& r = rng_[e];
  px_[e] = r.uniform(-1, 1);
  py_[e] = r.uniform(-1, 1);
  gx_[e] = r.uniform(-1, 1);
  gy_[e] = r.uniform(-1, 1);
  vx_[e] = vy_[e] = 0;
  ret_[e] = 0;
  t_[e] = 0;
}

VecStep PointReachEnv::reset() {
  for (int e = 0; e < cfg_.num_envs; ++e) reset_env(e);
  VecStep s = observe();
  s.reward = torch::zeros({cfg_.num_envs});
  s.terminated = torch::zeros({cfg_.num_envs}, torch::kBool);
  s.truncated = torch::zeros({cfg_.num_envs}, torch::kBool);
  return s;
}

VecStep PointReachEnv::observe() const {
  const int n = cfg_.num_envs;
  VecStep s;
  s.actor_obs = torch::empty({n, 4});
  s.critic_obs = torch::empty({n, 9});
  auto a = s.actor_obs.accessor<float, 2>();
  auto c = s.critic_obs.accessor<float, 2>();
  for (int e = 0; e < n; ++e) {
    const double dx = gx_[e] - px_[e], dy = gy_[e] - py_[e];
    const double row_a[4] = {dx, dy, vx_[e], vy_[e]};
    const double row_c[9] = {px_[e], py_[e], vx_[e], vy_[e], gx_[e], gy_[e], dx, dy,
                             static_cast<double>(t_[e]) / cfg_.episode_steps};
    for (int j = 0; j < 4; ++j) a[e][j] = static_cast<float>(row_a[j]);
    for (int j = 0; j < 9; ++j) c[e][j] = static_cast<float>(row_c[j]);
  }
  return s;
}

VecStep PointReachEnv::step(const torch::Tensor& actions) {
  const int n = cfg_.num_envs;
  if (actions.dim() != 2 || actions.size(0) != n || actions.size(1) != 2)
    throw RunError("PointReachEnv::step expects actions (" + std::to_string(n) + ", 2), got " +
                   c10::str(actions.sizes()));
  const auto act = actions.detach().to(torch::kFloat64).contiguous();
  const auto acc = act.accessor<double, 2>();
  std::vector<float> reward(n);
  std::vector<bool> term(n), trunc(n);
  std::vector<FinishedEpisode> finished;
  for (int e = 0; e < n; ++e) {
    const double ax = std::clamp(acc[e][0], -1.0, 1.0), ay = std::clamp(acc[e][1], -1.0, 1.0);
    vx_[e] += cfg_.dt * (cfg_.force_gain * ax - cfg_.damping * vx_[e]);
    vy_[e] += cfg_.dt * (cfg_.force_gain * ay - cfg_.damping * vy_[e]);
    px_[e] += cfg_.dt * vx_[e];
    py_[e] += cfg_.dt * vy_[e];
    ++t_[e];
    const double dist = std::hypot(gx_[e] - px_[e], gy_[e] - py_[e]);
    const double r = 1.0 - dist / cfg_.reward_scale - cfg_.action_cost * (ax * ax + ay * ay);
    reward[e] = static_cast<float>(r);
    ret_[e] += r;
    term[e] = std::max(std::abs(px_[e]), std::abs(py_[e])) > cfg_.arena_half;
    trunc[e] = !term[e] && t_[e] >= cfg_.episode_steps;
    if (term[e] || trunc[e]) {
      FinishedEpisode done;
      done.env = e;
      done.ret = ret_[e];
      done.length = t_[e];
      done.successes = trunc[e] && dist < cfg_.success_radius ? 1 : 0;
      done.dropped = term[e];
      done.truncated = trunc[e];
      done.rot_dist = dist;
      finished.push_back(done);
      reset_env(e);
    }
  }
  VecStep s = observe();
  s.reward = torch::from_blob(reward.data(), {n}, torch::kFloat32).clone();
  s.terminated = torch::zeros({n}, torch::kBool);
  s.truncated = torch::zeros({n}, torch::kBool);
  for (int e = 0; e < n; ++e) {
    s.terminated[e] = static_cast<bool>(term[e]);
    s.truncated[e] = static_cast<bool>(trunc[e]);
  }
  s.finished = std::move(finished);
  return s;
}

json PointReachEnv::save_state() const {
  json rngs = json::array();
  for (const auto& r : rng_) rngs.push_back(r.state());
  return {{"num_envs", cfg_.num_envs}, {"px", px_}, {"py", py_}, {"vx", vx_}, {"vy", vy_},
          {"gx", gx_}, {"gy", gy_},  {"ret", ret_}, {"t", t_}, {"rng", rngs}};
}

void PointReachEnv::load_state(const json& s) {
  if (s.value("num_envs", -1) != cfg_.num_envs)
    throw RunError("point-reach state is for " + std::to_string(s.value("num_envs", -1)) +
                   " envs, this env has " + std::to_string(cfg_.num_envs));
  px_ = s.at("px").get<std::vector<double>>();
  py_ = s.at("py").get<std::vector<double>>();
  vx_ = s.at("vx").get<std::vector<double>>();
  vy_ = s.at("vy").get<std::vector<double>>();
  gx_ = s.at("gx").get<std::vector<double>>();
  gy_ = s.at("gy").get<std::vector<double>>();
  ret_ = s.at("ret").get<std::vector<double>>();
  t_ = s.at("t").get<std::vector<int>>();
  for (int e = 0; e < cfg_.num_envs; ++e) rng_[e].set_state(s.at("rng")[e].get<std::string>());
}

torch::Tensor PointReachEnv::pd_action(const torch::Tensor& actor_obs, double kp, double kd) {
  using torch::indexing::Slice;
  const auto rel = actor_obs.index({Slice(), Slice(0, 2)});
  const auto vel = actor_obs.index({Slice(), Slice(2, 4)});
  return (kp * rel - kd * vel).clamp(-1.0, 1.0);
}

}  // namespace reorient::learn
