#include "engine/sim/reorient_env.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "engine/assets/objects.h"
#include "engine/core/error.h"
#include "engine/core/numbers.h"
#include "engine/geometry/so3.h"

namespace reorient {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;

// Palm point under the object's spawn position (palm frame): centre of the flat palm face.
const Vector3d kPalmSpawnPoint(0.005, -0.012, 0.055);

// IsaacLab's orientation scheme Rx(pi u0) Ry(pi u1), u ~ U(-1, 1).
Quaterniond isaaclab_rotation(Rng& rng) {
  const double a = kPi * rng.uniform(-1, 1), b = kPi * rng.uniform(-1, 1);
  return Quaterniond(Eigen::AngleAxisd(a, Vector3d::UnitX())) *
         Quaterniond(Eigen::AngleAxisd(b, Vector3d::UnitY()));
}

void put(float* dst, const Vector3d& v) {
  for (int i = 0; i < 3; ++i) dst[i] = static_cast<float>(v[i]);
}
void put(float* dst, const Quaterniond& q) {
  const Quaterniond c = so3::canonical(q.normalized());
  dst[0] = float(c.w()), dst[1] = float(c.x()), dst[2] = float(c.y()), dst[3] = float(c.z());
}

double log_uniform(Rng& rng, const std::array<double, 2>& r) {
  return std::exp(rng.uniform(std::log(r[0]), std::log(r[1]) + 1e-300));
}
double uniform(Rng& rng, const std::array<double, 2>& r) {
  return r[0] == r[1] ? r[0] : rng.uniform(r[0], r[1]);
}

}  // namespace

void RandomizationConfig::validate(const std::string& path) const {
  auto check = [&](const char* name, const std::array<double, 2>& r) {
    if (r[0] > r[1]) throw ConfigError(path + "." + name, "range must have lo <= hi");
  };
  check("object_scale", object_scale);
  check("object_mass_scale", object_mass_scale);
  check("friction", friction);
  check("stiffness_scale", stiffness_scale);
  check("damping_scale", damping_scale);
}

RandomizationConfig paper_randomization() {
  RandomizationConfig r;
  r.object_scale = {0.95, 1.05};
  r.object_mass_scale = {0.5, 1.5};
  r.friction = {0.7, 1.3};
  r.stiffness_scale = {0.75, 1.5};
  r.damping_scale = {0.3, 3.0};
  r.action_noise_std = 0.05;
  r.action_bias_std = 0.015;
  r.obs_noise_std = 0.002;
  r.obs_bias_std = 0.0001;
  return r;
}

void TaskConfig::validate(const std::string& path) const {
  const auto& names = object_names();
  if (std::find(names.begin(), names.end(), object) == names.end())
    throw ConfigError(path + ".object", "unknown object \"" + object + "\"; valid: " + join(names));
  if (goal_angle[0] > goal_angle[1])
    throw ConfigError(path + ".goal_angle", "range must have lo <= hi");
  randomization.validate(path + ".randomization");
}

ReorientTask::ReorientTask(const TaskConfig& config)
    : config_(config), hand_(shadow_hand()) {
  config_.validate("config");
  object_shape_ = object_shape_for(library_object(config_.object));
  p_default_ = Vector3d(config_.object_default_pos[0], config_.object_default_pos[1],
                        config_.object_default_pos[2]);
  p_ref_ = p_default_ - Vector3d(0, 0, 0.04);
  // Palm frame in the world: fingers (+z) along -y, palm normal (-y) up, then the roll about
  // the hand's long axis through the spawn point.
  Eigen::Matrix3d r_palm;
  r_palm << -1, 0, 0, 0, 0, -1, 0, -1, 0;
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(config_.palm_roll, Vector3d::UnitY()).toRotationMatrix();
  const Vector3d surface = p_default_ - Vector3d(0, 0, config_.spawn_height);
  Eigen::Isometry3d palm = Eigen::Isometry3d::Identity();
  palm.linear() = roll * r_palm;
  palm.translation() = surface - palm.linear() * kPalmSpawnPoint;
  frame_ = palm;
  // Forearm base: palm = base * T(wrist) * T(palm) at q = 0.
  const HandLink& w = hand_.links[0];
  const HandLink& p = hand_.links[hand_.palm];
  Eigen::Isometry3d chain = Eigen::Isometry3d::Identity();
  chain.translate(w.pos).rotate(w.rot).translate(p.pos).rotate(p.rot);
  base_ = palm * chain.inverse();
  const int na = hand_.num_actuated();
  act_lo_.resize(na);
  act_hi_.resize(na);
  for (int i = 0; i < na; ++i) {
    act_lo_[i] = hand_.links[hand_.actuated[i]].lower;
    act_hi_[i] = hand_.links[hand_.actuated[i]].upper;
  }
}

ReorientTask::RewardTerms ReorientTask::reward(const Vector3d& p, const Quaterniond& q_obj,
                                               const Quaterniond& q_goal,
                                               const Eigen::VectorXf& action) const {
  RewardTerms t;
  t.goal_dist = (p - p_ref_).norm();
  // IsaacLab's 2 asin(min(|vec(q_obj q_goal^-1)|, 1)) in the stable atan2 form (the same
  // angle, within 1e-12 below 3.1 rad; asin loses digits near pi).
  t.rot_dist = so3::geodesic(q_obj, q_goal);
  t.success = t.rot_dist <= config_.success_tolerance;
  t.fell = t.goal_dist >= config_.fall_dist;
  t.reward = config_.dist_reward_scale * t.goal_dist +
             config_.rot_reward_scale / (t.rot_dist + config_.rot_eps) +
             config_.action_penalty_scale * double(action.squaredNorm()) +
             (t.success ? config_.reach_goal_bonus : 0.0) + (t.fell ? config_.fall_penalty : 0.0);
  return t;
}

void ReorientTask::set_goals(const GoalDistribution& goals) {
  TaskConfig next = config_;
  goals.apply_to(&next);
  next.validate("goals");
  config_ = std::move(next);
}

Quaterniond ReorientTask::sample_goal(Rng& rng, const Quaterniond& current) const {
  if (config_.goal_sampling == GoalSampling::kUniform) return so3::random_uniform(rng);
  if (config_.goal_sampling == GoalSampling::kIsaacLab) return isaaclab_rotation(rng);
  // GoalSampling::kRelative
  const double theta = uniform(rng, config_.goal_angle);
  Vector3d axis;
  if (config_.goal_axis == GoalAxis::kRandom) {
    axis = so3::random_axis(rng);
  } else {
    axis = config_.goal_axis == GoalAxis::kX   ? Vector3d::UnitX()
           : config_.goal_axis == GoalAxis::kY ? Vector3d::UnitY()
                                               : Vector3d::UnitZ();
    if (rng.uniform(0, 1) < 0.5) axis = -axis;
  }
  return (Quaterniond(Eigen::AngleAxisd(theta, axis)) * current.normalized()).normalized();
}

EnvData::EnvData(const ReorientTask& task, std::uint64_t seed)
    : rng_(seed), obs_rng_(Rng(seed).split(1)) {
  const TaskConfig& c = task.config();
  const RandomizationConfig& dr = c.randomization;
  PhysicsParams params;
  params.dt = c.dt;
  params.solver_iterations = c.solver_iterations;
  params.friction = c.friction;
  object_scale_ = uniform(rng_, dr.object_scale);
  params.object_scale = object_scale_;
  params.object_mass_scale = uniform(rng_, dr.object_mass_scale);
  world_ = std::make_unique<HandWorld>(task.hand(), task.hand_base(), task.object_shape(), params);
  const int n = task.hand().num_joints();
  prev_targets_ = cur_targets_ = Eigen::VectorXd::Zero(n);
  actions_ = action_bias_ = Eigen::VectorXf::Zero(task.num_actions());
  obs_bias_ = Eigen::VectorXf::Zero(teacher_layout().size());
  reset(task);
}

void EnvData::reset(const ReorientTask& task) {
  const TaskConfig& c = task.config();
  const HandModel& hand = task.hand();
  const int n = hand.num_joints();
  // Object.
  Vector3d p = task.default_object_pos();
  for (int i = 0; i < 3; ++i) p[i] += c.reset_position_noise * rng_.uniform(-1, 1);
  Quaterniond rot = Quaterniond::Identity();
  if (c.object_reset_rotation == ResetRotation::kIsaacLab) rot = isaaclab_rotation(rng_);
  else if (c.object_reset_rotation == ResetRotation::kUniform) rot = so3::random_uniform(rng_);
  // Hand: q = default + noise * (dmin + (dmax - dmin) * u / 2), u ~ U(-1, 1) (IsaacLab), clamped.
  Eigen::VectorXd& q = q_;
  Eigen::VectorXd& qd = qd_;
  q.resize(n);
  qd.resize(n);
  for (int j = 0; j < n; ++j) {
    const HandLink& l = hand.links[j];
    const double u = rng_.uniform(-1, 1);
    const double dmin = l.lower, dmax = l.upper;  // default joint positions are 0
    q[j] = std::clamp(c.reset_dof_pos_noise * (dmin + (dmax - dmin) * 0.5 * u), l.lower, l.upper);
    qd[j] = c.reset_dof_vel_noise * rng_.uniform(-1, 1);
  }
  for (const auto& [d, m] : hand.coupled) q[d] = std::clamp(q[m], hand.links[d].lower,
                                                            hand.links[d].upper), qd[d] = qd[m];
  world_->set_state(q, qd, p, rot, Vector3d::Zero(), Vector3d::Zero());
  prev_targets_ = cur_targets_ = q;
  world_->set_targets(cur_targets_);
  actions_.setZero();
  goal_ = task.sample_goal(rng_, rot);
  episode_steps_ = 0;
  successes_ = 0;
  // Per-episode randomisation.
  const RandomizationConfig& dr = c.randomization;
  world_->set_friction(c.friction * uniform(rng_, dr.friction));
  for (int j = 0; j < n; ++j)
    world_->set_gain_scale(j, log_uniform(rng_, dr.stiffness_scale),
                           log_uniform(rng_, dr.damping_scale));
  for (int i = 0; i < action_bias_.size(); ++i)
    action_bias_[i] = float(dr.action_bias_std > 0 ? rng_.normal(0, dr.action_bias_std) : 0.0);
  for (int i = 0; i < obs_bias_.size(); ++i)
    obs_bias_[i] = float(dr.obs_bias_std > 0 ? rng_.normal(0, dr.obs_bias_std) : 0.0);
}

StepInfo EnvData::step(const ReorientTask& task, const float* action) {
  const TaskConfig& c = task.config();
  const HandModel& hand = task.hand();
  const int na = task.num_actions();
  const double noise = c.randomization.action_noise_std;
  for (int i = 0; i < na; ++i) {
    const float a = std::isfinite(action[i]) ? std::clamp(action[i], -1.f, 1.f) : 0.f;
    actions_[i] = a;
  }
  for (int i = 0; i < na; ++i) {
    double a = actions_[i] + action_bias_[i] + (noise > 0 ? rng_.normal(0, noise) : 0.0);
    a = std::clamp(a, -1.0, 1.0);
    const int j = hand.actuated[i];
    const double lo = task.action_lower()[i], hi = task.action_upper()[i];
    const double target = 0.5 * (a + 1.0) * (hi - lo) + lo;
    const double alpha = c.act_moving_average;
    cur_targets_[j] = std::clamp(alpha * target + (1 - alpha) * prev_targets_[j], lo, hi);
  }
  for (const auto& [d, m] : hand.coupled) cur_targets_[d] = cur_targets_[m];
  prev_targets_ = cur_targets_;
  world_->set_targets(cur_targets_);
  for (int s = 0; s < c.decimation; ++s) world_->step();
  ++episode_steps_;

  const auto t = task.reward(world_->object_position(), world_->object_rotation(), goal_,
                             actions_);
  StepInfo info;
  info.reward = t.reward;
  info.goal_dist = t.goal_dist;
  info.rot_dist = t.rot_dist;
  info.success = t.success;
  if (t.success) {
    ++successes_;
    goal_ = task.sample_goal(rng_, world_->object_rotation());
    if (c.max_consecutive_success > 0) episode_steps_ = 0;
  }
  world_->joint_positions(&q_);
  const bool finite = world_->object_position().allFinite() && q_.allFinite();
  info.terminated = t.fell || !finite;
  info.truncated = episode_steps_ >= c.episode_length ||
                   (c.max_consecutive_success > 0 && successes_ >= c.max_consecutive_success);
  info.successes = successes_;
  info.episode_steps = episode_steps_;
  if (!std::isfinite(info.reward)) info.reward = 0;
  return info;
}

StepInfo EnvData::step_auto(const ReorientTask& task, const float* action) {
  StepInfo info = step(task, action);
  if (info.terminated || info.truncated) reset(task);
  return info;
}

void EnvData::observe(const ReorientTask& task, ObsParts* parts, bool noisy) const {
  const TaskConfig& c = task.config();
  const HandModel& hand = task.hand();
  const Eigen::Isometry3d inv = task.hand_frame().inverse();
  const Quaterniond r_inv(inv.rotation());
  world_->joint_positions(&q_);
  world_->joint_velocities(&qd_);
  const Eigen::VectorXd& q = q_;
  const Eigen::VectorXd& qd = qd_;
  const float vs = float(c.vel_obs_scale);
  float* jp = parts->part(ObsPart::kJointPos);
  float* jv = parts->part(ObsPart::kJointVel);
  for (int j = 0; j < hand.num_joints(); ++j) {
    const double lo = hand.links[j].lower, hi = hand.links[j].upper;
    jp[j] = float((2 * q[j] - hi - lo) / (hi - lo));
    jv[j] = vs * float(qd[j]);
  }
  const std::vector<Eigen::Isometry3d>& poses = link_poses_;
  const std::vector<Vector3d>& lin = link_lin_;
  const std::vector<Vector3d>& ang = link_ang_;
  const std::vector<Eigen::Matrix<double, 6, 1>>& wrench = tip_wrenches_;
  world_->link_poses(&link_poses_);
  world_->link_velocities(&link_lin_, &link_ang_);
  world_->fingertip_wrenches(&tip_wrenches_);
  for (std::size_t k = 0; k < hand.fingertips.size(); ++k) {
    const int l = hand.fingertips[k];
    const Eigen::Isometry3d local = inv * poses[l];
    put(parts->part(ObsPart::kTipPos) + 3 * k, local.translation());
    put(parts->part(ObsPart::kTipQuat) + 4 * k, Quaterniond(local.rotation()));
    put(parts->part(ObsPart::kTipVel) + 6 * k, r_inv * lin[l]);
    put(parts->part(ObsPart::kTipVel) + 6 * k + 3, r_inv * ang[l] * c.vel_obs_scale);
    const double ft = c.force_torque_obs_scale;
    put(parts->part(ObsPart::kTipWrench) + 6 * k, r_inv * Vector3d(wrench[k].head<3>()) * ft);
    put(parts->part(ObsPart::kTipWrench) + 6 * k + 3, r_inv * Vector3d(wrench[k].tail<3>()) * ft);
  }
  std::copy(actions_.data(), actions_.data() + actions_.size(), parts->part(ObsPart::kActions));
  const Vector3d p_obj = inv * world_->object_position();
  const Quaterniond q_obj = r_inv * world_->object_rotation();
  const Vector3d p_goal = inv * task.p_ref();
  const Quaterniond q_goal = r_inv * goal_;
  put(parts->part(ObsPart::kObjectPos), p_obj);
  put(parts->part(ObsPart::kObjectQuat), q_obj);
  put(parts->part(ObsPart::kObjectLinVel), r_inv * world_->object_linear_velocity());
  put(parts->part(ObsPart::kObjectAngVel),
      r_inv * world_->object_angular_velocity() * c.vel_obs_scale);
  put(parts->part(ObsPart::kGoalPos), p_goal);
  put(parts->part(ObsPart::kGoalQuat), q_goal);
  put(parts->part(ObsPart::kRelPos), q_goal.conjugate() * (p_obj - p_goal));
  put(parts->part(ObsPart::kRelQuat), q_obj * q_goal.conjugate());
  if (noisy) add_actor_noise(task, parts);
}

void write_object_pose_fields(const ReorientTask& task, const Eigen::Quaterniond& goal,
                              const Eigen::Isometry3d& object, float* teacher_row) {
  const Eigen::Isometry3d inv = task.hand_frame().inverse();
  const Quaterniond r_inv(inv.rotation());
  const Vector3d p_obj = inv * object.translation();
  const Quaterniond q_obj = r_inv * Quaterniond(object.rotation());
  const Vector3d p_goal = inv * task.p_ref();
  const Quaterniond q_goal = r_inv * goal;
  const ObsLayout& t = teacher_layout();
  put(teacher_row + t.offset(ObsPart::kObjectPos), p_obj);
  put(teacher_row + t.offset(ObsPart::kObjectQuat), q_obj);
  put(teacher_row + t.offset(ObsPart::kRelPos), q_goal.conjugate() * (p_obj - p_goal));
  put(teacher_row + t.offset(ObsPart::kRelQuat), q_obj * q_goal.conjugate());
}

void EnvData::add_actor_noise(const ReorientTask& task, ObsParts* parts) const {
  // Actor noise over the teacher layout (proprio is its prefix).
  const double std = task.config().randomization.obs_noise_std;
  const ObsLayout& t = teacher_layout();
  int off = 0;
  for (ObsPart p : t.parts) {
    float* v = parts->part(p);
    for (int i = 0; i < obs_part_size(p); ++i)
      v[i] += obs_bias_[off + i] + float(std > 0 ? obs_rng_.normal(0, std) : 0.0);
    off += obs_part_size(p);
  }
}

void EnvData::observe(const ReorientTask& task, const ObsLayout& layout, float* out,
                      bool noisy) const {
  ObsParts parts;
  observe(task, &parts, noisy);
  write_observation(layout, parts, out);
}

EnvData::Poses EnvData::poses() const {
  Poses p;
  world_->link_poses(&p.links);
  p.object = Eigen::Isometry3d::Identity();
  p.object.translate(world_->object_position());
  p.object.rotate(world_->object_rotation());
  p.goal = goal_;
  return p;
}

}  // namespace reorient
