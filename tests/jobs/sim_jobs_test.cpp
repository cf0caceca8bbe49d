#include "engine/jobs/sim_jobs.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "engine/jobs/registry.h"
#include "engine/jobs/sim_vec_env.h"
#include "tests/memory_context.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;

/// The scratch context of these tests.
class MemoryContext : public test::MemoryContext {
 public:
  MemoryContext() : test::MemoryContext(fs::temp_directory_path() / "reorient_sim_jobs_test") {}
};

/// Keeps metrics and the summary in memory.
SimRolloutConfig tiny() {
  SimRolloutConfig c;
  c.num_envs = 2;
  c.steps = 40;
  c.episode_length = 15;
  c.log_every = 10;
  c.seed = 5;
  c.threads = 2;
  c.frame_every = 0;
  return c;
}

// Fraction of pixels that differ from the renderer's background by more than 30 levels.
double foreground_fraction(const cv::Mat& bgr) {
  const cv::Vec3b bg(245, 240, 237);  // FrameStyle::background (0.93, 0.94, 0.96) in BGR
  int fg = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      int d = 0;
      for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(int(p[k]) - int(bg[k])));
      fg += d > 30;
    }
  return double(fg) / double(bgr.total());
}

TEST(SimRollout, StreamsBatchesAndWritesTheSummary) {
  MemoryContext ctx;
  run_sim_rollout(tiny(), ctx);
  ASSERT_EQ(ctx.series("mean_reward").size(), 4u);
  EXPECT_EQ(ctx.series("mean_reward").back().first, 40);
  for (const auto& [step, v] : ctx.series("mean_reward")) EXPECT_TRUE(std::isfinite(v));
  for (const auto& [step, v] : ctx.series("env_steps_per_s")) EXPECT_GT(v, 0);
  ASSERT_EQ(ctx.series("drops").size(), 4u);
  ASSERT_FALSE(ctx.series("episode_length").empty());  // time-outs at 15 and 30
  for (const auto& [step, v] : ctx.series("episode_length")) {
    EXPECT_GE(v, 1);
    EXPECT_LE(v, 15);
  }
  const json& s = ctx.summary_json;
  EXPECT_EQ(s["env_steps"], 80);
  EXPECT_EQ(s["steps"], 40);
  EXPECT_FALSE(s["stopped"].get<bool>());
  EXPECT_GE(s["episodes"].get<long>(), 4);  // 2 envs x 2 time-outs at least
  EXPECT_LE(s["mean_episode_length"].get<double>(), 15.0);
  EXPECT_EQ(s["faults"], 0);
  EXPECT_GT(s["us_per_env_step"]["solver"].get<double>(), 0);
  EXPECT_EQ(ctx.progress_values.back(), 1.0);
}

TEST(SimRollout, PublishesRenderedFramesOfTheScene) {
  SimRolloutConfig c = tiny();
  c.num_envs = 1;
  c.steps = 20;
  c.frame_every = 10;
  c.viewer.width = 160;
  c.viewer.height = 120;
  c.viewer.format = render::FrameFormat::kPng;
  MemoryContext ctx;
  run_sim_rollout(c, ctx);
  if (ctx.logged("frames disabled")) GTEST_SKIP() << "no EGL on this machine";
  ASSERT_EQ(ctx.snapshots.size(), 3u);  // steps 0, 10, 20
  EXPECT_EQ(ctx.summary_json["frames"], 3);
  for (std::size_t i = 0; i < ctx.snapshots.size(); ++i) {
    const Snapshot& s = ctx.snapshots[i];
    EXPECT_EQ(s.kind, Snapshot::Kind::kFrame);
    EXPECT_EQ(s.name, "sim_env0");
    EXPECT_EQ(s.mime, "image/png");
    EXPECT_EQ(s.step, std::int64_t(10 * i));
    const cv::Mat img =
        cv::imdecode(std::vector<uchar>(s.bytes.begin(), s.bytes.end()), cv::IMREAD_COLOR);
    ASSERT_EQ(img.cols, 160);
    ASSERT_EQ(img.rows, 120);
    // Hand and object cover a good part of the view, but not all of it.
    const double fg = foreground_fraction(img);
    EXPECT_GT(fg, 0.05) << "frame " << i;
    EXPECT_LT(fg, 0.9) << "frame " << i;
  }
}

TEST(SimRollout, WithoutEglFramesAreSkippedWithAWarning) {
  SimRolloutConfig c = tiny();
  c.num_envs = 1;
  c.steps = 4;
  c.frame_every = 2;
  setenv("REORIENT_EGL_PLATFORM", "not-a-platform", 1);
  MemoryContext ctx;
  run_sim_rollout(c, ctx);
  unsetenv("REORIENT_EGL_PLATFORM");
  EXPECT_TRUE(ctx.logged("warning: frames disabled"));
  EXPECT_TRUE(ctx.snapshots.empty());
  EXPECT_EQ(ctx.summary_json["frames"], 0);
  EXPECT_EQ(ctx.summary_json["env_steps"], 4);
}

TEST(SimRollout, SameSeedSameNumbersAndActionsMatter) {
  MemoryContext a, b, zero, sine;
  SimRolloutConfig c = tiny();
  c.randomization = true;
  run_sim_rollout(c, a);
  c.threads = 1;
  run_sim_rollout(c, b);
  EXPECT_EQ(a.summary_json["mean_reward"], b.summary_json["mean_reward"]);
  EXPECT_EQ(a.summary_json["mean_episode_return"], b.summary_json["mean_episode_return"]);
  c.actions = RolloutActions::kZero;
  run_sim_rollout(c, zero);
  c.actions = RolloutActions::kSinusoid;
  run_sim_rollout(c, sine);
  EXPECT_NE(a.summary_json["mean_reward"], zero.summary_json["mean_reward"]);
  EXPECT_NE(zero.summary_json["mean_reward"], sine.summary_json["mean_reward"]);
  EXPECT_TRUE(std::isfinite(sine.summary_json["mean_reward"].get<double>()));
}

TEST(SimRollout, RegisteredWithFieldErrors) {
  const JobRegistry& r = builtin_registry();
  ASSERT_NE(r.find("sim.rollout"), nullptr);
  const JobSpec s = r.validate(json::parse(R"({"kind":"sim.rollout","config":{"steps":3}})"));
  EXPECT_EQ(s.config["actions"], "random");
  EXPECT_EQ(s.config["num_envs"], 16);
  auto field = [&](const char* spec) {
    try {
      r.validate(json::parse(spec));
    } catch (const ConfigError& e) {
      return e.field();
    }
    return std::string("<no error>");
  };
  EXPECT_EQ(field(R"({"kind":"sim.rollout","config":{"actions":"jump"}})"), "config.actions");
  EXPECT_EQ(field(R"({"kind":"sim.rollout","config":{"object":"anvil"}})"), "config.object");
  EXPECT_EQ(field(R"({"kind":"sim.rollout","config":{"num_envs":0}})"), "config.num_envs");
  // Through the registry's run entry point.
  MemoryContext ctx;
  r.find("sim.rollout")->run(json::parse(R"({"num_envs":1,"steps":4,"log_every":2})"), ctx);
  EXPECT_EQ(ctx.summary_json["env_steps"], 4);
}

TEST(SimVecEnv, SpecAndStepsThroughTheVecEnvInterface) {
  EnvPoolConfig c;
  c.num_envs = 3;
  c.actor_layout = ActorLayout::kProprio;
  c.task.episode_length = 4;
  SimVecEnv venv(c);
  learn::VecEnv& env = venv;
  const learn::VecEnvSpec spec = env.spec();
  EXPECT_EQ(spec.num_envs, 3);
  EXPECT_EQ(spec.num_actions, 20);
  EXPECT_EQ(spec.actor_dim, 133);
  EXPECT_EQ(spec.critic_dim, 190);
  EXPECT_EQ(spec.actor_layout, "proprio");
  EXPECT_EQ(spec.critic_layout, "critic");
  const learn::VecStep r = env.reset();
  EXPECT_EQ(r.actor_obs.sizes(), (std::vector<std::int64_t>{3, 133}));
  learn::VecStep st;
  for (int k = 0; k < 4; ++k) st = env.step(torch::zeros({3, 20}));
  EXPECT_TRUE(st.truncated.all().item<bool>());
  ASSERT_EQ(st.finished.size(), 3u);
  for (std::size_t k = 0; k < st.finished.size(); ++k) {
    const FinishedEpisode& e = st.finished[k];
    EXPECT_EQ(e.env, static_cast<int>(k));
    EXPECT_EQ(e.length, 4);
    EXPECT_TRUE(e.truncated);
    EXPECT_FALSE(e.dropped || e.fault);
    EXPECT_DOUBLE_EQ(e.consecutive_successes, venv.pool().consecutive_successes());
    // d_R of the last step: a distance on SO(3), in [0, pi].
    EXPECT_GE(e.rot_dist, 0.0);
    EXPECT_LE(e.rot_dist, M_PI + 1e-9);
    const json j = to_json(e);
    for (const char* key : {"return", "length", "successes", "success", "consecutive_successes",
                            "dropped", "rot_dist", "fault"})
      EXPECT_TRUE(j.contains(key)) << key;
    const FinishedEpisode back = episode_from_json(j);
    EXPECT_EQ(back.length, e.length);
    EXPECT_DOUBLE_EQ(back.rot_dist, e.rot_dist);
    EXPECT_DOUBLE_EQ(back.consecutive_successes, e.consecutive_successes);
  }
}

}  // namespace
}  // namespace reorient
