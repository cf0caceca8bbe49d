// PPO's on-policy runner (RSL-RL runners/): collect num_steps_per_env steps of every env with
// the stochastic policy, GAE, update; metrics to a RunContext; checkpoints and exact resume.
//
// Example:
//   learn::PointReachEnv env(env_cfg);
//   learn::IdentityActorInput input(env.spec());
//   learn::PpoRunner runner(env, input, learn::ppo_preset("small"));
//   runner.train(ctx);   // resumes from ctx.resume_from(), checkpoints to artifacts/policy.pt
#pragma once

#include <torch/torch.h>

#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/core/run_context.h"
#include "engine/learn/collective.h"
#include "engine/learn/ppo.h"
#include "engine/learn/ppo_actor_input.h"
#include "engine/learn/vec_env.h"

namespace reorient::learn {

/// Optional interface of a VecEnv whose complete state (bodies, step counters, RNG streams) can
/// be saved: with it, a resumed run continues bit for bit; without it the env is reset on resume.
class ResumableEnv {
 public:
  virtual ~ResumableEnv() = default;
  virtual json save_state() const = 0;
  virtual void load_state(const json& state) = 0;  ///< throws RunError on a mismatched state
};

/// One iteration's figures. Episode figures are means over the last 100 finished episodes
/// (RSL-RL's window); `episode` holds, under their metric names, the means of the episode
/// records' figures: episode_return, episode_length, success_rate (episodes with a success),
/// successes, consecutive_successes, dropped, rot_dist, fault.
struct IterationStats {
  int iteration = 0;          ///< 1-based: the iteration just completed
  UpdateStats update;
  double mean_reward = 0;     ///< mean env reward per step over the rollout
  std::vector<std::pair<std::string, double>> episode;
  int episodes_finished = 0;  ///< in this iteration
  double collection_s = 0, learn_s = 0, env_steps_per_s = 0;
};

/// Means over an episode window of every figure an episode record carries, under the metric
/// names of IterationStats::episode (empty for an empty window).
std::vector<std::pair<std::string, double>> episode_window_means(
    const std::deque<FinishedEpisode>& window);

class PpoRunner {
 public:
  /// Builds the actor-critic (actor width input.dim(), critic width spec.critic_dim), Adam and the
  /// storage; seeds init, sampling and permutations from cfg.runner.seed; resets the env.
  /// Throws ConfigError("config.ppo.algorithm.num_mini_batches") when the rollout is smaller
  /// than the number of mini-batches.
  PpoRunner(VecEnv& env, ActorInput& input, const PpoConfig& cfg,
            const std::string& config_path = "config.ppo");

  /// One collect + update. Throws RunError on a non-finite loss (nothing is stepped).
  IterationStats iterate();
  /// Until cfg.runner.iterations: resumes from ctx.resume_from() when set, writes metrics every
  /// log_interval, checkpoints `checkpoint_name` every save_interval, at the end and when
  /// ctx.should_stop() (then returns false). A non-finite loss throws RunError and leaves the
  /// last checkpoint as it was. `on_iteration` (optional) sees every iteration's stats.
  bool train(RunContext& ctx, const std::string& checkpoint_name = "policy.pt",
             const std::function<void(const IterationStats&)>& on_iteration = {});

  /// Checkpoint: actor-critic + normalisers, Adam, iteration, lr, sampling RNG, current
  /// observations, episode window and (ResumableEnv) the env state. Without `with_optimizer`
  /// Adam's moments (two thirds of the file) are left out: the best checkpoint, which is what
  /// evaluation and shipping read.
  void save(const std::filesystem::path& path, bool with_optimizer = true) const;
  /// Restores what save() wrote. Returns true when the env state was restored too (exact resume).
  /// A checkpoint without Adam's state continues with fresh moments (optimizer_restored() false).
  bool load(const std::filesystem::path& path);
  bool optimizer_restored() const { return optimizer_restored_; }

  /// Data parallel over `c`'s ranks (engine/learn/collective.h), each with its own `env` (seeded
  /// apart by the caller): every rank takes rank 0's parameters and normalisers, draws its own
  /// action noise, merges all ranks' observation moments and advantage statistics, steps on the
  /// mean gradient; only rank 0 writes checkpoints and metrics (env_steps_per_s counts all
  /// ranks' steps); a stop requested on any rank stops all at the same iteration. A resumed
  /// rank other than 0 takes the checkpoint's model but starts new episodes. Call before train().
  void distribute(std::shared_ptr<Collective> c);

  /// State of the caller that lives in the checkpoint (a goal curriculum's stage): save() stores
  /// what `save` returns under "job_state"; load() hands it to `load` (null when the checkpoint
  /// has none), before the env is reset or restored.
  void keep_state(std::function<json()> save, std::function<void(const json&)> load);

  int iteration() const { return iteration_; }
  ActorCritic model() const { return model_; }
  Ppo& algorithm() { return *ppo_; }
  const PpoConfig& config() const { return cfg_; }

 private:
  void observe(const VecStep& step);

  VecEnv& env_;
  ActorInput& input_;
  PpoConfig cfg_;
  VecEnvSpec spec_;
  ActorCritic model_{nullptr};
  std::unique_ptr<Ppo> ppo_;
  std::unique_ptr<RolloutStorage> storage_;
  torch::Generator gen_;
  torch::Tensor actor_obs_, critic_obs_;  ///< current (E, Da), (E, Dc)
  std::deque<FinishedEpisode> window_;    ///< last 100 finished episodes
  int iteration_ = 0;
  bool optimizer_restored_ = true;
  std::shared_ptr<Collective> collective_;
  std::function<json()> save_job_state_;
  std::function<void(const json&)> load_job_state_;
};

}  // namespace reorient::learn
