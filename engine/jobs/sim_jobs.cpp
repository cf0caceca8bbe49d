#include "engine/jobs/sim_jobs.h"

#include <cmath>
#include <memory>

#include "engine/core/numbers.h"
#include "engine/core/rng.h"
#include "engine/core/timer.h"
#include "engine/eval/policy_eval.h"
#include "engine/jobs/registry.h"
#include "engine/sim/env_pool.h"

namespace reorient {
namespace {

// Step rewards and the episodes that ended, over a batch of steps or the whole run.
struct Tally {
  double reward = 0;
  long env_steps = 0;
  eval::EpisodeTally episodes;
  void add(const PoolStep& s) {
    reward += s.reward.sum().item<double>();
    env_steps += s.reward.size(0);
    episodes.add(s.finished);
  }
};

class ActionSource {
 public:
  ActionSource(const SimRolloutConfig& c, int envs, int na, double policy_dt)
      : c_(c), envs_(envs), na_(na), dt_(policy_dt),
        rng_(Rng(static_cast<std::uint64_t>(c.seed)).split(0xac7)) {}
  torch::Tensor next(long step) {
    torch::Tensor a = torch::zeros({envs_, na_}, torch::kFloat32);
    float* p = a.data_ptr<float>();
    if (c_.actions == RolloutActions::kRandom) {
      for (long i = 0; i < envs_ * na_; ++i) p[i] = float(rng_.uniform(-1, 1));
    } else if (c_.actions == RolloutActions::kSinusoid) {
      const double t = dt_ * double(step);
      for (int e = 0; e < envs_; ++e)
        for (int i = 0; i < na_; ++i)
          p[e * na_ + i] = float(c_.sinusoid_amplitude *
                                 std::sin(2 * kPi * t / c_.sinusoid_period_s + 2 * kPi * i / na_));
    }
    return a;
  }

 private:
  const SimRolloutConfig& c_;
  long envs_, na_;
  double dt_;
  Rng rng_;
};

}  // namespace

void run_sim_rollout(const SimRolloutConfig& cfg, RunContext& ctx) {
  EnvPoolConfig pc;
  pc.task.object = cfg.object;
  pc.task.episode_length = cfg.episode_length;
  if (cfg.randomization) pc.task.randomization = paper_randomization();
  pc.num_envs = cfg.num_envs;
  pc.threads = cfg.threads;
  pc.seed = cfg.seed;
  EnvPool pool(pc);
  const TaskConfig& task = pool.task().config();
  ctx.log("sim.rollout: " + cfg.object + ", " + std::to_string(cfg.num_envs) + " envs x " +
          std::to_string(cfg.steps) + " steps, " + enum_name(cfg.actions) + " actions, " +
          std::to_string(cfg.threads) + " threads, randomisation " +
          (cfg.randomization ? "on" : "off"));
  ActionSource source(cfg, pool.num_envs(), pool.num_actions(), task.dt * task.decimation);
  pool.reset();
  std::unique_ptr<SimViewer> viewer;
  if (cfg.frame_every > 0) {
    viewer = SimViewer::create(pool.task(), cfg.viewer, ctx);
    if (viewer) ctx.log("frames of env 0 every " + std::to_string(cfg.frame_every) +
                        " steps (" + viewer->description() + ")");
  }
  long frames = 0;
  double frame_s = 0;
  auto publish_frame = [&](long step) {
    if (!viewer) return;
    const Stopwatch sw;
    ctx.snapshot(viewer->snapshot(pool.env(0), "sim_env0", step));
    frame_s += sw.seconds();
    ++frames;
  };
  publish_frame(0);
  Tally total, batch;
  double stepping_s = 0, batch_s = 0;
  long done = 0;
  bool stopped = false;
  for (long step = 0; step < cfg.steps; ++step) {
    if (ctx.should_stop()) {
      stopped = true;
      break;
    }
    const torch::Tensor a = source.next(step);
    const Stopwatch sw;
    const PoolStep s = pool.step(a);
    const double dt = sw.seconds();
    stepping_s += dt;
    batch_s += dt;
    total.add(s);
    batch.add(s);
    done = step + 1;
    if (viewer && done % cfg.frame_every == 0) publish_frame(done);
    if (done % cfg.log_every == 0 || done == cfg.steps) {
      ctx.metric(done, "mean_reward", batch.reward / double(batch.env_steps));
      ctx.metric(done, "episodes", double(batch.episodes.episodes));
      const auto& be = batch.episodes;
      if (be.episodes > 0) {
        ctx.metric(done, "episode_length", double(be.length) / be.episodes);
        ctx.metric(done, "episode_successes", double(be.goals) / be.episodes);
      }
      ctx.metric(done, "drops", double(be.dropped));
      ctx.metric(done, "faults", double(be.faults));
      ctx.metric(done, "consecutive_successes", pool.consecutive_successes());
      ctx.metric(done, "env_steps_per_s", batch_s > 0 ? batch.env_steps / batch_s : 0.0);
      char line[160];
      std::snprintf(line, sizeof line, "step %ld/%d reward %.3f episodes %ld drops %ld", done,
                    cfg.steps, batch.reward / double(batch.env_steps), total.episodes.episodes,
                    total.episodes.dropped);
      ctx.progress(double(done) / cfg.steps, line);
      batch = Tally();
      batch_s = 0;
    }
  }
  const PoolTimers tm = pool.timers();
  const double policy = std::max<double>(1.0, double(tm.policy_steps));
  json summary = json::object();
  summary["object"] = cfg.object;
  summary["actions"] = enum_name(cfg.actions);
  summary["num_envs"] = cfg.num_envs;
  summary["threads"] = cfg.threads;
  summary["randomization"] = cfg.randomization;
  summary["steps"] = done;
  summary["stopped"] = stopped;
  summary["env_steps"] = total.env_steps;
  summary["seconds"] = stepping_s;
  summary["env_steps_per_s"] = stepping_s > 0 ? total.env_steps / stepping_s : 0.0;
  summary["mean_reward"] = total.env_steps > 0 ? total.reward / total.env_steps : 0.0;
  const auto& te = total.episodes;
  summary["episodes"] = te.episodes;
  summary["mean_episode_return"] = te.episodes ? te.ret / te.episodes : 0.0;
  summary["mean_episode_length"] = te.episodes ? double(te.length) / te.episodes : 0.0;
  summary["successes"] = te.goals;
  summary["drops"] = te.dropped;
  summary["drop_rate"] = te.episodes ? double(te.dropped) / te.episodes : 0.0;
  summary["faults"] = pool.faults();
  summary["consecutive_successes"] = pool.consecutive_successes();
  summary["frames"] = frames;
  summary["frame_seconds"] = frame_s;
  summary["us_per_env_step"] = {{"collision", 1e6 * tm.collision / policy},
                                {"solver", 1e6 * tm.solver / policy},
                                {"observation", 1e6 * tm.observation / policy},
                                {"other", 1e6 * tm.other / policy}};
  ctx.summary(summary);
  ctx.progress(1.0, stopped ? "stopped" : "done");
}

void register_sim_kinds(JobRegistry* r) {
  r->add<SimRolloutConfig>(
      "sim.rollout",
      "Step the Bullet Shadow Hand reorientation envs with random, zero or sinusoid actions",
      run_sim_rollout);
}

}  // namespace reorient
