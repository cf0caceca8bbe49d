#include "engine/jobs/sim_jobs.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "engine/jobs/registry.h"
#include "engine/jobs/sim_vec_env.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;

/// Keeps metrics and the summary in memory.
class MemoryContext : public RunContext {
 public:
  MemoryContext() : dir_(fs::temp_directory_path() / "reorient_sim_jobs_test") {
    fs::create_directories(dir_);
  }
  void metric(std::int64_t step, std::string_view name, double value) override {
    metrics[std::string(name)].push_back({step, value});
  }
  void progress(double f, std::string_view) override { last_progress = f; }
  void log(std::string_view l) override { logs.emplace_back(l); }
  void snapshot(const Snapshot& snap) override { snapshots.push_back(snap); }
  void artifact(const std::string&) override {}
  void summary(const json& s) override { summary_json = s; }
  bool should_stop() const override { return false; }
  fs::path artifacts_dir() const override { return dir_; }

  std::map<std::string, std::vector<std::pair<std::int64_t, double>>> metrics;
  json summary_json;
  double last_progress = 0;
  std::vector<std::string> logs;
  std::vector<Snapshot> snapshots;
  bool logged(const std::string& what) const {
    for (const auto& l : logs)
      if (l.find(what) != std::string::npos) return true;
    return false;
  }

 private:
  fs::path dir_;
};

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
  ASSERT_EQ(ctx.metrics["mean_reward"].size(), 4u);
  EXPECT_EQ(ctx.metrics["mean_reward"].back().first, 40);
  for (const auto& [step, v] : ctx.metrics["mean_reward"]) EXPECT_TRUE(std::isfinite(v));
  for (const auto& [step, v] : ctx.metrics["env_steps_per_s"]) EXPECT_GT(v, 0);
  ASSERT_EQ(ctx.metrics["drops"].size(), 4u);
  ASSERT_FALSE(ctx.metrics["episode_length"].empty());  // time-outs at 15 and 30
  for (const auto& [step, v] : ctx.metrics["episode_length"]) {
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
  EXPECT_EQ(ctx.last_progress, 1.0);
}

TEST(SimRollout, PublishesRenderedFramesOfTheScene) {
  SimRolloutConfig c = tiny();
  c.num_envs = 1;
  c.steps = 20;
  c.frame_every = 10;
  c.viewer.width = 160;
  c.viewer.height = 120;
  c.viewer.format = "png";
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
  c.actions = "zero";
  run_sim_rollout(c, zero);
  c.actions = "sinusoid";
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
  for (const json& e : st.finished) {
    EXPECT_EQ(e["length"], 4);
    for (const char* key : {"return", "successes", "consecutive_successes", "dropped", "fault"})
      EXPECT_TRUE(e.contains(key)) << key;
    // d_R of the last step: a distance on SO(3), in [0, pi].
    EXPECT_GE(e["rot_dist"].get<double>(), 0.0);
    EXPECT_LE(e["rot_dist"].get<double>(), M_PI + 1e-9);
  }
}

}  // namespace
}  // namespace reorient
