#include "engine/jobs/sim_jobs.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <opencv2/imgcodecs.hpp>

#include "engine/jobs/interactive_session.h"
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

// --- sim.interactive (engine/jobs/interactive_session.h) --------------------------------------

namespace reorient {
namespace {

TEST(InteractiveControl, ParsesAndNormalisesEveryAction) {
  using A = SessionControl::Action;
  const SessionControl q = parse_session_control(
      {{"action", "set_goal"}, {"quaternion", {0.0, 0.0, 0.0, 2.0}}});  // norm 2: normalised
  EXPECT_EQ(q.action, A::kSetGoal);
  EXPECT_EQ(q.goal, SessionControl::Goal::kQuaternion);
  EXPECT_EQ(q.to_json(), json({{"action", "set_goal"},
                               {"quaternion", {0.0, 0.0, 0.0, 1.0}},
                               {"relative", false}}));
  const SessionControl aa = parse_session_control(
      {{"action", "set_goal"}, {"axis", {0, 0, 3}}, {"angle", -0.3}, {"relative", true}});
  EXPECT_EQ(aa.to_json(), json({{"action", "set_goal"},
                                {"axis", {0.0, 0.0, 1.0}},
                                {"angle", -0.3},
                                {"relative", true}}));
  EXPECT_EQ(parse_session_control({{"action", "set_goal"}, {"random", true}}).to_json(),
            json({{"action", "set_goal"}, {"random", true}}));
  EXPECT_EQ(parse_session_control({{"action", "step"}}).steps, 1);
  EXPECT_EQ(parse_session_control({{"action", "step"}, {"steps", 7}}).to_json(),
            json({{"action", "step"}, {"steps", 7}}));
  EXPECT_EQ(parse_session_control({{"action", "speed"}, {"factor", 0.5}}).factor, 0.5);
  EXPECT_EQ(parse_session_control({{"action", "view"}, {"name", "top"}}).view, SessionView::kTop);
  for (const char* a : {"reset", "pause", "resume"})
    EXPECT_EQ(parse_session_control({{"action", a}}).to_json(), json({{"action", a}}));
  // The kind's control parser is this one.
  const JobKind* kind = builtin_registry().find("sim.interactive");
  ASSERT_NE(kind, nullptr);
  ASSERT_TRUE(kind->control);
  EXPECT_EQ(kind->control({{"action", "pause"}}), json({{"action", "pause"}}));
  EXPECT_FALSE(builtin_registry().find("sim.rollout")->control) << "only sessions take controls";
}

TEST(InteractiveControl, BadBodiesNameTheMember) {
  const std::vector<std::pair<json, std::string>> bad = {
      {json::array({1, 2}), ""},
      {json::object(), "action"},
      {{{"action", 3}}, "action"},
      {{{"action", "jump"}}, "action"},
      {{{"action", "pause"}, {"steps", 2}}, "steps"},
      {{{"action", "set_goal"}}, "action"},
      {{{"action", "set_goal"}, {"quaternion", {1, 0, 0, 0}}, {"random", true}}, "quaternion"},
      {{{"action", "set_goal"}, {"quaternion", {0, 0, 0, 0}}}, "quaternion"},
      {{{"action", "set_goal"}, {"quaternion", {3, 0, 0, 0}}}, "quaternion"},
      {{{"action", "set_goal"}, {"quaternion", {1, 0, 0}}}, "quaternion"},
      {{{"action", "set_goal"}, {"quaternion", {1, "x", 0, 0}}}, "quaternion"},
      {{{"action", "set_goal"}, {"axis", {0, 0, 0}}, {"angle", 1}}, "axis"},
      {{{"action", "set_goal"}, {"axis", {0, 0, 1}}}, "angle"},
      {{{"action", "set_goal"}, {"angle", 1}}, "axis"},
      {{{"action", "set_goal"}, {"axis", {0, 0, 1}}, {"angle", 20}}, "angle"},
      {{{"action", "set_goal"}, {"random", false}}, "random"},
      {{{"action", "set_goal"}, {"random", true}, {"relative", true}}, "relative"},
      {{{"action", "set_goal"}, {"random", true}, {"colour", "red"}}, "colour"},
      {{{"action", "step"}, {"steps", 0}}, "steps"},
      {{{"action", "step"}, {"steps", 1.5}}, "steps"},
      {{{"action", "speed"}}, "factor"},
      {{{"action", "speed"}, {"factor", 100}}, "factor"},
      {{{"action", "view"}, {"name", "under"}}, "name"},
  };
  for (const auto& [body, field] : bad) {
    try {
      parse_session_control(body);
      ADD_FAILURE() << "accepted " << body.dump();
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.field(), field) << body.dump() << ": " << e.what();
    }
  }
}

/// A session of the shipped small teacher on its own task (goals 0.2-0.4 rad about z).
InteractiveConfig teacher_session() {
  InteractiveConfig c;
  c.checkpoint = std::string(REORIENT_SOURCE_DIR) + "/models/policy_teacher_small/policy_best.pt";
  c.task.object_reset_rotation = ResetRotation::kIdentity;
  c.task.goal_sampling = GoalSampling::kRelative;
  c.task.goal_axis = GoalAxis::kZ;
  c.task.goal_angle = {0.2, 0.4};
  c.cloud_rate = 0;
  c.viewer.width = 96;
  c.viewer.height = 72;
  return c;
}

SessionControl control(const json& body) { return parse_session_control(body); }

TEST(InteractiveSession, AGoalSetByHandIsReachedReportedOnceAndKept) {
  MemoryContext ctx;
  InteractiveSession s(teacher_session(), ctx);
  for (int i = 0; i < 30; ++i) s.tick();  // let the cube settle in the palm
  s.apply(control({{"action", "set_goal"}, {"axis", {0, 0, 1}}, {"angle", 0.3}, {"relative", true}}));
  EXPECT_NEAR(s.rot_dist(), 0.3, 1e-6) << "relative: from the object's orientation now";
  const so3::Quat goal = s.goal();
  const long before = s.successes();  // the task's own first goal may be reached while settling
  int reached = -1;
  for (int t = 0; t < 400 && reached < 0; ++t) {
    const TickResult r = s.tick();
    ASSERT_FALSE(r.dropped) << "tick " << t;
    if (r.success) reached = t;
  }
  ASSERT_GE(reached, 0) << "the teacher reaches a 0.3 rad turn about the palm normal";
  EXPECT_EQ(s.successes(), before + 1);
  EXPECT_LT(s.goal().angularDistance(goal), 1e-12) << "the user's goal stays after a success";
  for (int t = 0; t < 30; ++t) ASSERT_FALSE(s.tick().dropped) << "tick " << t;
  EXPECT_EQ(s.successes(), before + 1) << "one success per goal";
  EXPECT_LT(s.goal().angularDistance(goal), 1e-12);
}

TEST(InteractiveSession, PauseStepResumeResetAndViews) {
  MemoryContext ctx;
  InteractiveConfig cfg = teacher_session();
  cfg.start_paused = true;
  InteractiveSession s(cfg, ctx);
  EXPECT_FALSE(s.tick().stepped);
  s.apply(control({{"action", "step"}, {"steps", 3}}));
  for (int i = 0; i < 5; ++i) s.tick();
  EXPECT_EQ(s.ticks(), 3);
  s.apply(control({{"action", "resume"}}));
  EXPECT_TRUE(s.tick().stepped);
  s.apply(control({{"action", "pause"}}));
  EXPECT_FALSE(s.tick().stepped);
  EXPECT_EQ(s.ticks(), 4);
  const so3::Quat g(Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitX()));
  const auto w = so3::to_wxyz(g);
  s.apply(control({{"action", "set_goal"}, {"quaternion", {w[0], w[1], w[2], w[3]}}}));
  EXPECT_LT(s.goal().angularDistance(g), 1e-9);
  s.apply(control({{"action", "reset"}}));
  EXPECT_LT(s.goal().angularDistance(g), 1e-9) << "a reset keeps the user's goal";
  s.apply(control({{"action", "speed"}, {"factor", 2.5}}));
  EXPECT_EQ(s.speed(), 2.5);
  // A random goal is the task's: 0.2-0.4 rad about z from the object.
  s.apply(control({{"action", "set_goal"}, {"random", true}}));
  EXPECT_GE(s.rot_dist(), 0.2 - 1e-9);
  EXPECT_LE(s.rot_dist(), 0.4 + 1e-9);
  // Views move the camera.
  auto f1 = s.frame(0);
  if (!f1) GTEST_SKIP() << "no EGL on this machine";
  s.apply(control({{"action", "view"}, {"name", "top"}}));
  auto f2 = s.frame(0);
  ASSERT_TRUE(f2);
  EXPECT_NE(f1->bytes, f2->bytes);
  EXPECT_EQ(f1->name, "live");
  EXPECT_EQ(f1->mime, "image/jpeg");
}

TEST(InteractiveSession, TheRealTimeLoopAppliesControlsAndReportsWhatItShows) {
  MemoryContext ctx;
  InteractiveConfig cfg = teacher_session();
  cfg.max_duration_s = 1.5;
  cfg.cloud_rate = 4;
  int calls = 0;
  ctx.controls = [&](test::MemoryContext&) {
    if (++calls != 5) return std::vector<json>{};
    return std::vector<json>{
        {{"id", 11},
         {"control", {{"action", "set_goal"}, {"axis", {0, 0, 1}}, {"angle", 0.3}, {"relative", true}}}},
        {{"id", 12}, {"control", {{"action", "jump"}}}}};
  };
  run_interactive(cfg, ctx);
  const auto applied = ctx.series("control_applied");
  ASSERT_EQ(applied.size(), 1u);
  EXPECT_EQ(applied[0].second, 11.0);
  EXPECT_TRUE(ctx.logged("control 12 ignored")) << "a bad control is logged, not fatal";
  EXPECT_EQ(ctx.summary_json["controls_applied"], 1);
  EXPECT_EQ(ctx.summary_json["controls_ignored"], 1);
  EXPECT_GT(ctx.summary_json["ticks"].get<long>(), 0);
  EXPECT_FALSE(ctx.series("rot_dist").empty());
  EXPECT_FALSE(ctx.series("speed_achieved").empty());
  bool current = false, goal = false;
  for (const auto& sn : ctx.snapshots) {
    current |= sn.name == "live_current";
    goal |= sn.name == "live_goal";
  }
  EXPECT_TRUE(current && goal) << "the teacher's session shows the cameras' clouds too";
  // A frame right after the control and one after the first step that follows it.
  std::set<std::int64_t> frame_steps;
  for (const auto& sn : ctx.snapshots)
    if (sn.kind == Snapshot::Kind::kFrame) frame_steps.insert(sn.step);
  if (frame_steps.empty()) GTEST_SKIP() << "no EGL on this machine";
  const std::int64_t t = applied[0].first;
  EXPECT_TRUE(frame_steps.count(t + 1))
      << "the frame of the first step after the control (the new goal marker, the hand's first "
         "reaction) is published at once";
}

}  // namespace
}  // namespace reorient
