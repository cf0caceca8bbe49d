// The evaluation protocol of reorientation policies (the paper's Table 2), shared by policy.eval,
// policy.train's periodic validation and sim.rollout's episode figures.
//
// Protocol: `trials` independent trials per object, one env each (protocol_env), each one
// episode from reset with one random goal, ended at its first success (the success cap is 1);
// actions are the policy mean (or, as a diagnostic, samples of its Gaussian). Every trial ends in
// exactly one outcome, in this order: a numerical fault of the simulator; a success (the object
// reoriented, after `length` steps); a drop; a time-out (with its final d_R).
//
// Best checkpoint (policy.train with eval.every > 0): PPO's last iterate is not its best, so
// each validation that reorients more trials than every earlier one (the first always) keeps the
// policy as artifacts/policy_best.pt with its figures in policy_best.json. The best checkpoint
// holds the weights, normalisers and header but not Adam's moments (a third of the size, what is
// shipped); resuming from it continues with fresh moments. A resumed run keeps the
// best of the run it continues. Under a goal curriculum (engine/sim/goal_curriculum.h) each
// validation is on its stage's goals, and a later stage ranks above any earlier one.
#pragma once

#include <torch/torch.h>

#include <array>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/episode.h"
#include "engine/core/run_context.h"
#include "engine/learn/ppo_actor_input.h"
#include "engine/learn/ppo_modules.h"
#include "engine/learn/student_policy.h"
#include "engine/learn/vec_env.h"
#include "engine/sim/env_pool.h"

namespace reorient::eval {

/// Metric names of the protocol, defined once (policy.train's validation, policy.eval).
namespace metric {
inline constexpr const char* kSuccessRate = "eval_success_rate";
inline constexpr const char* kDrops = "eval_drops";
inline constexpr const char* kTimeouts = "eval_timeouts";
inline constexpr const char* kAvgSteps = "eval_avg_steps";
/// policy.eval: successes of one object, at step = the object's index.
std::string successes_of(const std::string& object);
}  // namespace metric

/// Counts over finished episodes: figures of every episode, and the protocol's outcome of each
/// (reoriented + drops + timeouts + faults == episodes).
struct EpisodeTally {
  // Every episode.
  long episodes = 0;
  long goals = 0;    ///< goals reached, summed over episodes
  long dropped = 0;  ///< episodes ended by a fall, whatever they reached before
  long length = 0;   ///< steps, summed over episodes
  double ret = 0;    ///< returns, summed over episodes
  // The protocol's outcomes.
  long reoriented = 0;  ///< episodes with a success (and no fault)
  long drops = 0;       ///< episodes that fell without a success
  long timeouts = 0;    ///< episodes that neither succeeded, fell nor faulted
  long faults = 0;      ///< episodes ended by a numerical fault
  double reorient_steps = 0;   ///< steps of the reoriented episodes, summed
  double timeout_rot = 0;      ///< final d_R of the timed-out episodes, summed

  void add(const FinishedEpisode& e);
  void add(const std::vector<FinishedEpisode>& es);

  double success_rate() const { return episodes > 0 ? double(reoriented) / episodes : 0.0; }
  /// Mean steps to reorient (null without a success).
  json avg_steps() const;
  /// Mean final d_R of the timed-out episodes (null without a time-out).
  json timeout_mean_rot_dist() const;
  /// The protocol's figures: {"trials", "successes", "avg_steps_to_reorient", "drops",
  /// "timeouts", "faults", "success_rate", "timeout_mean_rot_dist"}.
  json protocol_json() const;
};

/// The protocol's environments: one per trial, each ended at its first reorientation.
EnvPoolConfig protocol_env(EnvPoolConfig env, const std::string& object, int trials);

/// Steps `env` from reset() until every env finished one episode (or max_steps) and returns those
/// first episodes, in env order (one per env that finished). Actions are the policy mean or, with
/// `sample` set, drawn from the policy's Gaussian with that generator. Throws RunError when the
/// env's finished list disagrees with its done flags. `on_step` (optional) is called after the
/// reset with t = 0 and after every step with t = steps taken; done[e] is true once env e's first
/// episode ended (the env then already shows its next episode).
std::vector<FinishedEpisode> run_episodes(
    learn::ActorCritic model, learn::ActorInput& input, learn::VecEnv& env, int max_steps,
    const std::function<void(int t, const std::vector<bool>& done)>& on_step = {},
    std::optional<torch::Generator> sample = std::nullopt);

/// A policy's actions (E, A) at a step: its mean, or with `sample` set a draw of its Gaussian
/// from that generator. Any method plugs into the protocol through one.
using ActFn = std::function<torch::Tensor(const learn::VecStep& step,
                                          std::optional<torch::Generator>& sample)>;
/// The actions of an actor-critic reading `input` (the PPO methods).
ActFn actor_critic_actions(learn::ActorCritic model, learn::ActorInput& input);
/// The actions of a distilled student (engine/learn/student_policy.h) on the step's clouds,
/// placed relative to `origin` (the rig target).
ActFn student_actions(learn::StudentPolicy student, std::array<double, 3> origin);
/// run_episodes for any policy.
std::vector<FinishedEpisode> run_episodes(
    const ActFn& act, learn::VecEnv& env, int max_steps,
    const std::function<void(int t, const std::vector<bool>& done)>& on_step = {},
    std::optional<torch::Generator> sample = std::nullopt);

/// The validation metrics (kSuccessRate, kDrops, kTimeouts, kAvgSteps when there was a success).
void report_validation(RunContext& ctx, std::int64_t step, const EpisodeTally& tally);

/// The best-checkpoint rule (file comment). Construction restores the best of the run being
/// resumed: when ctx.resume_from() names a checkpoint whose folder holds policy_best.{json,pt},
/// they are copied into this run's artifacts (unless they are the same files).
class BestCheckpoint {
 public:
  static constexpr const char* kCheckpoint = "policy_best.pt";
  static constexpr const char* kRecord = "policy_best.json";

  explicit BestCheckpoint(RunContext& ctx);

  /// True when `tally` (a validation at curriculum stage `stage`) is at a later stage than the
  /// best so far, or at its stage and reorients more trials (or there is none).
  bool improves(const EpisodeTally& tally, int stage = 0) const;
  /// Where the caller writes the checkpoint before record().
  std::filesystem::path checkpoint_path() const;
  /// Records `tally` as the best (writes policy_best.json, announces both artifacts).
  void record(int iteration, const EpisodeTally& tally, std::int64_t seed, int stage = 0);
  /// The best record so far (null when none).
  const json& best() const { return best_; }

 private:
  RunContext& ctx_;
  json best_;
};

}  // namespace reorient::eval
