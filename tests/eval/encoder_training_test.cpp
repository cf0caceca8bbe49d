#include "engine/core/alloc.h"
#include "engine/learn/encoder_trainer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "engine/eval/encoder_eval.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/rendered_pairs.h"
#include "tests/memory_context.h"

namespace reorient::learn {
namespace {

namespace fs = std::filesystem;
using test::MemoryContext;

/// A tiny encoder and schedule: seconds on 2 cores.
EncoderTrainConfig tiny_config() {
  EncoderTrainConfig c;
  nn::EncoderConfig e;
  e.num_points = 128;
  e.stages = {{0.5, 0.3, 16, {6, 16, 32}}, {0.25, 0.8, 16, {35, 64, 64}}};
  e.head = {64, 32};
  e.embedding_dim = 32;
  c.encoder = e;
  c.objects = {"pear", "rubiks_cube"};
  c.epochs = 6;
  c.pairs_per_object = 96;
  c.batch_size = 16;
  c.curriculum.stage_epochs = 100;  // unoccluded
  c.optimizer.lr = 3e-3;
  c.optimizer.warmup_epochs = 0.5;
  c.log_every_steps = 1;
  c.snapshot_every_steps = 5;
  c.seed = 7;
  return c;
}

std::vector<ObjectModel> objects_of(const EncoderTrainConfig& c) {
  std::vector<std::string> w;
  return load_training_objects(c, &w);
}

fs::path temp(const std::string& name) {
  auto d = fs::temp_directory_path() / ("reorient_trainer_" + name);
  fs::remove_all(d);
  return d;
}

TEST(PairSampler, PairsHaveTheirPlannedAngleBinAndSize) {
  const auto c = tiny_config();
  const auto objs = objects_of(c);
  PairSampler s({&objs[0], &objs[1]}, 128, 16, c.occlusion, c.augment);
  Rng rng(1);
  const auto plan = s.epoch_plan(32, 0.5, rng);
  ASSERT_EQ(plan.size(), 64u);
  int occluded = 0;
  for (const auto& p : plan) occluded += p.occlude;
  EXPECT_GT(occluded, 15);
  EXPECT_LT(occluded, 49);
  const PairBatch b = s.make_batch(plan, 0, 64, Rng(2));
  EXPECT_EQ(b.clouds1.sizes(), (std::vector<std::int64_t>{64, 128, 6}));
  for (int k = 0; k < 64; ++k) {
    const double a = b.angle[k].item<double>();
    EXPECT_GE(a, plan[k].bin * M_PI / 16 - 1e-5);
    EXPECT_LE(a, (plan[k].bin + 1) * M_PI / 16 + 1e-5);
    EXPECT_EQ(b.occluded[k] != 0, plan[k].occlude);
  }
  // Same streams -> same batch, whatever the thread count.
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const PairBatch b1 = s.make_batch(plan, 0, 64, Rng(2));
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(b.clouds1, b1.clouds1));
  EXPECT_TRUE(torch::equal(b.clouds2, b1.clouds2));
}

TEST(EncoderTrainer, CurriculumStagesFollowTheEpochs) {
  auto c = tiny_config();
  c.curriculum.stage_epochs = 2;
  EncoderTrainer t(c, objects_of(c));
  EXPECT_EQ(t.curriculum_stage(0), 0);
  EXPECT_EQ(t.curriculum_stage(2), 1);
  EXPECT_DOUBLE_EQ(t.occlusion_probability(5), 0.6);
  EXPECT_DOUBLE_EQ(t.occlusion_probability(40), 0.8);
}

TEST(EncoderTrainer, ShortRunDrivesLossDownAndCorrelationUp) {
  auto c = tiny_config();
  c.epochs = 10;
  EncoderTrainer t(c, objects_of(c));
  eval::EncoderEvalSettings es;
  es.pairs_per_object = 64;
  es.occlusion_levels = {0.0};
  const double before = eval::evaluate_encoder(t.model(), t.sampler(), es).pooled(0.0).pearson;
  MemoryContext ctx(temp("short"));
  ASSERT_TRUE(t.train(ctx));
  const double after = eval::evaluate_encoder(t.model(), t.sampler(), es).pooled(0.0).pearson;
  std::vector<double> losses;
  for (const auto& m : ctx.metrics)
    if (m.name == "loss") losses.push_back(m.value);
  ASSERT_EQ(static_cast<std::int64_t>(losses.size()), t.steps_per_epoch() * c.epochs);
  double first = 0, last = 0;
  for (int i = 0; i < 6; ++i) first += losses[i], last += losses[losses.size() - 1 - i];
  EXPECT_LT(last, 0.6 * first) << "loss did not go down: " << first / 6 << " -> " << last / 6;
  EXPECT_GT(after, before + 0.1) << "pearson " << before << " -> " << after;
  EXPECT_FALSE(ctx.snapshots.empty());
  EXPECT_TRUE(fs::exists(ctx.artifacts_dir() / "checkpoints/latest.pt"));
}

TEST(EncoderTrainer, ResumedCheckpointGivesTheSameNextLoss) {
  auto c = tiny_config();
  c.epochs = 2;
  // Uninterrupted reference: the losses of every step.
  EncoderTrainer ref(c, objects_of(c));
  MemoryContext rctx(temp("ref"));
  ASSERT_TRUE(ref.train(rctx));
  std::vector<double> ref_losses;
  for (const auto& m : rctx.metrics)
    if (m.name == "loss") ref_losses.push_back(m.value);

  // Stop mid-epoch after 7 steps (checkpoint written), resume in a fresh trainer.
  EncoderTrainer a(c, objects_of(c));
  MemoryContext actx(temp("stop"));
  actx.stop = [](const MemoryContext& c) { return c.series("loss").size() >= 7; };
  ASSERT_FALSE(a.train(actx));
  EncoderTrainer b(c, objects_of(c));
  b.resume(actx.artifacts_dir() / "checkpoints/latest.pt");
  EXPECT_EQ(b.global_step(), 7);
  MemoryContext bctx(temp("resume"));
  ASSERT_TRUE(b.train(bctx));
  std::vector<double> resumed;
  for (const auto& m : bctx.metrics)
    if (m.name == "loss") resumed.push_back(m.value);
  ASSERT_EQ(resumed.size() + 7, ref_losses.size());
  EXPECT_NEAR(resumed[0], ref_losses[7], 1e-5 * std::abs(ref_losses[7]));
  EXPECT_NEAR(resumed.back(), ref_losses.back(), 1e-3 * std::abs(ref_losses.back()));
}

TEST(EncoderTrainer, ResumeRejectsAnotherArchitecture) {
  auto c = tiny_config();
  c.epochs = 1;
  c.pairs_per_object = 16;
  EncoderTrainer a(c, objects_of(c));
  MemoryContext ctx(temp("arch"));
  ASSERT_TRUE(a.train(ctx));
  auto d = c;
  d.encoder->head = {64, 16};
  d.encoder->embedding_dim = 16;
  EncoderTrainer b(d, objects_of(d));
  EXPECT_THROW(b.resume(ctx.artifacts_dir() / "checkpoints/latest.pt"), RunError);
  EXPECT_THROW(b.resume(ctx.artifacts_dir() / "missing.pt"), RunError);
}

TEST(EncoderTrainConfig, InvalidConfigsNameTheField) {
  auto field = [](const char* text) {
    try {
      config::parse<EncoderTrainConfig>(json::parse(text));
    } catch (const ConfigError& e) {
      return e.field();
    }
    return std::string("<none>");
  };
  EXPECT_EQ(field(R"({"optimizer":{"lr":-1}})"), "config.optimizer.lr");
  EXPECT_EQ(field(R"({"objects":["banana"]})"), "config.objects[0]");
  EXPECT_EQ(field(R"({"objects":[]})"), "config.objects");
  EXPECT_EQ(field(R"({"preset":"huge"})"), "config.preset");
  EXPECT_EQ(field(R"({"curriculum":{"probabilities":[0,1.5]}})"), "config.curriculum.probabilities[1]");
  EXPECT_EQ(field(R"({"occlusion":{"min_fraction":0.5,"max_fraction":0.1}})"), "config.occlusion.max_fraction");
  EXPECT_EQ(field(R"({"batch_size":0})"), "config.batch_size");
  EXPECT_EQ(field(R"({"encoder":{"stages":[{"mlp":[7,16]}]}})").rfind("config.encoder.stages[0].mlp", 0), 0u);
}

/// Two objects with `per_object` samples each (the first of each with no visible point).
RenderedDataset small_dataset(int per_object) {
  RenderedDataset d;
  d.objects = {"pear", "rubiks_cube"};
  d.num_points = 48;
  Rng rng(5);
  for (int o = 0; o < 2; ++o)
    for (int i = 0; i < per_object; ++i) {
      RenderedSample s;
      s.object = o;
      s.visible = i == 0 ? 0 : 40;
      s.orientation = so3::random_uniform(rng);
      s.cloud = PointCloud(48);
      for (float& v : s.cloud.values()) v = static_cast<float>(rng.uniform(-0.05, 0.05));
      s.mask.assign(48, 0);
      for (std::size_t k = 0; k < s.visible; ++k) s.mask[k] = 1;
      d.samples.push_back(s);
    }
  return d;
}

TEST(RenderedPairs, SplitsAndBatchesPairsOfOneObjectDeterministically) {
  RenderedPairs::Settings st;
  st.num_points = 32;
  st.pairs_per_epoch = 10;
  st.batch_pairs = 4;
  st.holdout_fraction = 0.25;
  st.eval_pairs = 6;
  st.seed = 3;
  RenderedPairs a(small_dataset(13), st), b(small_dataset(13), st);
  EXPECT_EQ(a.skipped(), 2u);
  EXPECT_EQ(a.heldout_pairs(), 6u);
  EXPECT_EQ(a.steps_per_epoch(), 3);
  const RenderedDataset data = small_dataset(13);
  for (int step = 0; step < 3; ++step) {
    const PairBatch x = a.batch(0, step), y = b.batch(0, step);
    const long n = step < 2 ? 4 : 2;  // 10 pairs in batches of 4
    ASSERT_EQ(x.clouds1.sizes(), (std::vector<std::int64_t>{n, 32, 6}));
    ASSERT_EQ(x.clouds2.sizes(), x.clouds1.sizes());
    ASSERT_EQ(x.angle.size(0), n);
    EXPECT_TRUE(torch::equal(x.clouds1, y.clouds1));
    EXPECT_TRUE(torch::equal(x.angle, y.angle));
    for (long i = 0; i < n; ++i) {
      const float angle = x.angle[i].item<float>();
      EXPECT_GE(angle, 0.f);
      EXPECT_LE(angle, static_cast<float>(M_PI) + 1e-5f);
      // Every row is one of the sample's visible rows (no padding leaks in).
      EXPECT_LT(x.clouds1[i].abs().max().item<float>(), 0.05f + 1e-6f);
    }
  }
  // No object with two usable samples: a clear error.
  EXPECT_THROW(RenderedPairs(small_dataset(2), st), RunError);
}

TEST(RenderedPairs, TrainsAnEncoderThroughTheTrainersLoop) {
  RenderedPairs::Settings st;
  st.num_points = 128;
  st.pairs_per_epoch = 32;
  st.batch_pairs = 8;
  st.eval_pairs = 16;
  auto pairs = std::make_unique<RenderedPairs>(small_dataset(12), st);
  RenderedPairs& data = *pairs;
  auto c = tiny_config();
  c.epochs = 2;
  c.batch_size = 8;
  torch::manual_seed(1);
  nn::PointNet2Encoder model(*c.encoder);
  const double before = data.heldout_pearson(model);
  EXPECT_EQ(before, data.heldout_pearson(model));  // the same held-out clouds every time
  EncoderTrainer t(c, model, std::move(pairs));
  EXPECT_THROW(t.sampler(), std::logic_error);
  EXPECT_EQ(t.steps_per_epoch(), 4);
  MemoryContext ctx(temp("rendered"));
  ASSERT_TRUE(t.train(ctx));
  EXPECT_EQ(t.global_step(), 8);
  EXPECT_EQ(ctx.series("loss").size(), 8u);
  EXPECT_FALSE(ctx.has_metric("occlusion_stage"));  // the curriculum is the mesh pairs'
  EXPECT_TRUE(fs::exists(ctx.artifacts_dir() / "checkpoints/latest.pt"));
  EXPECT_TRUE(std::isfinite(data.heldout_pearson(model)));
}

TEST(InHandResolution, RocAucCountsOrderedPairsAndHalfTies) {
  EXPECT_DOUBLE_EQ(eval::roc_auc({3, 4}, {1, 2}), 1.0);
  EXPECT_DOUBLE_EQ(eval::roc_auc({1, 2}, {3, 4}), 0.0);
  EXPECT_DOUBLE_EQ(eval::roc_auc({1, 3}, {2, 4}), 0.25);  // only (3 > 2) of 4 pairs
  EXPECT_DOUBLE_EQ(eval::roc_auc({2}, {2}), 0.5);
  EXPECT_TRUE(std::isnan(eval::roc_auc({}, {1.0})));
}

// An "encoder" that is the identity on a 1-point cloud's x coordinate would be exact; a real
// untrained encoder on clouds whose geometry encodes the angle must score a finite report with
// the pairs it was given, and the same inputs give the same report.
TEST(InHandResolution, MeasuresEveryFigureOnGivenPairs) {
  nn::EncoderConfig c;
  c.num_points = 64;
  c.stages = {{0.5, 0.4, 8, {6, 16, 16}}, {0.5, 1.0, 8, {19, 32, 32}}};
  c.head = {32, 16};
  c.embedding_dim = 16;
  torch::manual_seed(0);
  nn::PointNet2Encoder enc(c);
  const int B = 40;
  torch::Tensor base = torch::rand({B, 64, 6});
  torch::Tensor angle = torch::linspace(0.0, 1.0, B, torch::kFloat64);
  // Goals: the cloud stretched along x in proportion to the angle.
  torch::Tensor goal = base.clone();
  goal.select(2, 0).mul_((1.0 + 3.0 * angle).to(torch::kFloat32).unsqueeze(1));
  const auto r = eval::in_hand_resolution(enc, base, base, goal, base, angle, 16);
  EXPECT_EQ(r.pairs, B);
  EXPECT_DOUBLE_EQ(r.self_noise, 0.0);  // the same cloud twice
  EXPECT_DOUBLE_EQ(r.zero_gap, 0.0);
  EXPECT_EQ(r.auc_near, 4);   // angles 0, 1/39, 2/39, 3/39
  EXPECT_EQ(r.auc_far, 8);    // 0.2 < a < 0.4: 8/39 .. 15/39
  EXPECT_TRUE(std::isfinite(r.pearson));
  EXPECT_TRUE(std::isfinite(r.auc));
  const auto again = eval::in_hand_resolution(enc, base, base, goal, base, angle, 7);
  EXPECT_NEAR(again.pearson, r.pearson, 1e-5);  // batch size does not change the result
  EXPECT_EQ(r.to_json()["pairs"], B);
}

TEST(Checkpoint, ExportedStateDictIsAPickledDict) {
  auto c = tiny_config();
  EncoderTrainer t(c, objects_of(c));
  const auto p = temp("export") / "sd.pt";
  fs::create_directories(p.parent_path());
  export_state_dict(p, *t.model());
  std::ifstream in(p, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto v = torch::pickle_load(bytes);
  ASSERT_TRUE(v.isGenericDict());
  const auto dict = v.toGenericDict();
  EXPECT_EQ(dict.size(), t.model()->named_parameters().size() + t.model()->named_buffers().size());
}

TEST(Checkpoint, CorruptFileIsAClearError) {
  const auto p = temp("corrupt") / "bad.pt";
  fs::create_directories(p.parent_path());
  std::ofstream(p) << "not a checkpoint";
  try {
    read_checkpoint_meta(p);
    FAIL();
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pt"), std::string::npos);
  }
}

}  // namespace
}  // namespace reorient::learn
