// Job kinds of the policies:
//   policy.train  PPO on the simulator's env pool; the critic reads the 190-dim privileged state,
//                 the actor per `method`: "teacher" the 154-dim teacher layout (SimVecEnv);
//                 "ours" the paper's policy, [proprio 133, z_cur, z_goal, c_cur, c_goal] = 395
//                 from the frozen encoder `encoder.checkpoint` and the three cameras' fused
//                 clouds (VisionVecEnv, `vision.sensor` "points" on the CPU or "render" with
//                 EGL; engine/learn/frozen_encoder_input.h). The encoder is checked against the
//                 task (its recorded objects) and the vision config (its point count) before
//                 anything runs.
//                 "student" the distilled point-cloud student (engine/jobs/student_jobs.h):
//                 DAgger from the teacher policy `teacher.checkpoint` (`distill`, `student`),
//                 its validation and best checkpoint as below.
//                 With eval.every > 0 it evaluates the policy mean every eval.every iterations
//                 (policy.eval's protocol on the training task) and keeps the best checkpoint
//                 as policy_best.pt: PPO's last iterate is not its best.
//   policy.eval   the paper's protocol (Table 2): `trials` independent trials per object, each one
//                 episode from reset with one random goal, deterministic actions, ended at the
//                 first success; successes, average steps to reorient, drops, time-outs.
//                 The method comes from the checkpoint's header; an "ours" policy reads the
//                 encoder it was trained with (or `encoder.checkpoint`, which must have the same
//                 architecture and weights fingerprint) and logs, while trial 0 runs, the
//                 metrics latent_distance (||z_cur - z_goal||) and geodesic_distance (d_R, rad)
//                 per step, and every `frame_every` steps the cloud snapshots
//                 "obs_<object>_current" and "obs_<object>_goal".
//                 Frames (engine/scene/sim_viewer.h): every `frame_every` steps a view of trial
//                 0 as the kFrame snapshot "eval_<object>", and the first `video_trials` trials
//                 of each object as PNG sequences artifacts/frames/<object>/trial_<k>/
//                 frame_<step>.png (every `video_every` policy steps, at most `video_max_frames`
//                 per trial, from the reset to the step before the trial ended). Without EGL a
//                 warning is logged and the evaluation runs without frames.
//   ppo.classic   PPO on the point-mass reach (engine/learn/classic_control.h): a minute-long
//                 end-to-end check of PPO, the runner, metrics and checkpoints.
// The `preset` field (engine/core/preset.h: "small" | "paper") supplies the defaults of `ppo`;
// keys given in `ppo` override them (resolution: preset -> JSON merge of the user's config ->
// validation).
#pragma once

#include <string>
#include <vector>

#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/scene/sim_viewer.h"
#include "engine/learn/classic_control.h"
#include "engine/learn/distillation.h"
#include "engine/learn/ppo_config.h"
#include "engine/learn/student_policy.h"
#include "engine/jobs/policy_env.h"
#include "engine/perception/pose_estimator.h"
#include "engine/scene/vision_observer.h"
#include "engine/sim/env_pool.h"
#include "engine/sim/goal_curriculum.h"

namespace reorient {

class JobRegistry;

/// The protocol's actions: the policy mean (the paper's), or samples of its Gaussian (a
/// diagnostic: how much of a policy's success comes from its noise).
enum class EvalActions { kDeterministic, kStochastic };
REORIENT_ENUM_NAMES(EvalActions, {EvalActions::kDeterministic, "deterministic"},
                    {EvalActions::kStochastic, "stochastic"})

/// Validation during training: every `every` iterations, `trials` trials of the policy.eval
/// protocol on the training task (seeded apart from training and from the protocol's default
/// seed); the best checkpoint by successes is kept as artifacts/policy_best.pt with its figures
/// in artifacts/policy_best.json. Actions are the policy mean, or (`actions: "stochastic"`)
/// samples of its Gaussian, as in training: early in training a teacher reaches goals in 97 % of
/// its training episodes while its mean reaches 20 % of the same goals (the noise turns the
/// object; the mean holds it still), so a goal curriculum judged on the mean waits on that gap.
/// The noise is drawn from a generator seeded by `seed`, the same draws every validation.
struct PolicyTrainEvalConfig {
  int every = 0;                  ///< iterations between evaluations (0 = off)
  int trials = 100;               ///< trials per evaluation (one env each)
  std::int64_t seed = 20261216;   ///< seed of the evaluation envs (the same trials every time)
  EvalActions actions = EvalActions::kDeterministic;

  template <class V>
  void visit(V& v) {
    v("every", every, "iterations between evaluations (0 = off)", Rule().ge(0));
    v("trials", trials, "trials per evaluation", Rule().ge(1).le(4096));
    v("seed", seed, "seed of the evaluation environments", Rule().ge(0));
    v("actions", actions,
      "the validation's actions: \"deterministic\" (the policy mean, the protocol's) or "
      "\"stochastic\" (samples, as in training); the best checkpoint and the curriculum follow it");
  }
};

/// The frozen encoder of the point-cloud methods.
struct PolicyEncoderConfig {
  std::string checkpoint;  ///< encoder.pt of encoder.train / encoder.finetune

  template <class V>
  void visit(V& v) {
    v("checkpoint", checkpoint,
      "frozen encoder (encoder.pt of encoder.train / encoder.finetune); method \"ours\"",
      Rule().path());
  }
};

/// The teacher a student imitates.
struct PolicyTeacherConfig {
  std::string checkpoint;

  template <class V>
  void visit(V& v) {
    v("checkpoint", checkpoint,
      "teacher policy (policy.pt / policy_best.pt of a method \"teacher\" policy.train); method "
      "\"student\"",
      Rule().path());
  }
};

struct PolicyTrainJobConfig {
  PolicyMethod method = PolicyMethod::kTeacher;
  Preset preset = Preset::kSmall;
  EnvPoolConfig env;
  learn::PpoConfig ppo = learn::ppo_preset(Preset::kSmall);
  int torch_threads = 1;  ///< libtorch intra-op threads for the networks (env threads: env.threads)
  PolicyTrainEvalConfig eval;
  GoalCurriculumConfig curriculum;  ///< engine/sim/goal_curriculum.h; needs eval.every > 0
  PolicyEncoderConfig encoder;  ///< "ours"
  VisionConfig vision;          ///< "ours", "student"
  PolicyTeacherConfig teacher;  ///< "student"
  learn::StudentNetConfig student = learn::student_preset(Preset::kSmall);  ///< "student"
  learn::DistillationConfig distill;                                        ///< "student"

  template <class V>
  void visit(V& v) {
    v("method", method,
      "what the actor reads: \"teacher\" (privileged), \"ours\" (frozen embeddings of the "
      "clouds) or \"student\" (the clouds, distilled from a teacher)");
    v("encoder", encoder, "method ours: the frozen encoder");
    v("vision", vision, "methods ours and student: cameras, sensor and clouds");
    v("teacher", teacher, "method student: the teacher it imitates");
    v("student", student, "method student: its network (defaults from `preset`)");
    v("distill", distill, "method student: DAgger distillation (replaces `ppo`)");
    v("preset", preset, "PPO preset supplying the defaults of `ppo`");
    v("env", env, "the vectorised reorientation environments");
    v("ppo", ppo, "PPO (defaults from `preset`)");
    v("torch_threads", torch_threads, "libtorch threads", Rule().ge(1).le(256));
    v("eval", eval,
      "periodic evaluation (the policy mean, or samples: eval.actions), keeping the best "
      "checkpoint");
    v("curriculum", curriculum,
      "goal curriculum: easier goals first, moving on when the periodic evaluation passes a "
      "stage's threshold; env.task's goals last");
  }
  void validate(const std::string& path) const;
};

/// Where a teacher's object pose fields come from at test time.
enum class PoseSource { kSim, kEstimator };
REORIENT_ENUM_NAMES(PoseSource, {PoseSource::kSim, "sim"}, {PoseSource::kEstimator, "estimator"})

struct PolicyEvalJobConfig {
  std::string checkpoint;
  std::vector<std::string> objects = {"rubiks_cube"};
  int trials = 100;      ///< per object (one env per trial)
  EnvPoolConfig env;     ///< task, layout, seed; env.object / num_envs are set per object
  int torch_threads = 1;
  /// Stochastic actions are seeded from env.seed.
  EvalActions actions = EvalActions::kDeterministic;
  int frame_every = 30;       ///< policy steps between snapshots of trial 0 (0 = none)
  int video_trials = 2;       ///< trials per object written as PNG sequences (0 = none)
  int video_every = 4;        ///< policy steps between PNG frames (4: 15 fps of the 60 Hz task)
  int video_max_frames = 120; ///< PNG frames per trial at most
  SimViewerConfig viewer;
  /// "ours" policies: empty = the encoder recorded in the policy's checkpoint.
  PolicyEncoderConfig encoder;
  VisionConfig vision;
  PoseSource pose_source = PoseSource::kSim;
  perception::PoseEstimatorConfig estimator;

  template <class V>
  void visit(V& v) {
    v("checkpoint", checkpoint, "policy checkpoint (policy.pt of policy.train)",
      Rule().non_empty().path());
    v("pose_source", pose_source,
      "teachers: \"sim\" (the simulator's object pose) or \"estimator\" (registered from the "
      "cameras' cloud each step; the goal stays ground truth)");
    v("estimator", estimator, "pose_source \"estimator\": the registration pipeline");
    v("encoder", encoder,
      "\"ours\" policies: the frozen encoder (empty: the one the policy was trained with)");
    v("vision", vision, "\"ours\" policies: cameras, sensor and clouds");
    v("objects", objects, "library objects to evaluate", Rule().non_empty());
    v("trials", trials, "independent trials per object", Rule().ge(1).le(4096));
    v("env", env, "environment settings (object and num_envs are set per object)");
    v("torch_threads", torch_threads, "libtorch threads", Rule().ge(1).le(256));
    v("actions", actions,
      "deterministic (policy mean, the paper's protocol) or stochastic (sampled, a diagnostic)");
    v("frame_every", frame_every, "policy steps between snapshots of trial 0 (0 = off)",
      Rule().ge(0));
    v("video_trials", video_trials, "first trials per object saved as PNG sequences (0 = off)",
      Rule().ge(0).le(64));
    v("video_every", video_every, "policy steps between PNG frames", Rule().ge(1));
    v("video_max_frames", video_max_frames, "PNG frames per trial at most", Rule().ge(1));
    v("viewer", viewer, "viewer camera of the frames");
  }
};

struct PpoClassicJobConfig {
  Preset preset = Preset::kSmall;
  learn::PointReachConfig env;
  learn::PpoConfig ppo = learn::ppo_preset(Preset::kSmall);
  int eval_envs = 128;  ///< deterministic evaluation episodes at the end

  template <class V>
  void visit(V& v) {
    v("preset", preset, "PPO preset supplying the defaults of `ppo`");
    v("env", env, "the point-mass reach task");
    v("ppo", ppo, "PPO (defaults from `preset`)");
    v("eval_envs", eval_envs, "evaluation episodes after training", Rule().ge(1));
  }
};

void run_policy_train(const PolicyTrainJobConfig& config, RunContext& ctx);
void run_policy_eval(const PolicyEvalJobConfig& config, RunContext& ctx);
void run_ppo_classic(const PpoClassicJobConfig& config, RunContext& ctx);

void register_policy_kinds(JobRegistry* registry);

}  // namespace reorient
