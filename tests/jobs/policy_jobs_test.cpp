#include "engine/jobs/policy_jobs.h"

#include <gtest/gtest.h>

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "engine/core/fs.h"
#include "engine/jobs/registry.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/policy_checkpoint.h"
#include "engine/nn/threads.h"
#include "tests/memory_context.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;
using test::MemoryContext;

std::string field_of(const json& spec) {
  try {
    builtin_registry().validate(spec);
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(PolicyJobs, KindsAreRegisteredAndPresetsSupplyDefaults) {
  const auto& r = builtin_registry();
  for (const char* k : {"policy.train", "policy.eval", "ppo.classic"})
    ASSERT_NE(r.find(k), nullptr) << k;
  const JobSpec paper = r.validate({{"kind", "policy.train"}, {"config", {{"preset", "paper"}}}});
  EXPECT_EQ(paper.config["ppo"]["policy"]["actor_hidden"], json({1024, 512, 256, 128}));
  EXPECT_EQ(paper.config["ppo"]["runner"]["num_steps_per_env"], 64);
  const JobSpec small = r.validate(
      {{"kind", "policy.train"},
       {"config", {{"ppo", {{"runner", {{"iterations", 7}}}}}}}});
  EXPECT_EQ(small.config["ppo"]["policy"]["actor_hidden"], json({128, 128}));
  EXPECT_EQ(small.config["ppo"]["runner"]["iterations"], 7);
  EXPECT_EQ(field_of({{"kind", "policy.train"}, {"config", {{"preset", "huge"}}}}),
            "config.preset");
  EXPECT_EQ(
      field_of({{"kind", "policy.train"}, {"config", {{"env", {{"actor_layout", "proprio"}}}}}}),
      "config.env.actor_layout");
  EXPECT_EQ(field_of({{"kind", "policy.train"},
                      {"config", {{"ppo", {{"algorithm", {{"gamma", 2}}}}}}}}),
            "config.ppo.algorithm.gamma");
  EXPECT_EQ(field_of({{"kind", "policy.eval"}, {"config", json::object()}}), "config.checkpoint");
  EXPECT_EQ(field_of({{"kind", "policy.eval"},
                      {"config", {{"checkpoint", "p.pt"}, {"actions", "greedy"}}}}),
            "config.actions");
}

TEST(PolicyJobs, PpoClassicRunsEndToEnd) {
  const auto& r = builtin_registry();
  const JobSpec s = r.validate(
      {{"kind", "ppo.classic"},
       {"config", {{"env", {{"num_envs", 16}}},
                   {"eval_envs", 8},
                   {"ppo", {{"runner", {{"iterations", 3}, {"num_steps_per_env", 16}}}}}}}});
  MemoryContext ctx(fs::temp_directory_path() / "reorient_ppo_classic_job");
  r.find("ppo.classic")->run(s.config, ctx);
  EXPECT_EQ(ctx.summary_json["iterations"], 3);
  EXPECT_EQ(ctx.summary_json["eval_episodes"], 8);
  EXPECT_TRUE(fs::exists(ctx.artifacts_dir() / "policy.pt"));
}

// configs/policy_teacher_paper.json as shipped (the paper's networks, 64 steps per env, the
// IsaacLab task) with only the scale cut down: 3 envs, 1 thread, 2 iterations.
TEST(PolicyJobs, PaperTeacherPresetRunsAFewIterationsAtReducedEnvCount) {
  json spec = json::parse(read_file(fs::path(REORIENT_SOURCE_DIR) / "configs/policy_teacher_paper.json"));
  spec["config"]["env"]["num_envs"] = 3;
  spec["config"]["env"]["threads"] = 1;
  spec["config"]["torch_threads"] = 1;
  spec["config"]["ppo"]["runner"]["iterations"] = 2;
  const auto& r = builtin_registry();
  const JobSpec s = r.validate(spec);
  EXPECT_EQ(s.config["ppo"]["policy"]["actor_hidden"], json({1024, 512, 256, 128}));
  EXPECT_EQ(s.config["ppo"]["runner"]["num_steps_per_env"], 64);
  MemoryContext ctx(fs::temp_directory_path() / "reorient_policy_paper_job");
  r.find("policy.train")->run(s.config, ctx);
  const json meta = learn::read_checkpoint_meta(ctx.artifacts_dir() / "policy.pt");
  EXPECT_EQ(meta["iteration"], 2);
  EXPECT_EQ(meta["actor_dim"], 154);
  EXPECT_EQ(meta["critic_dim"], 190);
  EXPECT_TRUE(ctx.has_metric("kl"));
}

TEST(PolicyJobs, TeacherTrainsAndEvaluatesOnTheHand) {
  const auto& r = builtin_registry();
  json env = {{"num_envs", 2}, {"task", {{"episode_length", 12}}}};
  const JobSpec train = r.validate(
      {{"kind", "policy.train"},
       {"config", {{"env", env},
                   {"ppo", {{"policy", {{"actor_hidden", {16}}, {"critic_hidden", {16}}}},
                            {"runner", {{"iterations", 2}, {"num_steps_per_env", 8}}}}}}}});
  MemoryContext tctx(fs::temp_directory_path() / "reorient_policy_train_job");
  // OpenBLAS's own pool is set to one thread by the job (a pool of two made policy.eval's
  // results depend on OMP_NUM_THREADS: 96 vs 97 successes of one checkpoint).
  using GetThreads = int (*)();
  auto* blas_threads = reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  const bool openblas = nn::set_blas_threads(2) && blas_threads != nullptr;
  r.find("policy.train")->run(train.config, tctx);
  if (openblas && std::getenv("OPENBLAS_NUM_THREADS") == nullptr) {
    EXPECT_EQ(blas_threads(), 1);
  }
  const auto ckpt = tctx.artifacts_dir() / "policy.pt";
  ASSERT_TRUE(fs::exists(ckpt));
  const json meta = learn::read_checkpoint_meta(ckpt);
  EXPECT_EQ(meta["actor_dim"], 154);
  EXPECT_EQ(meta["critic_dim"], 190);
  EXPECT_EQ(meta["iteration"], 2);

  const JobSpec eval = r.validate(
      {{"kind", "policy.eval"},
       {"config", {{"checkpoint", ckpt.string()},
                   {"trials", 3},
                   {"env", env},
                   {"frame_every", 5},
                   {"video_trials", 1},
                   {"video_every", 3},
                   {"viewer", {{"width", 96}, {"height", 72}}}}}});
  MemoryContext ectx(fs::temp_directory_path() / "reorient_policy_eval_job");
  r.find("policy.eval")->run(eval.config, ectx);
  const json& obj = ectx.summary_json["objects"][0];
  EXPECT_EQ(obj["trials"], 3);
  EXPECT_EQ(obj["successes"].get<int>() + obj["drops"].get<int>() + obj["timeouts"].get<int>() +
                obj["faults"].get<int>(),
            3);
  EXPECT_TRUE(fs::exists(ectx.artifacts_dir() / "policy_eval.csv"));
  EXPECT_EQ(ectx.summary_json["protocol"]["actions"], "deterministic (policy mean)");

  // Sampled actions (the diagnostic mode): the same accounting, reproducible for a seed.
  auto stochastic_eval = [&](const std::string& dir) {
    json c = eval.config;
    c["actions"] = "stochastic";
    c["frame_every"] = 0;
    c["video_trials"] = 0;
    MemoryContext sctx(fs::temp_directory_path() / dir);
    r.find("policy.eval")->run(r.validate({{"kind", "policy.eval"}, {"config", c}}).config, sctx);
    return sctx.summary_json;
  };
  const json s1 = stochastic_eval("reorient_policy_eval_sampled_a");
  const json s2 = stochastic_eval("reorient_policy_eval_sampled_b");
  EXPECT_EQ(s1["protocol"]["actions"], "stochastic (sampled from the policy)");
  EXPECT_EQ(s1["objects"], s2["objects"]);
  EXPECT_EQ(s1["objects"][0]["trials"], 3);

  // Frames: snapshots of trial 0 and a PNG sequence of the first trial.
  if (ectx.logged("frames disabled")) GTEST_SKIP() << "no EGL on this machine";
  ASSERT_FALSE(ectx.snapshots.empty());
  EXPECT_EQ(ectx.snapshots[0].name, "eval_rubiks_cube");
  EXPECT_EQ(ectx.snapshots[0].kind, Snapshot::Kind::kFrame);
  const fs::path seq = ectx.artifacts_dir() / "frames" / "rubiks_cube" / "trial_00";
  ASSERT_TRUE(fs::exists(seq / "frame_0000.png"));
  EXPECT_TRUE(ectx.has_artifact("frames/rubiks_cube/trial_00"));
  int frames = 0;
  for (const auto& f : fs::directory_iterator(seq)) {
    ++frames;
    const cv::Mat img = cv::imread(f.path().string(), cv::IMREAD_COLOR);
    ASSERT_EQ(img.cols, 96);
    ASSERT_EQ(img.rows, 72);
    cv::Scalar mean, stddev;
    cv::meanStdDev(img, mean, stddev);
    EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 15.0) << f.path();  // not a blank image
  }
  EXPECT_GE(frames, 2);
  EXPECT_LE(frames, 5);  // steps 0, 3, 6, 9, 12 at most (episodes of 12 steps)
  EXPECT_EQ(obj["videos"][0]["frames"], frames);
}

// eval.every: the protocol's deterministic trials during training; policy_best.pt is the first
// checkpoint with the most successes, and a resumed run (into another directory) keeps it.
TEST(PolicyJobs, TrainingEvaluationKeepsTheBestCheckpoint) {
  const auto& r = builtin_registry();
  json config = {{"env", {{"num_envs", 2}, {"task", {{"episode_length", 10}}}}},
                 {"eval", {{"every", 2}, {"trials", 3}}},
                 {"ppo", {{"policy", {{"actor_hidden", {16}}, {"critic_hidden", {16}}}},
                          {"runner", {{"iterations", 5}, {"num_steps_per_env", 4}}}}}};
  MemoryContext ctx(fs::temp_directory_path() / "reorient_policy_train_eval");
  r.find("policy.train")->run(r.validate({{"kind", "policy.train"}, {"config", config}}).config,
                              ctx);
  const auto evals = ctx.series("eval_success_rate");
  ASSERT_EQ(evals.size(), 3u);  // iterations 2, 4 and the last, 5
  EXPECT_EQ(evals[0].first, 2);
  EXPECT_EQ(evals[2].first, 5);
  std::pair<std::int64_t, double> want = evals[0];
  for (const auto& e : evals)
    if (e.second > want.second) want = e;
  const fs::path best_json = ctx.artifacts_dir() / "policy_best.json";
  ASSERT_TRUE(fs::exists(best_json));
  const json best = json::parse(read_file(best_json));
  EXPECT_EQ(best["iteration"], want.first);
  EXPECT_DOUBLE_EQ(best["success_rate"].get<double>(), want.second);
  EXPECT_EQ(best["trials"], 3);
  EXPECT_EQ(best["successes"].get<int>() + best["drops"].get<int>() +
                best["timeouts"].get<int>() + best["faults"].get<int>(),
            3);
  EXPECT_EQ(ctx.summary_json["best"], best);
  EXPECT_EQ(learn::read_checkpoint_meta(ctx.artifacts_dir() / "policy_best.pt")["iteration"],
            want.first);
  EXPECT_NO_THROW(learn::load_policy(ctx.artifacts_dir() / "policy_best.pt"));

  // Resume into another directory for 2 more iterations: the best so far comes along, and only
  // a strictly better evaluation replaces it.
  config["ppo"]["runner"]["iterations"] = 7;
  MemoryContext more(fs::temp_directory_path() / "reorient_policy_train_eval_more");
  more.resume = ctx.artifacts_dir() / "policy.pt";
  r.find("policy.train")->run(r.validate({{"kind", "policy.train"}, {"config", config}}).config,
                              more);
  ASSERT_EQ(more.series("eval_success_rate").size(), 2u);  // iterations 6 and 7
  const json after = json::parse(read_file(more.artifacts_dir() / "policy_best.json"));
  double top = want.second;
  std::int64_t top_it = want.first;
  for (const auto& e : more.series("eval_success_rate"))
    if (e.second > top) top = e.second, top_it = e.first;
  EXPECT_EQ(after["iteration"], top_it);
  EXPECT_TRUE(fs::exists(more.artifacts_dir() / "policy_best.pt"));
}

}  // namespace
}  // namespace reorient
