// Job kind `sim.rollout`: steps the simulator's env pool (engine/sim/env_pool.h) with random,
// zero or sinusoidal actions, streams metrics per batch of steps and writes a summary.
//
// Actions ("actions"): random = U(-1, 1)^20 per env and step from the seed; zero = 0 (every
// joint at the middle of its range); sinusoid = amplitude sin(2 pi t / period + 2 pi i / 20) on
// action i (t in policy-step seconds), the same for every env.
// Metrics (step = policy steps per env so far), per batch of `log_every` steps:
//   mean_reward (per env step), episodes (ended in the batch), episode_length and
//   episode_successes (means over those episodes, when any), drops, faults,
//   consecutive_successes (IsaacLab's running metric), env_steps_per_s.
// Frames: every `frame_every` policy steps (and at step 0) a rendered view of env 0 (hand,
// object, goal marker; engine/scene/sim_viewer.h) is published as the kFrame snapshot "sim_env0";
// 0 turns frames off. Without EGL the job logs a warning and runs without frames.
#pragma once

#include <cstdint>
#include <string>

#include "engine/assets/objects.h"
#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/scene/sim_viewer.h"

namespace reorient {

class JobRegistry;

/// Where sim.rollout's actions come from: uniform in [-1, 1], zeros, or a sinusoid per joint
/// (phase-shifted across joints).
enum class RolloutActions { kRandom, kZero, kSinusoid };
REORIENT_ENUM_NAMES(RolloutActions, {RolloutActions::kRandom, "random"},
                    {RolloutActions::kZero, "zero"}, {RolloutActions::kSinusoid, "sinusoid"})

struct SimRolloutConfig {
  std::string object = "rubiks_cube";
  int num_envs = 16;
  int steps = 600;  ///< policy steps per env
  RolloutActions actions = RolloutActions::kRandom;
  double sinusoid_period_s = 2.0;
  double sinusoid_amplitude = 0.5;
  std::int64_t seed = 0;
  int threads = 1;
  bool randomization = false;  ///< the paper's preset (engine/sim/task_config.h) when on
  int episode_length = 600;    ///< policy steps before time-out
  int log_every = 50;          ///< policy steps per metric batch
  int frame_every = 60;        ///< policy steps between viewer frames of env 0 (0 = none)
  SimViewerConfig viewer;

  template <class V>
  void visit(V& v) {
    v("object", object, "library object", Rule().one_of(object_names()));
    v("num_envs", num_envs, "environments", Rule().ge(1).le(4096));
    v("steps", steps, "policy steps per environment", Rule().ge(1));
    v("actions", actions, "action source");
    v("sinusoid_period_s", sinusoid_period_s, "period of the sinusoid actions (s)",
      Rule().gt(0));
    v("sinusoid_amplitude", sinusoid_amplitude, "amplitude of the sinusoid actions",
      Rule().ge(0).le(1));
    v("seed", seed, "seed of the environments and the random actions", Rule().ge(0));
    v("threads", threads, "threads stepping the environments", Rule().ge(1).le(256));
    v("randomization", randomization, "domain randomisation (the paper's preset)");
    v("episode_length", episode_length, "policy steps per episode", Rule().ge(1));
    v("log_every", log_every, "policy steps per metric batch", Rule().ge(1));
    v("frame_every", frame_every, "policy steps between viewer frames of env 0 (0 = off)",
      Rule().ge(0));
    v("viewer", viewer, "viewer camera of the frames");
  }
};

void run_sim_rollout(const SimRolloutConfig& config, RunContext& ctx);

void register_sim_kinds(JobRegistry* registry);

}  // namespace reorient
