#include "engine/jobs/estimator_vec_env.h"

#include <algorithm>

#include "engine/assets/objects.h"
#include "engine/core/error.h"
#include "engine/nn/threads.h"
#include "engine/sim/observations.h"

namespace reorient {
namespace {

const EnvPoolConfig& teacher_checked(const EnvPoolConfig& env, const std::string& path) {
  if (env.actor_layout != ActorLayout::kTeacher)
    throw ConfigError(path + ".actor_layout",
                      "the estimated pose replaces fields of the 'teacher' layout, got '" +
                          std::string(enum_name(env.actor_layout)) + "'");
  return env;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const std::size_t i = std::size_t(pos);
  const double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

json error_figures(const std::vector<double>& v) {
  long a = 0, b = 0;
  for (double x : v) a += x <= 0.1, b += x <= 0.3;
  const double n = std::max<double>(1, double(v.size()));
  return {{"median", quantile(v, 0.5)}, {"p90", quantile(v, 0.9)},
          {"within_0.1", double(a) / n}, {"within_0.3", double(b) / n}};
}

json time_figures(const std::vector<double>& ms) {
  double sum = 0;
  for (double x : ms) sum += x;
  return {{"mean", ms.empty() ? 0.0 : sum / double(ms.size())},
          {"median", quantile(ms, 0.5)}, {"p90", quantile(ms, 0.9)}};
}

}  // namespace

json summarise_estimates(const std::vector<EstimateRecord>& records) {
  std::vector<double> rot, sym, trans, ms, tracked_ms;
  long ok = 0, substituted = 0, global = 0;
  for (const EstimateRecord& r : records) {
    ok += r.ok;
    substituted += r.substituted;
    global += r.stage == perception::EstimateStage::kGlobal ||
              r.stage == perception::EstimateStage::kRefined;
    ms.push_back(1e3 * r.seconds);
    if (r.stage == perception::EstimateStage::kTracked) tracked_ms.push_back(1e3 * r.seconds);
    if (r.has_pose) {
      rot.push_back(r.rot_err), sym.push_back(r.rot_err_sym), trans.push_back(1e3 * r.trans_err);
    }
  }
  const double n = std::max<double>(1, double(records.size()));
  return {{"estimates", records.size()},
          {"ok_rate", double(ok) / n},
          {"substituted_rate", double(substituted) / n},
          {"global_rate", double(global) / n},
          {"rot_err", error_figures(rot)},
          {"rot_err_sym", error_figures(sym)},
          {"trans_err_mm", {{"median", quantile(trans, 0.5)}, {"p90", quantile(trans, 0.9)}}},
          {"ms_per_estimate", time_figures(ms)},
          {"ms_per_tracked_estimate", time_figures(tracked_ms)}};
}

EstimatorVecEnv::EstimatorVecEnv(const EnvPoolConfig& env, const VisionConfig& vision,
                                 const perception::PoseEstimatorConfig& estimator,
                                 bool substitute, const std::string& path,
                                 const std::string& vision_path)
    : sim_(teacher_checked(env, path), path),
      observer_(sim_.pool().task(), sim_.pool().num_envs(), vision,
                static_cast<std::uint64_t>(env.seed) * 0x9E3779B97F4A7C15ULL + 0x657374ULL,
                vision_path),
      substitute_(substitute),
      symmetry_(perception::symmetry_of(env.task.object)) {
  estimator_ = std::make_unique<perception::PoseEstimator>(
      library_object(env.task.object).mesh, estimator, static_cast<std::uint64_t>(env.seed) + 1);
  trackers_.reserve(std::size_t(sim_.pool().num_envs()));
  for (int i = 0; i < sim_.pool().num_envs(); ++i) trackers_.emplace_back(*estimator_);
}

EstimatorVecEnv::~EstimatorVecEnv() = default;

PointCloud EstimatorVecEnv::observed(int e) const {
  const torch::Tensor cur = last_.current[e].contiguous();
  const torch::Tensor mask = last_.current_mask[e].contiguous();
  const int N = int(cur.size(0));
  const float* rows = cur.data_ptr<float>();
  const std::uint8_t* m = mask.data_ptr<std::uint8_t>();
  PointCloud cloud;
  cloud.reserve(std::size_t(N));
  for (int i = 0; i < N; ++i)
    if (m[i]) cloud.push_back(Eigen::Map<const Eigen::Vector3f>(rows + 6 * i),
                              Eigen::Map<const Eigen::Vector3f>(rows + 6 * i + 3));
  return cloud;
}

PointCloud EstimatorVecEnv::model_at_estimate(int e) const {
  const perception::PoseTracker& t = tracker(e);
  if (!t.has_last()) return {};
  PointCloud model = estimator_->model_cloud();
  const Eigen::Isometry3f pose = t.last().pose.cast<float>();
  for (std::size_t i = 0; i < model.size(); ++i) model.xyz(i) = pose * Eigen::Vector3f(model.xyz(i));
  return model;
}

Eigen::Isometry3d EstimatorVecEnv::truth(int e) {
  return observer_.shift().cast<double>() * sim_.pool().env(e).poses().object;
}

learn::VecEnvSpec EstimatorVecEnv::spec() const { return sim_.spec(); }

learn::VecStep EstimatorVecEnv::finish(learn::VecStep s, const std::vector<bool>& restarted) {
  EnvPool& pool = sim_.pool();
  const int E = pool.num_envs();
  std::vector<const EnvData*> envs(static_cast<std::size_t>(E));
  for (int e = 0; e < E; ++e) envs[e] = &pool.env(e);
  last_ = observer_.observe(envs);
  torch::Tensor actor = s.actor_obs.contiguous();
  const int dim = int(actor.size(1));
  std::vector<EstimateRecord> step(static_cast<std::size_t>(E));
  nn::parallel_for_dynamic(E, [&](std::int64_t e) {
    perception::PoseTracker& tracker = trackers_[std::size_t(e)];
    if (restarted[std::size_t(e)]) tracker.reset();
    const perception::PoseEstimate est = tracker.update(observed(int(e)));
    const EnvData& env = *envs[std::size_t(e)];
    const Eigen::Isometry3d truth = this->truth(int(e));  // rig frame
    EstimateRecord& r = step[std::size_t(e)];
    r.env = int(e);
    r.episode_step = env.episode_steps();
    r.ok = est.ok;
    r.stage = est.stage;
    r.fitness = est.fitness, r.rmse = est.rmse, r.seconds = est.seconds, r.points = est.points;
    if (tracker.has_last()) {
      r.has_pose = true;
      const Eigen::Isometry3d& pose = tracker.last().pose;
      r.rot_err = perception::rotation_error(pose.linear(), truth.linear());
      r.rot_err_sym = perception::rotation_error(pose.linear(), truth.linear(), symmetry_);
      r.trans_err = (pose.translation() - truth.translation()).norm();
      if (substitute_) {
        write_object_pose_fields(pool.task(), env.goal(),
                                 observer_.shift().cast<double>().inverse() * pose,
                                 actor.data_ptr<float>() + e * dim);
        r.substituted = true;
      }
    }
  });
  records_.insert(records_.end(), step.begin(), step.end());
  s.actor_obs = actor;
  return s;
}

learn::VecStep EstimatorVecEnv::reset() {
  learn::VecStep s = sim_.reset();
  return finish(std::move(s), std::vector<bool>(std::size_t(sim_.pool().num_envs()), true));
}

learn::VecStep EstimatorVecEnv::observe() {
  return finish(sim_.observe(), std::vector<bool>(std::size_t(sim_.pool().num_envs()), false));
}

learn::VecStep EstimatorVecEnv::step(const torch::Tensor& actions) {
  learn::VecStep s = sim_.step(actions);
  const int E = sim_.pool().num_envs();
  std::vector<bool> restarted(static_cast<std::size_t>(E));
  const torch::Tensor done = (s.terminated | s.truncated).contiguous();
  for (int e = 0; e < E; ++e) restarted[std::size_t(e)] = done[e].item<bool>();
  return finish(std::move(s), restarted);
}

}  // namespace reorient
