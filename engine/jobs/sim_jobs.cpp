#include "engine/jobs/sim_jobs.h"

#include <chrono>
#include <cmath>
#include <memory>

#include "engine/core/rng.h"
#include "engine/jobs/registry.h"
#include "engine/sim/env_pool.h"

namespace reorient {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Episode figures accumulated over a batch or over the whole run.
struct Tally {
  double reward = 0;
  long env_steps = 0;
  long episodes = 0, drops = 0, faults = 0, length = 0, successes = 0;
  double ret = 0;
  void add(const PoolStep& s) {
    reward += s.reward.sum().item<double>();
    env_steps += s.reward.size(0);
    for (const auto& e : s.finished) {
      ++episodes;
      drops += e.dropped;
      faults += e.fault;
      length += e.length;
      successes += e.successes;
      ret += e.ret;
    }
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
    if (c_.actions == "random") {
      for (long i = 0; i < envs_ * na_; ++i) p[i] = float(rng_.uniform(-1, 1));
    } else if (c_.actions == "sinusoid") {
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
  using Clock = std::chrono::steady_clock;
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
          std::to_string(cfg.steps) + " steps, " + cfg.actions + " actions, " +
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
    const auto f0 = Clock::now();
    ctx.snapshot(viewer->snapshot(pool.env(0), "sim_env0", step));
    frame_s += std::chrono::duration<double>(Clock::now() - f0).count();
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
    const auto t0 = Clock::now();
    const PoolStep s = pool.step(a);
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    stepping_s += dt;
    batch_s += dt;
    total.add(s);
    batch.add(s);
    done = step + 1;
    if (viewer && done % cfg.frame_every == 0) publish_frame(done);
    if (done % cfg.log_every == 0 || done == cfg.steps) {
      ctx.metric(done, "mean_reward", batch.reward / double(batch.env_steps));
      ctx.metric(done, "episodes", double(batch.episodes));
      if (batch.episodes > 0) {
        ctx.metric(done, "episode_length", double(batch.length) / batch.episodes);
        ctx.metric(done, "episode_successes", double(batch.successes) / batch.episodes);
      }
      ctx.metric(done, "drops", double(batch.drops));
      ctx.metric(done, "faults", double(batch.faults));
      ctx.metric(done, "consecutive_successes", pool.consecutive_successes());
      ctx.metric(done, "env_steps_per_s", batch_s > 0 ? batch.env_steps / batch_s : 0.0);
      char line[160];
      std::snprintf(line, sizeof line, "step %ld/%d reward %.3f episodes %ld drops %ld", done,
                    cfg.steps, batch.reward / double(batch.env_steps), total.episodes,
                    total.drops);
      ctx.progress(double(done) / cfg.steps, line);
      batch = Tally();
      batch_s = 0;
    }
  }
  const PoolTimers tm = pool.timers();
  const double policy = std::max<double>(1.0, double(tm.policy_steps));
  json summary = json::object();
  summary["object"] = cfg.object;
  summary["actions"] = cfg.actions;
  summary["num_envs"] = cfg.num_envs;
  summary["threads"] = cfg.threads;
  summary["randomization"] = cfg.randomization;
  summary["steps"] = done;
  summary["stopped"] = stopped;
  summary["env_steps"] = total.env_steps;
  summary["seconds"] = stepping_s;
  summary["env_steps_per_s"] = stepping_s > 0 ? total.env_steps / stepping_s : 0.0;
  summary["mean_reward"] = total.env_steps > 0 ? total.reward / total.env_steps : 0.0;
  summary["episodes"] = total.episodes;
  summary["mean_episode_return"] = total.episodes ? total.ret / total.episodes : 0.0;
  summary["mean_episode_length"] = total.episodes ? double(total.length) / total.episodes : 0.0;
  summary["successes"] = total.successes;
  summary["drops"] = total.drops;
  summary["drop_rate"] = total.episodes ? double(total.drops) / total.episodes : 0.0;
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
