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
#include "engine/learn/frozen_encoder_input.h"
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

// Both cores for one run: the env pool on two threads and the update's actor and critic halves
// on torch's two threads give the same policy, bit for bit, as one thread of each (the
// minibatch sizes are large enough that ATen would split its ops if it could).
TEST(PolicyJobs, TwoThreadsTrainTheSamePolicyBitForBit) {
  const auto& r = builtin_registry();
  auto train = [&](int threads, const std::string& dir) {
    json config = {{"env", {{"num_envs", 8}, {"threads", threads}, {"task", {{"episode_length", 12}}}}},
                   {"torch_threads", threads},
                   {"ppo", {{"policy", {{"actor_hidden", {256, 128}}, {"critic_hidden", {256, 128}}}},
                            {"runner", {{"iterations", 2}, {"num_steps_per_env", 64}}}}}};
    MemoryContext ctx(fs::temp_directory_path() / dir);
    r.find("policy.train")->run(r.validate({{"kind", "policy.train"}, {"config", config}}).config,
                                ctx);
    return learn::load_policy(ctx.artifacts_dir() / "policy.pt");
  };
  const learn::ActorCritic one = train(1, "reorient_policy_threads_1");
  const learn::ActorCritic two = train(2, "reorient_policy_threads_2");
  nn::set_torch_threads(1);
  const auto a = one->named_parameters();
  const auto b = two->named_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (const auto& p : a) {
    ASSERT_TRUE(b.contains(p.key()));
    EXPECT_TRUE(torch::equal(p.value(), b[p.key()])) << p.key();
  }
  for (const auto& p : one->named_buffers())
    EXPECT_TRUE(torch::equal(p.value(), two->named_buffers()[p.key()])) << p.key();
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

  // The best checkpoint leaves Adam's moments out (it is what gets shipped); a run resumed
  // from it continues with fresh ones.
  EXPECT_LT(fs::file_size(ctx.artifacts_dir() / "policy_best.pt"),
            fs::file_size(ctx.artifacts_dir() / "policy.pt"));
  config["ppo"]["runner"]["iterations"] = int(want.first) + 1;
  MemoryContext from_best(fs::temp_directory_path() / "reorient_policy_train_from_best");
  from_best.resume = ctx.artifacts_dir() / "policy_best.pt";
  r.find("policy.train")->run(r.validate({{"kind", "policy.train"}, {"config", config}}).config,
                              from_best);
  EXPECT_TRUE(fs::exists(from_best.artifacts_dir() / "policy.pt"));
  bool said = false;
  for (const auto& line : from_best.logs) said |= line.find("fresh moments") != std::string::npos;
  EXPECT_TRUE(said);
}

// The goal curriculum inside policy.train: goals "relative" by 0 rad are reached at once, so
// every evaluation passes and the run moves one stage per evaluation up to the task's own goals
// (IsaacLab's); the stage is in the checkpoint, a resumed run continues from it, the final
// evaluation is on the task's goals, and a curriculum without evaluations is refused.
TEST(PolicyJobs, GoalCurriculumAdvancesAtEvaluationsAndResumesItsStage) {
  const auto& r = builtin_registry();
  const json easy = {{"goal_sampling", "relative"}, {"goal_angle", {0.0, 0.0}}, {"advance_at", 0.5}};
  json config = {{"env", {{"num_envs", 2}, {"task", {{"episode_length", 8}}}}},
                 {"eval", {{"every", 1}, {"trials", 2}}},
                 {"curriculum", {{"stages", {easy, easy}}}},
                 {"ppo", {{"policy", {{"actor_hidden", {16}}, {"critic_hidden", {16}}}},
                          {"runner", {{"iterations", 1}, {"num_steps_per_env", 4}}}}}};
  MemoryContext ctx(fs::temp_directory_path() / "reorient_policy_curriculum");
  r.find("policy.train")->run(r.validate({{"kind", "policy.train"}, {"config", config}}).config,
                              ctx);
  // Iteration 1: stage 0 while training, its evaluation passes, stage 1 from then on.
  ASSERT_EQ(ctx.series("curriculum_stage").size(), 1u);
  EXPECT_EQ(ctx.series("curriculum_stage")[0].second, 0.0);
  EXPECT_DOUBLE_EQ(ctx.series("eval_success_rate")[0].second, 1.0);
  EXPECT_EQ(ctx.summary_json["curriculum"]["stage"], 1);
  EXPECT_EQ(ctx.summary_json["curriculum"]["stages"].size(), 3u);
  EXPECT_EQ(ctx.summary_json["final_eval"]["goals"]["goal_sampling"], "isaaclab");
  // The easy stages reset the object upright; the final stage is the task's reset (IsaacLab's).
  EXPECT_EQ(ctx.summary_json["curriculum"]["stages"][0]["object_reset_rotation"], "identity");
  EXPECT_EQ(ctx.summary_json["final_eval"]["goals"]["object_reset_rotation"], "isaaclab");
  EXPECT_EQ(ctx.summary_json["final_eval"]["actions"], "deterministic");
  EXPECT_EQ(ctx.summary_json["final_eval"]["trials"], 2);
  EXPECT_TRUE(ctx.has_metric("final_eval_success_rate"));
  EXPECT_EQ(learn::read_checkpoint_meta(ctx.artifacts_dir() / "policy.pt")["job_state"]
                                       ["curriculum"]["stage"],
            1);

  // Resumed for one more iteration: it trains at stage 1, passes it, ends at the final stage.
  config["ppo"]["runner"]["iterations"] = 2;
  MemoryContext more(fs::temp_directory_path() / "reorient_policy_curriculum_more");
  more.resume = ctx.artifacts_dir() / "policy.pt";
  r.find("policy.train")->run(r.validate({{"kind", "policy.train"}, {"config", config}}).config,
                              more);
  ASSERT_EQ(more.series("curriculum_stage").size(), 1u);
  EXPECT_EQ(more.series("curriculum_stage")[0].second, 1.0);
  EXPECT_EQ(more.summary_json["curriculum"]["stage"], 2);
  EXPECT_TRUE(more.logged("resumed at stage 1"));
  // The best checkpoint ranks the later stage first.
  EXPECT_EQ(json::parse(read_file(more.artifacts_dir() / "policy_best.json"))["curriculum_stage"],
            1);

  // Another curriculum cannot continue this one's checkpoint.
  json other = config;
  other["curriculum"]["stages"] = {easy};
  MemoryContext bad(fs::temp_directory_path() / "reorient_policy_curriculum_bad");
  bad.resume = ctx.artifacts_dir() / "policy.pt";
  try {
    r.find("policy.train")->run(r.validate({{"kind", "policy.train"}, {"config", other}}).config,
                                bad);
    ADD_FAILURE() << "resumed another curriculum";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("other stages"), std::string::npos) << e.what();
  }
  json no_eval = config;
  no_eval["eval"]["every"] = 0;
  EXPECT_EQ(field_of({{"kind", "policy.train"}, {"config", no_eval}}), "config.eval.every");
  json bad_stage = config;
  bad_stage["curriculum"]["stages"][0]["advance_at"] = 0;
  EXPECT_EQ(field_of({{"kind", "policy.train"}, {"config", bad_stage}}),
            "config.curriculum.stages[0].advance_at");
}

// Stochastic validation samples the policy's Gaussian, from a generator seeded by eval.seed: the
// same figures on a rerun, others than the policy mean's (the final evaluation follows it too).
TEST(PolicyJobs, StochasticValidationIsSeededAndDiffersFromTheMean) {
  const auto& r = builtin_registry();
  const json easy = {{"goal_sampling", "relative"}, {"goal_angle", {0.0, 0.0}}, {"advance_at", 1.0}};
  auto final_eval = [&](const std::string& actions, const std::string& name) {
    const json config = {
        {"env", {{"num_envs", 2}, {"task", {{"episode_length", 12}}}}},
        {"eval", {{"every", 1}, {"trials", 4}, {"actions", actions}}},
        {"curriculum", {{"stages", {easy}}}},
        {"ppo", {{"policy", {{"actor_hidden", {16}}, {"critic_hidden", {16}}, {"init_std", 1.0}}},
                 {"runner", {{"iterations", 1}, {"num_steps_per_env", 4}}}}}};
    MemoryContext ctx(fs::temp_directory_path() / name);
    r.find("policy.train")->run(r.validate({{"kind", "policy.train"}, {"config", config}}).config,
                                ctx);
    EXPECT_EQ(ctx.summary_json["final_eval"]["actions"], actions);
    return ctx.summary_json["final_eval"];
  };
  const json mean = final_eval("deterministic", "reorient_policy_val_det");
  const json a = final_eval("stochastic", "reorient_policy_val_sto_a");
  const json b = final_eval("stochastic", "reorient_policy_val_sto_b");
  ASSERT_TRUE(a["timeout_mean_rot_dist"].is_number()) << a.dump();
  EXPECT_EQ(a["timeout_mean_rot_dist"], b["timeout_mean_rot_dist"]);
  EXPECT_NE(a["timeout_mean_rot_dist"], mean["timeout_mean_rot_dist"]);
  json bad = {{"eval", {{"every", 1}, {"actions", "noisy"}}}};
  EXPECT_EQ(field_of({{"kind", "policy.train"}, {"config", bad}}), "config.eval.actions");
}

/// An untrained small encoder saved as encoder.train saves one, trained "on" `objects`.
fs::path save_encoder(const fs::path& path, const json& objects, int num_points = 512) {
  nn::EncoderConfig c = nn::encoder_preset(Preset::kSmall);
  c.num_points = num_points;
  torch::manual_seed(0);
  nn::PointNet2Encoder enc(c);
  fs::create_directories(path.parent_path());
  json meta = {{"format", "reorient.encoder/1"}, {"encoder", config::to_json(c)}};
  if (!objects.is_null()) meta["objects"] = objects;
  learn::save_checkpoint(path, *enc, nullptr, meta);
  return path;
}

json ours_config(const fs::path& encoder, int iterations) {
  return {{"method", "ours"},
          {"encoder", {{"checkpoint", encoder.string()}}},
          {"env", {{"num_envs", 4}, {"actor_layout", "proprio"}, {"task", {{"episode_length", 10}}}}},
          {"ppo", {{"policy", {{"actor_hidden", {16}}, {"critic_hidden", {16}}}},
                   {"runner", {{"iterations", iterations}, {"num_steps_per_env", 4}}}}},
          {"torch_threads", 2}};
}

std::string run_error(const json& kind_and_config) {
  const auto& r = builtin_registry();
  MemoryContext ctx(fs::temp_directory_path() / "reorient_ours_bad");
  try {
    const JobSpec s = r.validate(kind_and_config);
    r.find(s.kind)->run(s.config, ctx);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "<no error>";
}

// The paper's policy end to end: 2 iterations of 4 envs from the points sensor's clouds through
// the frozen encoder, then the protocol on the checkpoint with its latent-distance metrics and
// cloud snapshots.
TEST(PolicyJobs, OursTrainsFromCloudsAndEvaluates) {
  const auto& r = builtin_registry();
  const fs::path root = fs::temp_directory_path() / "reorient_ours_job";
  const fs::path enc = save_encoder(root / "encoder.pt", {"rubiks_cube"});
  MemoryContext tctx(root / "train");
  r.find("policy.train")->run(
      r.validate({{"kind", "policy.train"}, {"config", ours_config(enc, 2)}}).config, tctx);
  EXPECT_EQ(tctx.summary_json["iterations"], 2);
  EXPECT_EQ(tctx.summary_json["method"], "ours");
  EXPECT_TRUE(tctx.logged("vision: points sensor"));
  const fs::path ckpt = tctx.artifacts_dir() / "policy.pt";
  const json meta = learn::read_policy_header(ckpt);
  EXPECT_EQ(meta["actor_input"], "ours");
  EXPECT_EQ(meta["actor_dim"], 133 + 2 * 128 + 6);
  EXPECT_EQ(meta["critic_dim"], 190);
  EXPECT_EQ(meta["actor_input_config"]["encoder_checkpoint"], enc.string());
  // The encoder on disk is what the policy was trained with, untouched.
  EXPECT_EQ(meta["actor_input_config"]["encoder_fingerprint"],
            learn::encoder_fingerprint(learn::load_encoder(enc)));
  EXPECT_TRUE(tctx.has_metric("vision_s"));

  MemoryContext ectx(root / "eval");
  r.find("policy.eval")->run(
      r.validate({{"kind", "policy.eval"},
                  {"config", {{"checkpoint", ckpt.string()},
                              {"trials", 2},
                              {"env", {{"actor_layout", "proprio"},
                                       {"task", {{"episode_length", 10}}}}},
                              {"frame_every", 5},
                              {"video_trials", 0}}}})
          .config,
      ectx);
  const json& obj = ectx.summary_json["objects"][0];
  EXPECT_EQ(obj["trials"], 2);
  EXPECT_EQ(ectx.summary_json["method"], "ours");
  EXPECT_EQ(ectx.summary_json["sensor"], "points");
  const auto latent = ectx.series("latent_distance");
  const auto geodesic = ectx.series("geodesic_distance");
  ASSERT_GE(latent.size(), 2u);
  EXPECT_EQ(latent.size(), geodesic.size());
  for (const auto& [step, d] : geodesic) {
    EXPECT_GE(d, 0.0);
    EXPECT_LE(d, 3.1416);
  }
  int current = 0, goal = 0;
  for (const auto& snap : ectx.snapshots) {
    current += snap.name == "obs_rubiks_cube_current" && snap.kind == Snapshot::Kind::kCloud;
    goal += snap.name == "obs_rubiks_cube_goal" && snap.kind == Snapshot::Kind::kCloud;
  }
  EXPECT_GE(current, 1);
  EXPECT_EQ(current, goal);

  // The same checkpoint evaluated on rendered clouds (EGL), when this machine has it.
  MemoryContext rctx(root / "eval_render");
  bool rendered = true;
  try {
    r.find("policy.eval")->run(
        r.validate({{"kind", "policy.eval"},
                    {"config", {{"checkpoint", ckpt.string()},
                                {"trials", 2},
                                {"vision", {{"sensor", "render"}}},
                                {"env", {{"actor_layout", "proprio"},
                                         {"task", {{"episode_length", 10}}}}},
                                {"frame_every", 5},
                                {"video_trials", 0}}}})
            .config,
        rctx);
  } catch (const RunError& e) {
    rendered = false;
    EXPECT_NE(std::string(e.what()).find("needs EGL"), std::string::npos) << e.what();
  }
  if (rendered) {
    EXPECT_EQ(rctx.summary_json["sensor"], "render");
    EXPECT_EQ(rctx.summary_json["objects"][0]["trials"], 2);
    EXPECT_FALSE(rctx.series("latent_distance").empty());
  }

  // Evaluated with another encoder of the same architecture: refused, naming both files.
  const fs::path other = root / "other.pt";
  {
    nn::PointNet2Encoder o(nn::encoder_preset(Preset::kSmall));
    learn::save_checkpoint(other, *o, nullptr,
                           {{"format", "reorient.encoder/1"},
                            {"encoder", config::to_json(o->config())},
                            {"objects", {"rubiks_cube"}}});
  }
  const std::string msg = run_error(
      {{"kind", "policy.eval"},
       {"config", {{"checkpoint", ckpt.string()},
                   {"encoder", {{"checkpoint", other.string()}}},
                   {"trials", 1},
                   {"env", {{"actor_layout", "proprio"}}},
                   {"video_trials", 0}}}});
  EXPECT_NE(msg.find("other weights"), std::string::npos) << msg;
  EXPECT_NE(msg.find(other.string()), std::string::npos) << msg;
}

// A missing or mismatched encoder fails before training starts, naming the file and what is
// wrong.
TEST(PolicyJobs, OursRejectsAMissingOrMismatchedEncoder) {
  const fs::path root = fs::temp_directory_path() / "reorient_ours_bad_encoders";
  auto train = [](const json& config) { return json{{"kind", "policy.train"}, {"config", config}}; };
  // No encoder at all: a config error on the field.
  json none = ours_config("x", 1);
  none.erase("encoder");
  EXPECT_EQ(field_of(train(none)), "config.encoder.checkpoint");
  // The teacher layout for ours.
  json layout = ours_config("x", 1);
  layout["env"]["actor_layout"] = "teacher";
  EXPECT_EQ(field_of(train(layout)), "config.env.actor_layout");
  // A file that does not exist.
  std::string m = run_error(train(ours_config(root / "missing.pt", 1)));
  EXPECT_NE(m.find("missing.pt"), std::string::npos) << m;
  EXPECT_NE(m.find("does not exist"), std::string::npos) << m;
  // An encoder of other objects.
  const fs::path fruit = save_encoder(root / "fruit.pt", {"peach", "pear"});
  m = run_error(train(ours_config(fruit, 1)));
  EXPECT_NE(m.find("fruit.pt"), std::string::npos) << m;
  EXPECT_NE(m.find("rubiks_cube"), std::string::npos) << m;
  // Another point count than the vision config asks for.
  const fs::path e256 = save_encoder(root / "e256.pt", {"rubiks_cube"}, 256);
  json pts = ours_config(e256, 1);
  pts["vision"] = {{"num_points", 512}};
  m = run_error(train(pts));
  EXPECT_NE(m.find("e256.pt"), std::string::npos) << m;
  EXPECT_NE(m.find("256"), std::string::npos) << m;
  EXPECT_NE(m.find("config.vision.num_points"), std::string::npos) << m;
  // Not an encoder: a policy checkpoint.
  m = run_error(train(ours_config(fs::temp_directory_path() / "reorient_ours_job/train/policy.pt", 1)));
  EXPECT_NE(m.find("policy.pt"), std::string::npos) << m;
}

// configs/policy_ours_paper.json as shipped (the paper's encoder architecture and PPO) with the
// scale cut down: 2 envs, the points sensor, an untrained paper encoder, 1 iteration.
TEST(PolicyJobs, PaperOursPresetRunsAnIterationAtReducedScale) {
  json spec = json::parse(read_file(fs::path(REORIENT_SOURCE_DIR) / "configs/policy_ours_paper.json"));
  const fs::path root = fs::temp_directory_path() / "reorient_ours_paper";
  fs::create_directories(root);
  nn::EncoderConfig c = nn::encoder_preset(Preset::kPaper);
  nn::PointNet2Encoder enc(c);
  learn::save_checkpoint(root / "encoder.pt", *enc, nullptr,
                         {{"format", "reorient.encoder/1"}, {"encoder", config::to_json(c)},
                          {"objects", {"rubiks_cube"}}});
  spec["config"]["encoder"]["checkpoint"] = (root / "encoder.pt").string();
  spec["config"]["vision"]["sensor"] = "points";
  spec["config"]["env"]["num_envs"] = 2;
  spec["config"]["env"]["threads"] = 1;
  spec["config"]["torch_threads"] = 2;
  spec["config"]["ppo"] = {{"runner", {{"iterations", 1}, {"num_steps_per_env", 4}}},
                           {"algorithm", {{"num_mini_batches", 2}}}};
  const auto& r = builtin_registry();
  MemoryContext ctx(root / "run");
  r.find("policy.train")->run(r.validate(spec).config, ctx);
  EXPECT_EQ(ctx.summary_json["iterations"], 1);
  const json meta = learn::read_policy_header(ctx.artifacts_dir() / "policy.pt");
  EXPECT_EQ(meta["actor_dim"], 395);
  EXPECT_EQ(meta["actor_input_config"]["num_points"], 1024);
}


// A teacher checkpoint for the student tests: 1 PPO iteration of the teacher on 2 envs.
fs::path tiny_teacher(const fs::path& dir) {
  const auto& r = builtin_registry();
  MemoryContext ctx(dir);
  r.find("policy.train")
      ->run(r.validate({{"kind", "policy.train"},
                        {"config", {{"env", {{"num_envs", 2}, {"task", {{"episode_length", 10}}}}},
                                    {"ppo", {{"policy", {{"actor_hidden", {16}},
                                                         {"critic_hidden", {16}}}},
                                             {"runner", {{"iterations", 1},
                                                         {"num_steps_per_env", 4}}}}}}}})
                .config,
            ctx);
  return ctx.artifacts_dir() / "policy.pt";
}

json student_config(const fs::path& teacher, int iterations) {
  return {{"method", "student"},
          {"teacher", {{"checkpoint", teacher.string()}}},
          {"vision", {{"num_points", 64}}},
          {"env", {{"num_envs", 3}, {"actor_layout", "proprio"}, {"task", {{"episode_length", 10}}}}},
          {"distill", {{"iterations", iterations}, {"num_steps_per_env", 4},
                       {"num_learning_epochs", 2}}},
          {"eval", {{"every", 1}, {"trials", 2}}},
          {"torch_threads", 2}};
}

// The distilled student end to end: DAgger iterations on the cameras' clouds labelled by a
// teacher checkpoint, the validation keeping the best checkpoint, then the protocol on it.
TEST(PolicyJobs, StudentDistilsFromATeacherAndEvaluates) {
  const auto& r = builtin_registry();
  const fs::path root = fs::temp_directory_path() / "reorient_student_job";
  const fs::path teacher = tiny_teacher(root / "teacher");
  MemoryContext tctx(root / "train");
  r.find("policy.train")
      ->run(r.validate({{"kind", "policy.train"}, {"config", student_config(teacher, 2)}}).config,
            tctx);
  EXPECT_EQ(tctx.summary_json["iterations"], 2);
  EXPECT_EQ(tctx.summary_json["method"], "student");
  EXPECT_TRUE(tctx.has_metric("distill_loss"));
  EXPECT_TRUE(tctx.has_metric("action_mse"));
  EXPECT_TRUE(tctx.has_metric("eval_success_rate"));
  const fs::path ckpt = tctx.artifacts_dir() / "policy.pt";
  const json meta = learn::read_checkpoint_meta(ckpt);
  EXPECT_EQ(meta["format"], learn::kStudentCheckpointFormat);
  EXPECT_EQ(meta["proprio_dim"], 133);
  EXPECT_EQ(meta["critic_dim"], 190);
  EXPECT_EQ(meta["vision"]["num_points"], 64);
  EXPECT_EQ(meta["teacher_checkpoint"], teacher.string());
  EXPECT_EQ(meta["student"], config::to_json(learn::student_preset(Preset::kSmall)));
  EXPECT_TRUE(fs::exists(tctx.artifacts_dir() / "policy_best.pt"));

  MemoryContext ectx(root / "eval");
  r.find("policy.eval")
      ->run(r.validate({{"kind", "policy.eval"},
                        {"config", {{"checkpoint", ckpt.string()},
                                    {"trials", 2},
                                    {"env", {{"actor_layout", "proprio"},
                                             {"task", {{"episode_length", 10}}}}},
                                    {"frame_every", 5},
                                    {"video_trials", 0}}}})
                .config,
            ectx);
  EXPECT_EQ(ectx.summary_json["method"], "student");
  const json& obj = ectx.summary_json["objects"][0];
  EXPECT_EQ(obj["trials"], 2);
  EXPECT_EQ(obj["successes"].get<int>() + obj["drops"].get<int>() + obj["timeouts"].get<int>() +
                obj["faults"].get<int>(),
            2);
  // Another row count than the student's is refused, naming both.
  const std::string m = run_error(
      {{"kind", "policy.eval"},
       {"config", {{"checkpoint", ckpt.string()},
                   {"trials", 1},
                   {"vision", {{"num_points", 128}}},
                   {"env", {{"actor_layout", "proprio"}}},
                   {"video_trials", 0}}}});
  EXPECT_NE(m.find("128"), std::string::npos) << m;
  EXPECT_NE(m.find("64"), std::string::npos) << m;
}

// A teacher that does not fit the task is refused before any env is stepped, naming both
// layouts; missing fields are config errors on their paths.
TEST(PolicyJobs, StudentRefusesATeacherOfAnotherLayout) {
  const fs::path root = fs::temp_directory_path() / "reorient_student_bad_teacher";
  auto train = [](const json& config) { return json{{"kind", "policy.train"}, {"config", config}}; };
  json none = student_config("x", 1);
  none.erase("teacher");
  EXPECT_EQ(field_of(train(none)), "config.teacher.checkpoint");
  json rows = student_config("x", 1);
  rows.erase("vision");
  EXPECT_EQ(field_of(train(rows)), "config.vision.num_points");
  json layout = student_config("x", 1);
  layout["env"]["actor_layout"] = "teacher";
  EXPECT_EQ(field_of(train(layout)), "config.env.actor_layout");
  std::string m = run_error(train(student_config(root / "missing.pt", 1)));
  EXPECT_NE(m.find("missing.pt"), std::string::npos) << m;
  // A PPO policy of the point-mass task: its layout and action count, and the task's.
  const auto& r = builtin_registry();
  MemoryContext pctx(root / "classic");
  r.find("ppo.classic")
      ->run(r.validate({{"kind", "ppo.classic"},
                        {"config", {{"ppo", {{"runner", {{"iterations", 1}}}}}, {"eval_envs", 2}}}})
                .config,
            pctx);
  m = run_error(train(student_config(pctx.artifacts_dir() / "policy.pt", 1)));
  EXPECT_NE(m.find("config.teacher.checkpoint"), std::string::npos) << m;
  EXPECT_NE(m.find("'teacher' (154)"), std::string::npos) << m;
  EXPECT_NE(m.find("'critic' (190)"), std::string::npos) << m;
  EXPECT_NE(m.find("20 actions"), std::string::npos) << m;
}

// configs/policy_student_paper.json as shipped (the paper's network and distillation) cut down
// to 2 envs and 1 iteration of 2 steps.
TEST(PolicyJobs, PaperStudentPresetRunsAnIterationAtReducedScale) {
  json spec =
      json::parse(read_file(fs::path(REORIENT_SOURCE_DIR) / "configs/policy_student_paper.json"));
  const fs::path root = fs::temp_directory_path() / "reorient_student_paper";
  spec["config"]["teacher"]["checkpoint"] = tiny_teacher(root / "teacher").string();
  spec["config"]["env"]["num_envs"] = 2;
  spec["config"]["vision"]["sensor"] = "points";
  spec["config"]["distill"]["iterations"] = 1;
  spec["config"]["distill"]["num_steps_per_env"] = 2;
  spec["config"]["distill"]["num_learning_epochs"] = 1;
  spec["config"]["distill"]["num_mini_batches"] = 1;
  spec["config"]["eval"]["every"] = 0;
  spec["config"]["torch_threads"] = 2;
  const auto& r = builtin_registry();
  MemoryContext ctx(root / "run");
  r.find("policy.train")->run(r.validate(spec).config, ctx);
  EXPECT_EQ(ctx.summary_json["iterations"], 1);
  const json meta = learn::read_checkpoint_meta(ctx.artifacts_dir() / "policy.pt");
  EXPECT_EQ(meta["vision"]["num_points"], 1024);
  EXPECT_EQ(meta["student"], config::to_json(learn::student_preset(Preset::kPaper)));
}


// The shipped small teacher and student (models/) load and run under the protocol with their
// evaluation presets (2 trials here; the presets' 100 give the README's figures).
TEST(PolicyJobs, ShippedTeacherAndStudentEvaluate) {
  const auto& r = builtin_registry();
  for (const char* preset : {"policy_eval_teacher_small.json", "policy_eval_student_small.json"}) {
    SCOPED_TRACE(preset);
    json spec = json::parse(read_file(fs::path(REORIENT_SOURCE_DIR) / "configs" / preset));
    json& c = spec["config"];
    c["checkpoint"] = (fs::path(REORIENT_SOURCE_DIR) / c["checkpoint"].get<std::string>()).string();
    c["trials"] = 2;
    c["video_trials"] = 0;
    c["frame_every"] = 0;
    MemoryContext ctx(fs::temp_directory_path() / "reorient_shipped_policy_eval");
    r.find("policy.eval")->run(r.validate(spec).config, ctx);
    EXPECT_EQ(ctx.summary_json["objects"][0]["trials"], 2);
  }
}

TEST(PolicyJobs, TeacherEvaluatesOnEstimatedPosesAndOthersAreRefused) {
  const auto& r = builtin_registry();
  json spec = json::parse(
      read_file(fs::path(REORIENT_SOURCE_DIR) / "configs/policy_eval_teacher_small.json"));
  json& c = spec["config"];
  c["checkpoint"] = (fs::path(REORIENT_SOURCE_DIR) / c["checkpoint"].get<std::string>()).string();
  c["trials"] = 2;
  c["video_trials"] = 0;
  c["frame_every"] = 0;
  c["pose_source"] = "estimator";
  c["frame_every"] = 5;
  MemoryContext ctx(fs::temp_directory_path() / "reorient_estimator_policy_eval");
  r.find("policy.eval")->run(r.validate(spec).config, ctx);
  EXPECT_EQ(ctx.summary_json["pose_source"], "estimator");
  const json& o = ctx.summary_json["objects"][0];
  EXPECT_EQ(o["trials"], 2);
  const json& pe = o["pose_estimates"];
  EXPECT_GT(pe["estimates"].get<int>(), 2);
  EXPECT_GT(pe["substituted_rate"].get<double>(), 0.5);
  // The cube is tracked within a few degrees from its colours.
  EXPECT_LT(pe["rot_err"]["median"].get<double>(), 0.1);
  EXPECT_LT(pe["trans_err_mm"]["median"].get<double>(), 5.0);
  // Trial 0's registration (observed cloud, model at the estimate) for the dashboard.
  int registrations = 0;
  for (const auto& snap : ctx.snapshots) registrations += snap.name == "registration_rubiks_cube";
  EXPECT_GT(registrations, 0);

  // A policy that reads clouds has no pose fields to replace.
  json student = json::parse(
      read_file(fs::path(REORIENT_SOURCE_DIR) / "configs/policy_eval_student_small.json"));
  json& sc = student["config"];
  sc["checkpoint"] = (fs::path(REORIENT_SOURCE_DIR) / sc["checkpoint"].get<std::string>()).string();
  sc["trials"] = 1;
  sc["pose_source"] = "estimator";
  MemoryContext sctx(fs::temp_directory_path() / "reorient_estimator_student_eval");
  try {
    r.find("policy.eval")->run(r.validate(student).config, sctx);
    ADD_FAILURE() << "a student with pose_source estimator was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("pose_source"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace reorient
