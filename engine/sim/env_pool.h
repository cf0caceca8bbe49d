// N reorientation environments stepped in parallel, with automatic resets and batched libtorch
// tensors in and out. E = num_envs; every tensor is on the CPU.
//
//   step(actions)   actions (E, 20) float32 in [-1, 1] (other float dtypes are converted;
//                   values are clipped and non-finite entries read as 0 by the env)
//   -> actor_obs    (E, A) float32, the named actor layout: "teacher" 154 | "proprio" 133, with
//                   the actor noise of the randomisation config
//      critic_obs   (E, 190) float32, the critic layout, noise-free
//      reward       (E) float32, reward of the step just taken
//      terminated   (E) bool: object dropped, or a numerical fault (below)
//      truncated    (E) bool: time-out or success cap
//      finished     one FinishedEpisode per episode that ended in this step, in env order
//   An env whose episode ended is reset inside step: its observation rows are the first of its
//   new episode (engine/learn/vec_env.h).
//
// Parallelism: a fixed pool of `threads - 1` std::threads plus the calling thread; each step the
// threads take envs one at a time from a shared counter (dynamic load balance: contact-rich envs
// cost more). Every env owns its Bullet world and its random streams, and writes only its own
// rows, so the results do not depend on the thread count or on which thread ran which env.
//
// Seeds: env i is built from Rng(seed).split(i). A numerical fault (a non-finite joint, object or
// observation value after a step) rebuilds that env from Rng(seed).split(i).split(k) for its k-th
// fault (a reset alone cannot be trusted to clear NaN from Bullet's caches); the step reports it
// as terminated, the episode as `fault`, and faults() counts them.
#pragma once

#include <torch/torch.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/episode.h"
#include "engine/sim/reorient_env.h"

namespace reorient {

/// The actor's observation layout (observations.h); the layout's name is enum_name(value).
enum class ActorLayout { kTeacher, kProprio };
REORIENT_ENUM_NAMES(ActorLayout, {ActorLayout::kTeacher, "teacher"},
                    {ActorLayout::kProprio, "proprio"})

struct EnvPoolConfig {
  TaskConfig task;
  int num_envs = 16;
  int threads = 1;                      ///< threads stepping the envs (the caller included)
  ActorLayout actor_layout = ActorLayout::kTeacher;  ///< "teacher" (154) | "proprio" (133)
  std::int64_t seed = 0;

  template <class V>
  void visit(V& v) {
    v("task", task, "the reorientation task and its domain randomisation");
    v("num_envs", num_envs, "environments stepped together", Rule().ge(1).le(65536));
    v("threads", threads, "threads stepping the environments", Rule().ge(1).le(256));
    v("actor_layout", actor_layout, "actor observation layout");
    v("seed", seed, "seed of every environment's random streams", Rule().ge(0));
  }
};

struct PoolStep {
  torch::Tensor actor_obs, critic_obs, reward, terminated, truncated;
  std::vector<FinishedEpisode> finished;
};

/// Accumulated wall time over all envs (seconds of CPU work, summed over threads).
struct PoolTimers {
  double collision = 0;    ///< Bullet collision detection
  double solver = 0;       ///< the rest of the physics steps
  double observation = 0;  ///< observation parts and layouts
  double other = 0;        ///< actions, reward, resets (env step minus physics)
  long physics_steps = 0;
  long policy_steps = 0;
};

class EnvPool {
 public:
  /// Throws ConfigError naming the field (prefix `path`) for an invalid config.
  explicit EnvPool(const EnvPoolConfig& config, const std::string& path = "config");
  ~EnvPool();
  EnvPool(const EnvPool&) = delete;
  EnvPool& operator=(const EnvPool&) = delete;

  const EnvPoolConfig& config() const { return config_; }
  const ReorientTask& task() const { return *task_; }
  int num_envs() const { return static_cast<int>(envs_.size()); }
  int num_actions() const { return task_->num_actions(); }
  const ObsLayout& actor_layout() const { return *actor_layout_; }
  const ObsLayout& critic_layout() const { return reorient::critic_layout(); }
  int threads() const { return config_.threads; }

  /// Resets every env (a new episode from its current random stream) and returns the first
  /// observations (reward 0, no flags).
  PoolStep reset();
  /// The observations of every env's current state without stepping (reward 0, no flags): what
  /// a caller that changed an env between steps (EnvData::set_goal) gives its policy next.
  PoolStep observe();
  /// One policy step of every env; see the file comment for shapes.
  PoolStep step(const torch::Tensor& actions);

  /// Numerical faults so far (each rebuilt its env).
  long faults() const { return faults_total_; }
  /// IsaacLab's consecutive-successes metric: after a step in which episodes ended,
  /// cs = av_factor * mean(successes of those episodes) + (1 - av_factor) * cs.
  double consecutive_successes() const { return consecutive_successes_; }

  PoolTimers timers() const;
  void reset_timers();

  /// What every env draws its next goals from (goal_curriculum.h); the goals they hold stay
  /// until reached or until their episode ends. config().task follows. Not while a step runs.
  void set_goals(const GoalDistribution& goals);

  /// Direct access (renderer poses, tests). Not while a step runs.
  EnvData& env(int i) { return *envs_.at(i); }
  const EnvData& env(int i) const { return *envs_.at(i); }

 private:
  struct Slot;  // per-env bookkeeping
  void parallel_for(const std::function<void(int)>& body);
  void worker_loop();
  bool observation_finite(const float* critic) const;
  void rebuild(int i);
  PoolStep allocate() const;

  EnvPoolConfig config_;
  std::unique_ptr<ReorientTask> task_;
  const ObsLayout* actor_layout_ = nullptr;
  std::vector<std::unique_ptr<EnvData>> envs_;
  std::vector<Slot> slots_;
  long faults_total_ = 0;
  double consecutive_successes_ = 0;

  // The thread pool: a generation counter wakes the workers; `next_` hands out env indices.
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable wake_, done_;
  const std::function<void(int)>* body_ = nullptr;
  std::uint64_t generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
  std::atomic<int> next_{0};
  std::exception_ptr error_;  ///< first exception of a worker in this parallel_for
  long policy_steps_ = 0;     ///< step() calls since reset_timers
};

}  // namespace reorient
