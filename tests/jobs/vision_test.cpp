#include "engine/scene/vision_observer.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numeric>

#include "engine/assets/objects.h"
#include "engine/assets/shadow_hand.h"
#include "engine/jobs/estimator_vec_env.h"
#include "engine/jobs/registry.h"
#include "engine/sim/observations.h"
#include "engine/learn/checkpoint.h"
#include "engine/learn/frozen_encoder_input.h"
#include "engine/render/egl_context.h"
#include "engine/scene/in_hand_pairs.h"
#include "engine/scene/point_sensor.h"
#include "engine/sim/env_pool.h"
#include "tests/memory_context.h"

namespace reorient {
namespace {

namespace fs = std::filesystem;

/// In-hand states: a pool of `envs` envs (uniformly random object orientations) after `steps`
/// policy steps of random actions. Envs that dropped the object are reset by the pool, so every
/// state has the object on or over the palm.
std::unique_ptr<EnvPool> in_hand_pool(int envs, int steps, std::uint64_t seed) {
  EnvPoolConfig c;
  c.num_envs = envs;
  c.actor_layout = ActorLayout::kProprio;
  c.task.object_reset_rotation = ResetRotation::kUniform;
  c.seed = static_cast<std::int64_t>(seed);
  auto pool = std::make_unique<EnvPool>(c);
  pool->reset();
  torch::manual_seed(static_cast<std::uint64_t>(seed));
  for (int s = 0; s < steps; ++s) pool->step(torch::rand({envs, 20}) * 1.2 - 0.6);
  return pool;
}

std::vector<const EnvData*> envs_of(EnvPool& pool) {
  std::vector<const EnvData*> out;
  for (int i = 0; i < pool.num_envs(); ++i) out.push_back(&pool.env(i));
  return out;
}

VisionConfig config(SensorKind sensor, int points = 256) {
  VisionConfig v;
  v.sensor = sensor;
  v.num_points = points;
  return v;
}

/// Mean distance from each point of a to its nearest point of b (brute force).
double mean_nearest(const PointCloud& a, const PointCloud& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    float best = 1e9f;
    for (std::size_t j = 0; j < b.size(); ++j)
      best = std::min(best, (a.xyz(i) - b.xyz(j)).squaredNorm());
    s += std::sqrt(best);
  }
  return a.size() ? s / a.size() : 0.0;
}

/// A small encoder that is quick to run on 128 points.
nn::EncoderConfig tiny_arch() {
  nn::EncoderConfig arch;
  arch.num_points = 128;
  arch.stages = {{0.5, 0.3, 16, {6, 16, 32}}, {0.25, 0.8, 16, {35, 64, 64}}};
  arch.head = {64, 32};
  arch.embedding_dim = 32;
  return arch;
}

bool egl_available() {
  try {
    render::EglContext::create();
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

TEST(PointSensor, OrientedSamplesCoverTheSurfaceWithOutwardNormals) {
  const Mesh& cube = library_object("rubiks_cube").mesh;
  Rng rng(1);
  const SurfaceSamples s = sample_oriented_surface(cube, 0.002, rng);
  EXPECT_NEAR(static_cast<double>(s.size()), surface_area(cube) / (0.002 * 0.002), 2.0);
  const Eigen::Vector3f c = solid_centroid(cube).cast<float>();
  ASSERT_EQ(s.begin.size(), s.faces() + 1);
  EXPECT_EQ(s.begin.back(), s.size());
  for (std::size_t f = 0; f < s.faces(); ++f) {
    EXPECT_GT(s.normal[f].dot(s.anchor[f] - c), 0.f) << "face " << f;  // convex: outward
    for (std::uint32_t i = s.begin[f]; i < s.begin[f + 1]; ++i)
      EXPECT_NEAR(s.normal[f].dot(s.position[i] - s.anchor[f]), 0.f, 1e-5f);  // on its face
  }
  for (std::size_t i = 0; i < s.size(); ++i)
    EXPECT_LE((s.position[i] - s.centre).norm(), s.radius + 1e-5f);
  EXPECT_THROW(sample_oriented_surface(cube, 0.0, rng), std::invalid_argument);
}

// Culling the hand by clusters of its samples only skips samples that cannot land in the
// object's rectangle in front of it: the clouds are the same, point for point, as with each link
// projected whole. And the per-cell hand buffer is consistent with itself at cell 1.
TEST(PointSensor, ClusterCullingLeavesEveryPixelAsItWas) {
  auto pool = in_hand_pool(24, 30, 11);
  const ReorientTask& task = pool->task();
  const VisionConfig vc = config(SensorKind::kPoints);
  const std::vector<render::Camera> cams = render::make_rig(vc.rig);
  const Eigen::Vector3d target(vc.rig.target[0], vc.rig.target[1], vc.rig.target[2]);
  const Eigen::Isometry3f shift(Eigen::Translation3f((target - task.p_ref()).cast<float>()));
  const Mesh& object = library_object(task.config().object).mesh;
  const std::vector<Mesh> links = hand_link_meshes(task.hand());
  for (int cell : {1, 2}) {
    PointSensor::Options whole, clustered;
    whole.hand_cell = clustered.hand_cell = cell;
    whole.cluster_samples = 0;
    clustered.cluster_samples = 64;
    const PointSensor a(cams, object, links, whole, 5), b(cams, object, links, clustered, 5);
    EXPECT_EQ(a.hand_samples(), b.hand_samples());
    PointSensor::Workspace ws;
    std::size_t points = 0;
    for (int e = 0; e < pool->num_envs(); ++e) {
      const EnvData::Poses p = pool->env(e).poses();
      std::vector<Eigen::Isometry3f> lp;
      for (const auto& l : p.links) lp.push_back(shift * l.cast<float>());
      const Eigen::Isometry3f op = shift * p.object.cast<float>();
      const float scale = static_cast<float>(pool->env(e).object_scale());
      PointCloud ca, cb;
      a.sense(op, scale, lp, &ws, &ca);
      b.sense(op, scale, lp, &ws, &cb);
      ASSERT_EQ(ca.size(), cb.size()) << "env " << e << ", cell " << cell;
      for (std::size_t i = 0; i < ca.size(); ++i) ASSERT_EQ(ca.xyz(i), cb.xyz(i));
      points += ca.size();
    }
    EXPECT_GT(points, 24u * 200u);  // the object is in view
  }
  PointSensor::Options bad;
  bad.hand_cell = 0;
  EXPECT_THROW(PointSensor(cams, object, links, bad, 5), std::invalid_argument);
  SurfaceSamples s;
  EXPECT_THROW(cluster_faces(&s, 0), std::invalid_argument);
}

// The two back-ends on the same in-hand states: the fused clouds must be the same surface
// (symmetric Chamfer distance), of about the same size, and embed to about the same point.
TEST(VisionObserver, PointsSensorMatchesTheRendererOnInHandStates) {
  if (!egl_available()) GTEST_SKIP() << "no EGL on this machine";
  auto pool = in_hand_pool(48, 30, 7);
  const auto envs = envs_of(*pool);
  VisionObserver points(pool->task(), pool->num_envs(), config(SensorKind::kPoints), 1);
  VisionObserver render(pool->task(), pool->num_envs(), config(SensorKind::kRender), 1);
  const auto a = points.fused(envs);
  const auto b = render.fused(envs);
  std::vector<double> chamfer_mm, ratio;
  for (std::size_t e = 0; e < envs.size(); ++e) {
    if (b[e].size() < 50) continue;  // the object barely visible (fallen behind the hand)
    chamfer_mm.push_back(500.0 * (mean_nearest(a[e], b[e]) + mean_nearest(b[e], a[e])));
    ratio.push_back(static_cast<double>(a[e].size()) / b[e].size());
  }
  ASSERT_GE(chamfer_mm.size(), 40u);
  std::sort(chamfer_mm.begin(), chamfer_mm.end());
  std::sort(ratio.begin(), ratio.end());
  const double mean = std::accumulate(chamfer_mm.begin(), chamfer_mm.end(), 0.0) / chamfer_mm.size();
  const double p95 = chamfer_mm[static_cast<std::size_t>(0.95 * (chamfer_mm.size() - 1))];
  const double ratio_median = ratio[ratio.size() / 2];
  std::printf("sensor equivalence over %zu states: Chamfer mean %.3f mm, p95 %.3f mm; "
              "visible-count ratio points/render median %.3f, range [%.3f, %.3f]\n",
              chamfer_mm.size(), mean, p95, ratio_median, ratio.front(), ratio.back());
  // Both sample the surface about once per pixel (2.3 mm at 0.4 m): a Chamfer distance of about
  // half a pixel is the sampling itself, not a difference of surfaces.
  EXPECT_LT(mean, 1.5);
  EXPECT_LT(p95, 2.0);
  EXPECT_GT(ratio_median, 0.9);
  EXPECT_LT(ratio_median, 1.1);

  // Under the shipped small encoder (when present): the two observations of one state are much
  // closer in latent space than two states are.
  const fs::path enc_path = fs::path(REORIENT_SOURCE_DIR) / "models/encoder_small/encoder.pt";
  if (!fs::exists(enc_path)) return;
  nn::PointNet2Encoder enc = learn::load_encoder(enc_path);
  enc->eval();
  VisionObserver pts(pool->task(), pool->num_envs(), config(SensorKind::kPoints, enc->config().num_points), 2);
  VisionObserver ren(pool->task(), pool->num_envs(), config(SensorKind::kRender, enc->config().num_points), 2);
  VisionObserver pts2(pool->task(), pool->num_envs(), config(SensorKind::kPoints, enc->config().num_points), 3);
  torch::NoGradGuard no_grad;
  const torch::Tensor za = enc->forward(pts.observe(envs).current);
  const torch::Tensor zb = enc->forward(ren.observe(envs).current);
  const torch::Tensor zc = enc->forward(pts2.observe(envs).current);
  const double same = (za - zb).norm(2, 1).mean().item<double>();
  // The floor: two observations of one state by one sensor differ by their resampling/jitter.
  const double noise = (za - zc).norm(2, 1).mean().item<double>();
  const double other = (za - zb.roll(1, 0)).norm(2, 1).mean().item<double>();
  std::printf("embedding distance, same state: points vs render %.3f, points vs points (other "
              "resampling) %.3f; another state %.3f\n", same, noise, other);
  EXPECT_LT(same, 0.5 * other);
  EXPECT_LT(same, 1.5 * noise);
}

TEST(VisionObserver, GoalCloudIsDrawnOncePerGoalAndAgainWhenItChanges) {
  auto pool = in_hand_pool(3, 2, 3);
  const auto envs = envs_of(*pool);
  VisionObserver obs(pool->task(), 3, config(SensorKind::kPoints, 128), 5);
  const VisionBatch a = obs.observe(envs);
  const VisionBatch b = obs.observe(envs);
  EXPECT_EQ(obs.timers().goals_drawn, 3);
  EXPECT_TRUE(torch::equal(a.goal, b.goal));
  EXPECT_TRUE(torch::equal(a.goal_version, b.goal_version));
  EXPECT_FALSE(torch::equal(a.current, b.current));  // resampled and jittered every step
  pool->env(1).set_goal(so3::exp(Eigen::Vector3d(0, 0, 0.3)) * pool->env(1).goal());
  const VisionBatch c = obs.observe(envs);
  EXPECT_EQ(obs.timers().goals_drawn, 4);
  const auto va = a.goal_version.accessor<std::int64_t, 1>();
  const auto vc = c.goal_version.accessor<std::int64_t, 1>();
  EXPECT_EQ(vc[0], va[0]);
  EXPECT_NE(vc[1], va[1]);
  EXPECT_EQ(vc[2], va[2]);
  EXPECT_TRUE(torch::equal(c.goal[0], a.goal[0]));
  EXPECT_FALSE(torch::equal(c.goal[1], a.goal[1]));
  // The goal cloud is the canonical mesh at the goal orientation, centred on the rig target.
  const auto gc = c.goal_centroid.accessor<float, 2>();
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(gc[1][k], obs.config().rig.target[k], 0.01) << k;
  // Shapes and the mask.
  EXPECT_EQ(c.current.sizes(), (std::vector<std::int64_t>{3, 128, 6}));
  EXPECT_EQ(c.current_mask.sizes(), (std::vector<std::int64_t>{3, 128}));
  const auto vis = c.visible.accessor<std::int32_t, 1>();
  for (int e = 0; e < 3; ++e)
    EXPECT_EQ(c.current_mask[e].sum().item<std::int64_t>(), std::min<std::int64_t>(vis[e], 128));
}

TEST(VisionObserver, BatchesAreTheSameAtAnyThreadCount) {
  auto run = [](int threads) {
    at::set_num_threads(threads);
    auto pool = in_hand_pool(6, 10, 11);
    VisionObserver obs(pool->task(), 6, config(SensorKind::kPoints, 128), 9);
    obs.observe(envs_of(*pool));
    return obs.observe(envs_of(*pool));
  };
  const VisionBatch one = run(1);
  const VisionBatch two = run(2);
  at::set_num_threads(2);
  EXPECT_TRUE(torch::equal(one.current, two.current));
  EXPECT_TRUE(torch::equal(one.current_mask, two.current_mask));
  EXPECT_TRUE(torch::equal(one.goal, two.goal));
  EXPECT_TRUE(torch::equal(one.current_centroid, two.current_centroid));
}

TEST(InHandPairs, StatesInTheHandWithGoalsAtTheirDrawnAngles) {
  InHandPairsConfig c;
  c.states = 12;
  c.settle_steps = 10;
  const InHandPairs p = sample_in_hand_pairs("rubiks_cube", c, config(SensorKind::kPoints, 128));
  const std::int64_t B = p.current.size(0);
  EXPECT_EQ(B + p.dropped, 12);
  ASSERT_GE(B, 6);
  for (const torch::Tensor* t : {&p.current, &p.current2, &p.goal, &p.goal_same})
    EXPECT_EQ(t->sizes(), (std::vector<std::int64_t>{B, 128, 6}));
  EXPECT_FALSE(torch::equal(p.current, p.current2));  // two observations, two resamplings
  const auto a = p.angle.accessor<double, 1>();
  for (std::int64_t i = 0; i < B; ++i) {
    EXPECT_GE(a[i], 0.0);
    EXPECT_LE(a[i], 3.1416);
  }
  // Every state kept has the object in view.
  const auto vis = p.visible.accessor<std::int32_t, 1>();
  for (std::int64_t i = 0; i < B; ++i) EXPECT_GT(vis[i], 30) << "state " << i;
  // Deterministic for the seed.
  const InHandPairs q = sample_in_hand_pairs("rubiks_cube", c, config(SensorKind::kPoints, 128));
  EXPECT_TRUE(torch::equal(p.current, q.current));
  EXPECT_TRUE(torch::equal(p.angle, q.angle));
}

// encoder.eval with in-hand pairs: the small-angle figures per object in the summary, the
// metrics and in_hand.json.
TEST(InHandPairs, EncoderEvalReportsTheSmallAngleResolution) {
  const fs::path dir = fs::temp_directory_path() / "reorient_in_hand_eval";
  fs::create_directories(dir);
  const nn::EncoderConfig arch = tiny_arch();
  torch::manual_seed(0);
  nn::PointNet2Encoder model(arch);
  learn::save_checkpoint(dir / "encoder.pt", *model, nullptr,
                         json{{"format", "reorient.encoder/1"}, {"encoder", config::to_json(arch)}});
  const auto& r = builtin_registry();
  const JobSpec spec = r.validate(
      {{"kind", "encoder.eval"},
       {"config", {{"checkpoint", (dir / "encoder.pt").string()},
                   {"objects", {"rubiks_cube"}},
                   {"pairs_per_object", 8},
                   {"occlusion_levels", {0.0}},
                   {"threads", 2},
                   {"in_hand", {{"states", 16}, {"settle_steps", 10}}}}}});
  test::MemoryContext ctx(dir / "run");
  r.find("encoder.eval")->run(spec.config, ctx);
  const json& ih = ctx.summary_json["in_hand"]["rubiks_cube"];
  EXPECT_EQ(ih["pairs"].get<int>() + ih["dropped_states"].get<int>(), 16);
  for (const char* k : {"pearson", "spearman", "self_noise", "zero_angle_gap", "mae_rad"})
    EXPECT_TRUE(ih[k].is_number()) << k << ": " << ih.dump();
  EXPECT_EQ(ih["sensor"], "points");
  EXPECT_TRUE(ctx.has_metric("in_hand_rubiks_cube_self_noise"));
  EXPECT_TRUE(fs::exists(ctx.artifacts_dir() / "in_hand.json"));
}

// encoder.finetune on in-hand pairs: trains on them (with mesh pairs mixed in), reports the
// held-out in-hand figures before and after, and writes an encoder that lists its objects.
TEST(InHandPairs, FinetuneOnInHandPairsReportsBeforeAndAfter) {
  const fs::path dir = fs::temp_directory_path() / "reorient_in_hand_finetune";
  fs::create_directories(dir);
  const nn::EncoderConfig arch = tiny_arch();
  torch::manual_seed(0);
  nn::PointNet2Encoder model(arch);
  learn::save_checkpoint(dir / "encoder.pt", *model, nullptr,
                         json{{"format", "reorient.encoder/1"},
                              {"encoder", config::to_json(arch)},
                              {"objects", {"pear"}}});
  const auto& r = builtin_registry();
  // The rendered source still needs its dataset.
  try {
    r.validate({{"kind", "encoder.finetune"}, {"config", {{"checkpoint", "x.pt"}}}});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.dataset");
  }
  const JobSpec spec = r.validate(
      {{"kind", "encoder.finetune"},
       {"config", {{"checkpoint", (dir / "encoder.pt").string()},
                   {"source", "in_hand"},
                   {"epochs", 2},
                   {"threads", 2},
                   {"in_hand", {{"states", 12}, {"settle_steps", 10}, {"eval_states", 12},
                                {"in_hand_per_batch", 6}, {"mesh_per_batch", 4}}}}}});
  test::MemoryContext ctx(dir / "run");
  r.find("encoder.finetune")->run(spec.config, ctx);
  EXPECT_EQ(ctx.summary_json["source"], "in_hand");
  EXPECT_EQ(ctx.summary_json["steps"], 2 * (2 * 12 / 6));
  for (const char* k : {"in_hand_before", "in_hand_after"})
    EXPECT_TRUE(ctx.summary_json[k]["rubiks_cube"]["pearson"].is_number()) << k;
  EXPECT_EQ(ctx.series("heldout_rubiks_cube_auc").size(), 2u);
  const json meta = learn::read_checkpoint_meta(ctx.artifacts_dir() / "encoder.pt");
  EXPECT_EQ(meta["objects"], json({"pear", "rubiks_cube"}));
  EXPECT_EQ(meta["finetuned_from"], (dir / "encoder.pt").string());
  // The weights moved.
  const nn::PointNet2Encoder tuned = learn::load_encoder(ctx.artifacts_dir() / "encoder.pt");
  EXPECT_NE(learn::encoder_fingerprint(tuned), learn::encoder_fingerprint(model));
}

TEST(VisionObserver, RejectsAnUnresolvedPointCount) {
  auto pool = in_hand_pool(1, 0, 1);
  try {
    VisionObserver obs(pool->task(), 1, config(SensorKind::kPoints, 0), 1);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.vision.num_points");
  }
}

TEST(EstimatorVecEnv, SubstitutionChangesExactlyTheTeachersPoseFields) {
  EnvPoolConfig c;
  c.num_envs = 3;
  c.actor_layout = ActorLayout::kTeacher;
  c.seed = 4;
  VisionConfig v = config(SensorKind::kPoints, 1024);
  SimVecEnv truth(c);
  EstimatorVecEnv est(c, v, perception::PoseEstimatorConfig{}, /*substitute=*/true);
  EstimatorVecEnv side(c, v, perception::PoseEstimatorConfig{}, /*substitute=*/false);
  learn::VecStep a = truth.reset(), b = est.reset(), s = side.reset();
  const ObsLayout& t = teacher_layout();
  std::vector<bool> pose_col(std::size_t(t.size()), false);
  for (ObsPart p : {ObsPart::kObjectPos, ObsPart::kObjectQuat, ObsPart::kRelPos, ObsPart::kRelQuat})
    for (int i = 0; i < obs_part_size(p); ++i) pose_col[std::size_t(t.offset(p) + i)] = true;
  torch::manual_seed(2);
  for (int step = 0; step < 4; ++step) {
    // Every column but the pose fields is the simulator's; the critic is untouched; without
    // substitution the actor is the simulator's too.
    EXPECT_TRUE(torch::equal(a.critic_obs, b.critic_obs));
    EXPECT_TRUE(torch::equal(a.actor_obs, s.actor_obs));
    const torch::Tensor diff = (a.actor_obs - b.actor_obs).abs();
    for (int col = 0; col < t.size(); ++col) {
      const double d = diff.select(1, col).max().item<double>();
      if (!pose_col[std::size_t(col)]) EXPECT_EQ(d, 0.0) << "column " << col;
      else EXPECT_LT(d, 0.05) << "column " << col;  // a good estimate, not the truth itself
    }
    EXPECT_GT(diff.sum().item<double>(), 0.0);
    const torch::Tensor actions = torch::rand({3, 20}) * 0.4 - 0.2;
    a = truth.step(actions), b = est.step(actions), s = side.step(actions);
  }
  ASSERT_EQ(est.records().size(), std::size_t(3 * 5));
  for (const EstimateRecord& r : est.records()) {
    EXPECT_TRUE(r.substituted);
    EXPECT_LT(r.rot_err, 0.1);
  }
  // The truth written through the same function gives back the simulator's fields.
  torch::Tensor row = a.actor_obs[0].clone();
  write_object_pose_fields(truth.pool().task(), truth.pool().env(0).goal(),
                           truth.pool().env(0).poses().object, row.data_ptr<float>());
  EXPECT_TRUE(torch::allclose(row, a.actor_obs[0], 0, 1e-6));
}

TEST(EstimatorVecEnv, RefusesTheProprioLayout) {
  EnvPoolConfig c;
  c.num_envs = 1;
  c.actor_layout = ActorLayout::kProprio;
  EXPECT_THROW(EstimatorVecEnv(c, config(SensorKind::kPoints, 256),
                               perception::PoseEstimatorConfig{}, true),
               ConfigError);
}

}  // namespace
}  // namespace reorient
