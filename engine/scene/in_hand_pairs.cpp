#include "engine/scene/in_hand_pairs.h"

#include <cmath>

#include "engine/core/numbers.h"
#include "engine/geometry/so3.h"
#include "engine/sim/env_pool.h"

namespace reorient {

InHandPairs sample_in_hand_pairs(const std::string& object, const InHandPairsConfig& config,
                                 const VisionConfig& vision, const std::string& path) {
  InHandPairs out;
  if (config.states == 0) return out;
  EnvPoolConfig pc;
  pc.num_envs = config.states;
  pc.actor_layout = ActorLayout::kProprio;
  pc.task.object = object;
  pc.task.object_reset_rotation = ResetRotation::kUniform;
  pc.task.episode_length = config.settle_steps + 10;  // no time-out while settling
  pc.seed = static_cast<std::int64_t>(config.seed % (1ULL << 62));
  EnvPool pool(pc, path);
  pool.reset();
  // 1. Settle: one random target per env, held.
  Rng rng(config.seed);
  torch::Tensor actions = torch::empty({pool.num_envs(), pool.num_actions()});
  float* a = actions.data_ptr<float>();
  for (std::int64_t i = 0; i < actions.numel(); ++i)
    a[i] = static_cast<float>(rng.uniform(-config.action_range, config.action_range));
  std::vector<bool> fell(pool.num_envs(), false);
  for (int s = 0; s < config.settle_steps; ++s) {
    const PoolStep st = pool.step(actions);
    const auto term = st.terminated.accessor<bool, 1>();
    for (int e = 0; e < pool.num_envs(); ++e) fell[e] = fell[e] || term[e];
  }
  std::vector<int> keep;
  for (int e = 0; e < pool.num_envs(); ++e)
    if (!fell[e] && pool.env(e).world().object_contacts() > 0) keep.push_back(e);
  out.dropped = pool.num_envs() - static_cast<int>(keep.size());
  std::vector<const EnvData*> envs;
  for (int e = 0; e < pool.num_envs(); ++e) envs.push_back(&pool.env(e));

  // 2. Goal at the object's own orientation: the first observation and the d_R = 0 goal cloud.
  VisionObserver observer(pool.task(), pool.num_envs(), vision, config.seed ^ 0xC0FFEEULL, path);
  std::vector<so3::Quat> q_obj(pool.num_envs());
  for (int e = 0; e < pool.num_envs(); ++e) {
    q_obj[e] = so3::Quat(pool.env(e).poses().object.rotation()).normalized();
    pool.env(e).set_goal(q_obj[e]);
  }
  const VisionBatch same = observer.observe(envs);
  // 3. Goals a drawn angle away about a uniformly random axis: the second observation.
  std::vector<double> angle(pool.num_envs());
  for (int e = 0; e < pool.num_envs(); ++e) {
    const bool small = rng.uniform() < config.small_fraction;
    const double theta = small ? rng.uniform(0.0, config.small_max)
                               : rng.uniform(config.small_max, kPi);
    Eigen::Vector3d axis(rng.normal(), rng.normal(), rng.normal());
    axis.normalize();
    const so3::Quat g = so3::exp(theta * axis) * q_obj[e];
    pool.env(e).set_goal(g);
    angle[e] = so3::geodesic(q_obj[e], g);
  }
  const VisionBatch moved = observer.observe(envs);

  const torch::Tensor idx = torch::tensor(std::vector<std::int64_t>(keep.begin(), keep.end()),
                                          torch::kInt64);
  out.current = same.current.index_select(0, idx);
  out.goal_same = same.goal.index_select(0, idx);
  out.current2 = moved.current.index_select(0, idx);
  out.goal = moved.goal.index_select(0, idx);
  out.visible = same.visible.index_select(0, idx);
  out.angle = torch::tensor(angle, torch::kFloat64).index_select(0, idx);
  return out;
}

}  // namespace reorient
