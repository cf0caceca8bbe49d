// DAgger distillation of the privileged teacher into the point-cloud student (the paper's
// "Distilled Point-Cloud Student", RSL-RL's DistillationRunner with the paper's loss).
//
// Per iteration:
//   collect   num_steps_per_env steps of every env. The STUDENT acts: its action is a sample of
//             its Gaussian (or, with probability teacher_mix(iteration) per env and step, the
//             teacher's action: beta-mixing, 0 by default as in RSL-RL and Visual Dexterity);
//             the teacher labels every visited state with its deterministic action (its mean,
//             clipped to the action range [-1, 1] as the env clips it) from the privileged
//             observation. So the data are the student's own states, the
//             labels the teacher's answers there: DAgger. Only the student's proprio normaliser
//             updates (on every observation received); the teacher is frozen.
//   update    num_learning_epochs passes over the rollout (T x E rows), each split into
//             num_mini_batches (1: one optimiser step per epoch over the whole rollout, which is
//             RSL-RL's gradient_length = num_steps_per_env for a feed-forward student). Loss:
//               nll  -log N(a* | mu, sigma) summed over action dims, mean over rows: the
//                    paper's; it trains the std, which shrinks towards the residual error;
//               mse  mean over rows and dims of (mu - a*)^2 (RSL-RL's default; the std then
//                    never moves from init_std).
//             Adam (lr 5e-4), gradient norm clipped at max_grad_norm (1.0).
// RSL-RL sums the per-step losses over gradient_length steps; the mean here is the same
// direction, and Adam is invariant to the scale (only the clipping threshold would differ).
//
// Checkpoints ("reorient.student/1", engine/learn/student_policy.h): the student with its
// normaliser, Adam, the iteration, the sampling RNG, the current observations, the episode
// window, the env state (ResumableEnv) and the caller's header fields. A resumed run on a
// resumable env continues bit for bit; otherwise its envs are reset.
#pragma once

#include <torch/torch.h>

#include <array>
#include <deque>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/episode.h"
#include "engine/core/run_context.h"
#include "engine/learn/student_policy.h"
#include "engine/learn/vec_env.h"

namespace reorient::learn {

enum class DistillLoss { kNll, kMse };
REORIENT_ENUM_NAMES(DistillLoss, {DistillLoss::kNll, "nll"}, {DistillLoss::kMse, "mse"})

/// beta(iteration) = start + (end - start) * min(1, iteration / iterations): the probability
/// that an env's step takes the teacher's action instead of the student's sample.
struct TeacherMixConfig {
  double start = 0.0;
  double end = 0.0;
  int iterations = 0;

  template <class V>
  void visit(V& v) {
    v("start", start, "probability of the teacher's action at iteration 0",
      Rule().ge(0).le(1));
    v("end", end, "probability after `iterations`", Rule().ge(0).le(1));
    v("iterations", iterations, "iterations of the linear change (0 = `end` at once)",
      Rule().ge(0));
  }
  double at(int iteration) const;
};

struct DistillationConfig {
  int num_steps_per_env = 16;
  int num_learning_epochs = 5;
  int num_mini_batches = 1;
  double learning_rate = 5e-4;
  double max_grad_norm = 1.0;
  DistillLoss loss = DistillLoss::kNll;
  TeacherMixConfig teacher_mix;
  int iterations = 500;
  int save_interval = 25;
  int log_interval = 1;
  std::int64_t seed = 1;

  template <class V>
  void visit(V& v) {
    v("num_steps_per_env", num_steps_per_env, "rollout steps per env per iteration",
      Rule().ge(1));
    v("num_learning_epochs", num_learning_epochs, "passes over each rollout", Rule().ge(1));
    v("num_mini_batches", num_mini_batches,
      "optimiser steps per pass (1: one step over the whole rollout, the paper's)", Rule().ge(1));
    v("learning_rate", learning_rate, "Adam learning rate", Rule().gt(0));
    v("max_grad_norm", max_grad_norm, "gradient norm clip (0 = off)", Rule().ge(0));
    v("loss", loss,
      "\"nll\" (-log-likelihood of the teacher's action under the student's Gaussian, the "
      "paper's) or \"mse\" (of the mean)");
    v("teacher_mix", teacher_mix,
      "probability schedule of stepping the env with the teacher's action (0: DAgger, the "
      "student acts)");
    v("iterations", iterations, "iterations to train", Rule().ge(1));
    v("save_interval", save_interval, "iterations between checkpoints", Rule().ge(1));
    v("log_interval", log_interval, "iterations between metric rows", Rule().ge(1));
    v("seed", seed, "seed of the student's init, action samples and mini-batch order",
      Rule().ge(0));
  }
};

/// The teacher's deterministic actions (E, A) for privileged observations (E, critic_dim).
using TeacherFn = std::function<torch::Tensor(const torch::Tensor& critic_obs)>;

struct DistillStats {
  int iteration = 0;          ///< 1-based: the iteration just completed
  double loss = 0;            ///< the configured loss, mean over the update's mini-batches
  double action_mse = 0;      ///< mean (mu - a*)^2 over the update's rows and dims
  double action_std = 0;      ///< mean student std after the update
  double teacher_mix = 0;     ///< beta of this iteration's rollout
  double label_mse = 0;       ///< rollout: mean (sent action - a*)^2 (how far the envs were driven from the teacher)
  std::vector<std::pair<std::string, double>> episode;  ///< window means (PpoRunner's names)
  int episodes_finished = 0;
  double collection_s = 0, learn_s = 0, env_steps_per_s = 0;
};

class DistillationRunner {
 public:
  /// `origin` / the student's goal_offset place the clouds (student_cloud). `header` is merged
  /// into every checkpoint's header (the job's vision config, teacher path, ...). Seeds the
  /// student's init (before constructing it is the caller's: pass a built student) -- the
  /// sampling RNG from cfg.seed; resets the env. RunError when the env gives no clouds or its
  /// action count differs from the student's.
  DistillationRunner(VecEnv& env, TeacherFn teacher, StudentPolicy student,
                     const DistillationConfig& cfg, std::array<double, 3> origin,
                     json header = json::object());

  /// One collect + update. RunError on a non-finite loss.
  DistillStats iterate();
  /// Until cfg.iterations, as PpoRunner::train: resume from ctx.resume_from(), metrics every
  /// log_interval, checkpoints every save_interval, at the end and on ctx.should_stop().
  bool train(RunContext& ctx, const std::string& checkpoint_name = "policy.pt",
             const std::function<void(const DistillStats&)>& on_iteration = {});

  void save(const std::filesystem::path& path) const;
  /// Returns true when the env state was restored too (exact resume).
  bool load(const std::filesystem::path& path);

  /// The loss of the configured kind of the current student on the rollout rows given.
  torch::Tensor loss(const torch::Tensor& proprio, const StudentCloud& cloud,
                     const torch::Tensor& labels);

  int iteration() const { return iteration_; }
  StudentPolicy student() const { return student_; }
  /// The actions the envs were stepped with in the last rollout, (T, E, A) (tests).
  const torch::Tensor& last_sent_actions() const { return last_sent_; }
  /// The teacher's labels of the last rollout, (T, E, A).
  const torch::Tensor& last_labels() const { return last_labels_; }

 private:
  void observe(const VecStep& step);

  VecEnv& env_;
  TeacherFn teacher_;
  StudentPolicy student_;
  DistillationConfig cfg_;
  std::array<double, 3> origin_;
  json header_;
  VecEnvSpec spec_;
  torch::optim::Adam optimizer_;
  torch::Generator gen_;
  torch::Tensor proprio_, critic_obs_;  ///< current observations
  StudentCloud cloud_;
  std::deque<FinishedEpisode> window_;
  int iteration_ = 0;
  torch::Tensor last_sent_, last_labels_;
};

}  // namespace reorient::learn
