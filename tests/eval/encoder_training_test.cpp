#include "engine/core/alloc.h"
#include "engine/learn/encoder_trainer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "engine/eval/encoder_eval.h"
#include "engine/learn/checkpoint.h"

namespace reorient::learn {
namespace {

namespace fs = std::filesystem;

/// A RunContext that keeps everything in memory (artifacts in a temp dir).
class MemoryContext : public RunContext {
 public:
  explicit MemoryContext(fs::path dir) : dir_(std::move(dir)) { fs::create_directories(dir_); }
  void metric(std::int64_t step, std::string_view name, double value) override {
    metrics.push_back({step, std::string(name), value});
  }
  void progress(double, std::string_view) override {}
  void log(std::string_view) override {}
  void snapshot(const Snapshot& s) override { snapshots.push_back(s); }
  void artifact(const std::string&) override {}
  void summary(const json&) override {}
  bool should_stop() const override { return stop_after >= 0 && steps_seen() >= stop_after; }
  fs::path artifacts_dir() const override { return dir_; }
  std::int64_t steps_seen() const {
    std::int64_t n = 0;
    for (const auto& m : metrics) n += m.name == "loss";
    return n;
  }
  struct M {
    std::int64_t step;
    std::string name;
    double value;
  };
  std::vector<M> metrics;
  std::vector<Snapshot> snapshots;
  std::int64_t stop_after = -1;

 private:
  fs::path dir_;
};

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
  actx.stop_after = 7;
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
