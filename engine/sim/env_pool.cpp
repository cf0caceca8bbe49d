#include "engine/sim/env_pool.h"

#include <cmath>
#include <exception>
#include <sstream>
#include <stdexcept>

#include "engine/core/error.h"
#include "engine/core/timer.h"

namespace reorient {
namespace {

bool state_finite(const HandWorld& w) {
  return w.joint_positions().allFinite() && w.joint_velocities().allFinite() &&
         w.object_position().allFinite() && w.object_rotation().coeffs().allFinite() &&
         w.object_linear_velocity().allFinite() && w.object_angular_velocity().allFinite();
}

bool parts_finite(const ObsParts& p) {
  for (float v : p.data)
    if (!std::isfinite(v)) return false;
  return true;
}

std::string shape_of(const torch::Tensor& t) {
  std::ostringstream s;
  s << t.sizes() << " " << t.dtype();
  return s.str();
}

}  // namespace

struct EnvPool::Slot {
  std::uint64_t faults = 0;  // rebuilds of this env
  double ret = 0;            // running episode return
  int length = 0;            // running episode length
  // This step's outcome.
  float reward = 0;
  bool terminated = false, truncated = false, ended = false, fault = false;
  FinishedEpisode episode;
  // Timers (seconds) and the physics time of worlds replaced by rebuilds.
  double step_s = 0, obs_s = 0, carried_collision = 0, carried_solver = 0;
  long carried_steps = 0;
};

EnvPool::EnvPool(const EnvPoolConfig& config, const std::string& path) : config_(config) {
  // Field checks (the Rule()s) when the config was built in code rather than parsed.
  config_ = config::parse<EnvPoolConfig>(config::to_json(config), path);
  task_ = std::make_unique<ReorientTask>(config_.task);
  actor_layout_ = &obs_layout(enum_name(config_.actor_layout));
  const int n = config_.num_envs;
  envs_.resize(n);
  slots_.resize(n);
  const int workers = std::min(config_.threads, n) - 1;
  for (int t = 0; t < workers; ++t) workers_.emplace_back([this] { worker_loop(); });
  const Rng root(static_cast<std::uint64_t>(config_.seed));
  std::function<void(int)> build = [&](int i) {
    envs_[i] = std::make_unique<EnvData>(*task_, root.split(i).next_u64());
  };
  parallel_for(build);
}

EnvPool::~EnvPool() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& w : workers_) w.join();
}

void EnvPool::worker_loop() {
  std::uint64_t seen = 0;
  std::unique_lock<std::mutex> lk(mu_);
  for (;;) {
    wake_.wait(lk, [&] { return stop_ || generation_ != seen; });
    if (stop_) return;
    seen = generation_;
    const std::function<void(int)>* body = body_;
    lk.unlock();
    std::exception_ptr error;
    const int n = static_cast<int>(envs_.size());
    for (int i; (i = next_.fetch_add(1)) < n;) {
      try {
        (*body)(i);
      } catch (...) {
        if (!error) error = std::current_exception();
      }
    }
    lk.lock();
    if (error && !error_) error_ = error;
    if (--busy_ == 0) done_.notify_one();
  }
}

void EnvPool::set_goals(const GoalDistribution& goals) {
  task_->set_goals(goals);
  goals.apply_to(&config_.task);
}

void EnvPool::parallel_for(const std::function<void(int)>& body) {
  const int n = static_cast<int>(envs_.size());
  if (workers_.empty()) {
    for (int i = 0; i < n; ++i) body(i);
    return;
  }
  {
    std::lock_guard<std::mutex> lk(mu_);
    body_ = &body;
    next_.store(0);
    busy_ = static_cast<int>(workers_.size());
    error_ = nullptr;
    ++generation_;
  }
  wake_.notify_all();
  std::exception_ptr error;
  for (int i; (i = next_.fetch_add(1)) < n;) {
    try {
      body(i);
    } catch (...) {
      if (!error) error = std::current_exception();
    }
  }
  std::unique_lock<std::mutex> lk(mu_);
  done_.wait(lk, [&] { return busy_ == 0; });
  body_ = nullptr;
  if (!error) error = error_;
  lk.unlock();
  if (error) std::rethrow_exception(error);
}

void EnvPool::rebuild(int i) {
  Slot& s = slots_[i];
  const PhysicsTimers& t = envs_[i]->world().timers();
  s.carried_collision += t.collision;
  s.carried_solver += t.solver;
  s.carried_steps += t.steps;
  ++s.faults;
  const Rng root(static_cast<std::uint64_t>(config_.seed));
  envs_[i].reset();
  envs_[i] = std::make_unique<EnvData>(*task_, root.split(i).split(s.faults).next_u64());
}

PoolStep EnvPool::allocate() const {
  const std::int64_t n = num_envs();
  PoolStep out;
  out.actor_obs = torch::empty({n, actor_layout_->size()}, torch::kFloat32);
  out.critic_obs = torch::empty({n, critic_layout().size()}, torch::kFloat32);
  out.reward = torch::zeros({n}, torch::kFloat32);
  out.terminated = torch::zeros({n}, torch::kBool);
  out.truncated = torch::zeros({n}, torch::kBool);
  return out;
}

namespace {

/// Row i of both layouts from one observation: the clean critic, then the actor with the
/// actor noise (which draws the per-step noise, as every step does).
void write_rows(const ReorientTask& task, EnvData& env, const ObsLayout& actor_layout, int i,
                ObsParts* parts, float* actor, float* critic) {
  write_observation(critic_layout(), *parts, critic + std::int64_t(i) * critic_layout().size());
  env.add_actor_noise(task, parts);
  write_observation(actor_layout, *parts, actor + std::int64_t(i) * actor_layout.size());
}

}  // namespace

PoolStep EnvPool::reset() {
  PoolStep out = allocate();
  float* actor = out.actor_obs.data_ptr<float>();
  float* critic = out.critic_obs.data_ptr<float>();
  std::function<void(int)> body = [&](int i) {
    Stopwatch sw;
    envs_[i]->reset(*task_);
    slots_[i].ret = 0;
    slots_[i].length = 0;
    slots_[i].step_s += sw.lap();
    ObsParts parts;
    envs_[i]->observe(*task_, &parts, false);
    if (!parts_finite(parts)) {
      rebuild(i);
      envs_[i]->observe(*task_, &parts, false);
    }
    write_rows(*task_, *envs_[i], *actor_layout_, i, &parts, actor, critic);
    slots_[i].obs_s += sw.seconds();
  };
  parallel_for(body);
  long total = 0;
  for (const Slot& s : slots_) total += long(s.faults);
  faults_total_ = total;
  return out;
}

PoolStep EnvPool::observe() {
  PoolStep out = allocate();
  float* actor = out.actor_obs.data_ptr<float>();
  float* critic = out.critic_obs.data_ptr<float>();
  std::function<void(int)> body = [&](int i) {
    Stopwatch sw;
    ObsParts parts;
    envs_[i]->observe(*task_, &parts, false);
    write_rows(*task_, *envs_[i], *actor_layout_, i, &parts, actor, critic);
    slots_[i].obs_s += sw.seconds();
  };
  parallel_for(body);
  return out;
}

PoolStep EnvPool::step(const torch::Tensor& actions) {
  const int n = num_envs(), na = num_actions();
  if (actions.dim() != 2 || actions.size(0) != n || actions.size(1) != na ||
      !actions.is_floating_point())
    throw std::invalid_argument("EnvPool::step: actions must be a (" + std::to_string(n) + ", " +
                                std::to_string(na) + ") float tensor, got " + shape_of(actions));
  const torch::Tensor a = actions.to(torch::kCPU, torch::kFloat32).contiguous();
  const float* act = a.data_ptr<float>();
  PoolStep out = allocate();
  float* actor = out.actor_obs.data_ptr<float>();
  float* critic = out.critic_obs.data_ptr<float>();

  std::function<void(int)> body = [&](int i) {
    Slot& s = slots_[i];
    const Stopwatch total;
    const StepInfo info = envs_[i]->step(*task_, act + std::int64_t(i) * na);
    s.reward = static_cast<float>(info.reward);
    s.ret += info.reward;
    ++s.length;
    s.fault = !state_finite(envs_[i]->world());
    s.terminated = info.terminated || s.fault;
    s.truncated = info.truncated && !s.terminated;
    ObsParts parts;
    double obs_s = 0;
    bool observed = false;
    if (!s.terminated && !s.truncated) {
      const Stopwatch sw;
      envs_[i]->observe(*task_, &parts, false);
      obs_s += sw.seconds();
      observed = true;
      if (!parts_finite(parts)) s.fault = s.terminated = true, observed = false;
    }
    s.ended = s.terminated || s.truncated;
    if (s.ended) {
      s.episode = FinishedEpisode{};
      s.episode.env = i;
      s.episode.ret = s.ret;
      s.episode.length = s.length;
      s.episode.successes = info.successes;
      s.episode.dropped = info.terminated && !s.fault;
      s.episode.truncated = s.truncated;
      s.episode.fault = s.fault;
      s.episode.rot_dist = std::isfinite(info.rot_dist) ? info.rot_dist : 0.0;
      s.ret = 0;
      s.length = 0;
      if (s.fault) rebuild(i);
      else envs_[i]->reset(*task_);
    }
    if (!observed) {
      const Stopwatch sw;
      envs_[i]->observe(*task_, &parts, false);
      if (!parts_finite(parts)) {  // a fresh episode that is not finite: rebuild once more
        rebuild(i);
        envs_[i]->observe(*task_, &parts, false);
      }
      obs_s += sw.seconds();
    }
    const Stopwatch write_sw;
    write_rows(*task_, *envs_[i], *actor_layout_, i, &parts, actor, critic);
    obs_s += write_sw.seconds();
    s.obs_s += obs_s;
    s.step_s += total.seconds() - obs_s;
  };
  parallel_for(body);

  float* reward = out.reward.data_ptr<float>();
  bool* term = out.terminated.data_ptr<bool>();
  bool* trunc = out.truncated.data_ptr<bool>();
  long faults = 0;
  double ended_successes = 0;
  for (int i = 0; i < n; ++i) {
    const Slot& s = slots_[i];
    reward[i] = s.reward;
    term[i] = s.terminated;
    trunc[i] = s.truncated;
    faults += long(s.faults);
    if (s.ended) {
      out.finished.push_back(s.episode);
      ended_successes += s.episode.successes;
    }
  }
  faults_total_ = faults;
  if (!out.finished.empty()) {
    const double av = task_->config().av_factor;
    consecutive_successes_ = av * ended_successes / double(out.finished.size()) +
                             (1 - av) * consecutive_successes_;
    for (auto& e : out.finished) e.consecutive_successes = consecutive_successes_;
  }
  ++policy_steps_;
  return out;
}

PoolTimers EnvPool::timers() const {
  PoolTimers t;
  double step_s = 0;
  for (std::size_t i = 0; i < envs_.size(); ++i) {
    const Slot& s = slots_[i];
    const PhysicsTimers& w = envs_[i]->world().timers();
    t.collision += s.carried_collision + w.collision;
    t.solver += s.carried_solver + w.solver;
    t.physics_steps += s.carried_steps + w.steps;
    t.observation += s.obs_s;
    step_s += s.step_s;
  }
  t.other = std::max(0.0, step_s - t.collision - t.solver);
  t.policy_steps = policy_steps_ * long(envs_.size());
  return t;
}

void EnvPool::reset_timers() {
  for (std::size_t i = 0; i < envs_.size(); ++i) {
    envs_[i]->world().reset_timers();
    Slot& s = slots_[i];
    s.step_s = s.obs_s = s.carried_collision = s.carried_solver = 0;
    s.carried_steps = 0;
  }
  policy_steps_ = 0;
}

}  // namespace reorient
