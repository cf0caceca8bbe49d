// dataset.render and encoder.finetune end to end on tiny settings.
#include "engine/jobs/render_jobs.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <set>

#include "engine/core/error.h"
#include "engine/geometry/cloud_codec.h"
#include "engine/core/fs.h"
#include "engine/jobs/encoder_jobs.h"
#include "engine/jobs/registry.h"
#include "engine/learn/checkpoint.h"
#include "engine/nn/encoder.h"
#include "tests/memory_context.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;
using test::MemoryContext;

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("reorient_render_jobs_" + name + "_" +
                                                  std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

TEST(RenderJobs, DatasetRenderThenFinetuneReportsCorrelationBeforeAndAfter) {
  const fs::path dir = temp_dir("e2e");
  DatasetRenderConfig dc;
  dc.objects = {"rubiks_cube", "pear"};
  dc.samples_per_object = 24;
  dc.observation.num_points = 256;
  dc.viewer.width = 160;
  dc.viewer.height = 120;
  MemoryContext render_ctx(dir / "render");
  try {
    run_dataset_render(dc, render_ctx);
  } catch (const render::EglError& e) {
    GTEST_SKIP() << "no EGL display: " << e.what();
  }
  // One frame, then per batch of batch_envs samples its first sample's fused and goal clouds.
  ASSERT_EQ(render_ctx.snapshots.size(), 1u + 2u * ((48 + dc.batch_envs - 1) / dc.batch_envs));
  EXPECT_EQ(render_ctx.snapshots[0].kind, Snapshot::Kind::kFrame);
  EXPECT_EQ(render_ctx.snapshots[0].mime, "image/jpeg");
  EXPECT_EQ(render_ctx.snapshots[1].name, "sample_current");
  EXPECT_EQ(render_ctx.snapshots[2].name, "sample_goal");
  EXPECT_EQ(render_ctx.snapshots[2].kind, Snapshot::Kind::kCloud);
  EXPECT_GT(decode_clouds(render_ctx.snapshots[1].bytes)[0].size(), 50u);
  EXPECT_EQ(decode_clouds(render_ctx.snapshots[2].bytes)[0].size(),
            static_cast<std::size_t>(dc.observation.goal_points));
  const RenderedDataset data = read_rendered_dataset(dir / "render" / "rendered_clouds.bin");
  ASSERT_EQ(data.samples.size(), 48u);
  double visible = 0;
  for (const auto& s : data.samples) {
    visible += s.visible;
    // Rendered points lie near the object at the rig target.
    for (std::size_t i = 0; i < s.visible; ++i)
      EXPECT_LT((s.cloud.xyz(i) - Eigen::Vector3f(0, 0, 0.5f)).norm(), 0.15f);
  }
  EXPECT_GT(visible / data.samples.size(), 100.0);
  EXPECT_GT(render_ctx.summary_json["mean_visible_points"].get<double>(), 100.0);

  // A tiny encoder "trained" elsewhere: a checkpoint in encoder.train's format.
  torch::manual_seed(0);
  nn::EncoderConfig arch;
  arch.num_points = 128;
  arch.stages = {{0.5, 0.3, 16, {6, 16, 32}}, {0.25, 0.8, 16, {35, 64, 64}}};
  arch.head = {64, 32};
  arch.embedding_dim = 32;
  nn::PointNet2Encoder model(arch);
  fs::create_directories(dir);
  learn::save_checkpoint(dir / "encoder.pt", *model, nullptr,
                         json{{"format", "reorient.encoder/1"}, {"encoder", config::to_json(arch)}});
  EncoderFinetuneConfig fc;
  fc.checkpoint = (dir / "encoder.pt").string();
  fc.dataset = (dir / "render" / "rendered_clouds.bin").string();
  fc.epochs = 3;
  fc.pairs_per_epoch = 64;
  fc.batch_pairs = 8;
  fc.eval_pairs = 48;
  fc.threads = 2;
  MemoryContext ft_ctx(dir / "finetune");
  run_encoder_finetune(fc, ft_ctx);
  const double before = ft_ctx.summary_json["pearson_before"].get<double>();
  const double after = ft_ctx.summary_json["pearson_after"].get<double>();
  std::printf("held-out rendered pairs: pearson before %.3f after %.3f\n", before, after);
  EXPECT_TRUE(std::isfinite(before));
  EXPECT_TRUE(std::isfinite(after));
  EXPECT_GT(after, before) << "fine-tuning on rendered pairs should help on held-out pairs";
  EXPECT_EQ(ft_ctx.summary_json["steps"].get<int>(), 24);
  const json meta = learn::read_checkpoint_meta(dir / "finetune" / "encoder.pt");
  EXPECT_EQ(meta["format"], "reorient.encoder/1");
  EXPECT_TRUE(meta.contains("encoder"));
  fs::remove_all(dir);
}

TEST(RenderJobs, DatasetRenderWithTheSimulatedHandKeepsOnlyObjectPoints) {
  const fs::path dir = temp_dir("hand");
  DatasetRenderConfig dc;
  dc.objects = {"rubiks_cube", "tuna_can"};
  dc.samples_per_object = 4;
  dc.batch_envs = 4;
  dc.occluders.kind = OccluderKind::kHand;
  dc.observation.num_points = 256;
  dc.viewer.width = 160;
  dc.viewer.height = 120;
  MemoryContext ctx(dir);
  try {
    run_dataset_render(dc, ctx);
  } catch (const render::EglError& e) {
    GTEST_SKIP() << "no EGL display: " << e.what();
  }
  EXPECT_EQ(ctx.summary_json["occluders"], "hand");
  const RenderedDataset data = read_rendered_dataset(dir / "rendered_clouds.bin");
  ASSERT_EQ(data.samples.size(), 8u);
  const Eigen::Vector3f target(0, 0, 0.5f);  // the rig target, where the hand's p_ref is put
  std::set<std::pair<float, float>> positions;
  for (const auto& s : data.samples) {
    // The object rests in the palm, around p_ref (the spawn point is 4 cm above it).
    EXPECT_LT((s.position - target).norm(), 0.08f) << s.position.transpose();
    positions.insert({s.position.x(), s.position.y()});
    EXPECT_GT(s.visible, 30u);
    // Every rendered point is the object's (within its bounding sphere plus the jitter clip),
    // none the hand's although the fingers are in the views.
    const float radius = s.object == 0 ? 0.05f : 0.06f;
    for (std::size_t i = 0; i < s.visible; ++i)
      EXPECT_LT((s.cloud.xyz(i) - s.position).norm(), radius + 0.009f)
          << "sample object " << s.object;
  }
  EXPECT_GT(positions.size(), 4u) << "the object should settle at different places";
  fs::remove_all(dir);
}

TEST(RenderJobs, KindsAreRegisteredWithValidatedConfigs) {
  const JobRegistry& r = builtin_registry();
  ASSERT_NE(r.find("dataset.render"), nullptr);
  ASSERT_NE(r.find("encoder.finetune"), nullptr);
  EXPECT_THROW(r.validate(json{{"kind", "encoder.finetune"}, {"config", json::object()}}),
               ConfigError);
  EXPECT_THROW(r.validate(json{{"kind", "dataset.render"},
                               {"config", {{"rig", {{"fov_y_deg", 200}}}}}}),
               ConfigError);
}

}  // namespace
}  // namespace reorient
