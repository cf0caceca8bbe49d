#include "engine/nn/encoder.h"

#include <gtest/gtest.h>

#include <string>

#include "engine/nn/metric_loss.h"

namespace reorient::nn {
namespace {

const std::string kPath = "config.encoder";

// Runs f, which must throw ConfigError, and returns the error's field path.
template <class F>
std::string error_field(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<no ConfigError>";
}

torch::Tensor random_clouds(int64_t b, int64_t n) {
  return torch::cat({torch::randn({b, n, 3}) * 0.1 + 0.5, torch::rand({b, n, 3})}, 2);
}

TEST(EncoderConfig, PresetsValidateAndRoundTripThroughJson) {
  ASSERT_EQ(enum_name_list<Preset>(), (std::vector<std::string>{"paper", "small"}));
  for (const auto& name : enum_name_list<Preset>()) {
    const EncoderConfig c = encoder_preset(name);
    EXPECT_NO_THROW(c.validate(kPath)) << name;
    const json j = config::to_json(c);
    EXPECT_EQ(config::to_json(config::parse<EncoderConfig>(j, kPath)), j) << name;
  }
  // The defaults are the paper's configuration.
  EXPECT_EQ(config::to_json(EncoderConfig{}), config::to_json(encoder_preset("paper")));
  EXPECT_EQ(config::to_json(encoder_preset(Preset::kSmall)),
            config::to_json(encoder_preset("small")));
}

TEST(EncoderConfig, PaperPresetIsTheAppendixArchitecture) {
  const EncoderConfig c = encoder_preset("paper");
  EXPECT_EQ(c.num_points, 1024);
  EXPECT_EQ(c.in_channels, 6);
  ASSERT_EQ(c.stages.size(), 4u);
  const double radii[] = {0.15, 0.35, 0.50, 1.0};
  const std::vector<std::vector<int>> mlps = {
      {6, 64, 64}, {67, 128, 128}, {131, 192, 512}, {515, 512, 512}};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(c.stages[i].ratio, 0.5);
    EXPECT_EQ(c.stages[i].radius, radii[i]);
    EXPECT_EQ(c.stages[i].max_neighbours, 64);
    EXPECT_EQ(c.stages[i].mlp, mlps[i]);
  }
  EXPECT_EQ(c.pooling, Pooling::kMean);
  EXPECT_EQ(c.head, (std::vector<int>{256, 128}));
  EXPECT_EQ(c.embedding_dim, 128);
  EXPECT_EQ(encoder_macs(c), 3721035776LL);
  EXPECT_EQ(encoder_macs(encoder_preset("small")), 59572224LL);
}

TEST(EncoderConfig, UnknownPresetListsTheValidNames) {
  try {
    encoder_preset("huge", "config.preset");
    FAIL() << "no error for an unknown preset";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "config.preset");
    EXPECT_NE(e.reason().find("paper, small"), std::string::npos) << e.what();
  }
}

TEST(EncoderConfig, InconsistentConfigsNameTheField) {
  auto broken = [](auto edit) {
    EncoderConfig c = encoder_preset("paper");
    edit(c);
    return error_field([&] { c.validate(kPath); });
  };
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[2].mlp[0] = 130; }),
            "config.encoder.stages[2].mlp[0]");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[0].mlp[0] = 3; }),
            "config.encoder.stages[0].mlp[0]");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.in_channels = 3; }), "config.encoder.stages[0].mlp[0]");
  // Widening stage 2's output breaks stage 3's input, not stage 2.
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[1].mlp.back() = 100; }),
            "config.encoder.stages[2].mlp[0]");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[1].mlp = {67}; }),
            "config.encoder.stages[1].mlp");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[3].mlp[1] = 0; }),
            "config.encoder.stages[3].mlp[1]");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[1].ratio = 0; }),
            "config.encoder.stages[1].ratio");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[1].ratio = 1.5; }),
            "config.encoder.stages[1].ratio");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[3].radius = -1; }),
            "config.encoder.stages[3].radius");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages[0].max_neighbours = 0; }),
            "config.encoder.stages[0].max_neighbours");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.stages.clear(); }), "config.encoder.stages");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.embedding_dim = 64; }), "config.encoder.head[1]");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.pooling = static_cast<Pooling>(7); }), "config.encoder.pooling");
  EXPECT_EQ(broken([](EncoderConfig& c) { c.num_points = 0; }), "config.encoder.num_points");
  // The module validates before building.
  EncoderConfig c = encoder_preset("small");
  c.stages[2].mlp[0] = 34;
  EXPECT_EQ(error_field([&] { PointNet2Encoder e(c); }), "config.encoder.stages[2].mlp[0]");
}

TEST(EncoderConfig, JsonErrorsNameTheField) {
  json j = config::to_json(encoder_preset("paper"));
  j["stages"][2]["mlp"][0] = 130;
  EXPECT_EQ(error_field([&] { config::parse<EncoderConfig>(j, kPath); }),
            "config.encoder.stages[2].mlp[0]");
  json k = config::to_json(encoder_preset("paper"));
  k["stages"][1]["radius"] = 0;
  EXPECT_EQ(error_field([&] { config::parse<EncoderConfig>(k, kPath); }),
            "config.encoder.stages[1].radius");
  json u = config::to_json(encoder_preset("paper"));
  u["stages"][0]["neighbours"] = 8;
  EXPECT_EQ(error_field([&] { config::parse<EncoderConfig>(u, kPath); }),
            "config.encoder.stages[0].neighbours");
}

TEST(StageCentres, RoundsAndClamps) {
  EXPECT_EQ(stage_centres(0.5, 1024), 512);
  EXPECT_EQ(stage_centres(0.5, 1), 1);
  EXPECT_EQ(stage_centres(1.0, 7), 7);
  EXPECT_EQ(stage_centres(0.3, 10), 3);
  EXPECT_EQ(stage_centres(0.001, 10), 1);
}

TEST(NormaliseClouds, CentresScalesAndKeepsColour) {
  torch::manual_seed(1);
  const torch::Tensor points = random_clouds(3, 50);
  const NormalisedClouds n = normalise_clouds(points);
  EXPECT_TRUE(torch::allclose(n.centroid, points.slice(2, 0, 3).mean(1)));
  const torch::Tensor xyz = n.points.slice(2, 0, 3);
  EXPECT_TRUE(torch::allclose(xyz.mean(1), torch::zeros({3, 3}), 0, 1e-6));
  EXPECT_TRUE(torch::allclose(std::get<0>(xyz.norm(2, 2).max(1)), torch::ones({3})));
  EXPECT_TRUE(torch::equal(n.points.slice(2, 3), points.slice(2, 3)));
  // A degenerate cloud (all points equal) is centred, not divided by zero.
  const NormalisedClouds d = normalise_clouds(torch::ones({1, 5, 6}));
  EXPECT_TRUE(torch::equal(d.points.slice(2, 0, 3), torch::zeros({1, 5, 3})));
  EXPECT_TRUE(torch::equal(d.centroid, torch::ones({1, 3})));
}

TEST(PointNet2Encoder, PaperPresetShape) {
  torch::manual_seed(2);
  PointNet2Encoder encoder(encoder_preset("paper"));
  encoder->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor z = encoder->forward(random_clouds(2, 1024));
  EXPECT_EQ(z.sizes(), (std::vector<int64_t>{2, 128}));
  EXPECT_TRUE(torch::isfinite(z).all().item<bool>());
  EXPECT_THROW(encoder->forward(random_clouds(2, 1000)), c10::Error);
  EXPECT_THROW(encoder->forward(torch::rand({2, 1024, 3})), c10::Error);
}

TEST(PointNet2Encoder, SmallPresetIsDeterministicAndScaleInvariant) {
  torch::manual_seed(3);
  PointNet2Encoder encoder(encoder_preset("small"));
  const torch::Tensor points = random_clouds(3, 512);
  const torch::Tensor z_train = encoder->forward(points);
  EXPECT_EQ(z_train.sizes(), (std::vector<int64_t>{3, 128}));
  EXPECT_TRUE(torch::equal(encoder->forward(points), z_train));
  encoder->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor z = encoder->forward(points);
  EXPECT_TRUE(torch::equal(encoder->forward(points), z));
  // Scaling xyz by 2 is exact in floating point, so the normalised input -- and the
  // embedding -- are bit-identical; translation is absorbed the same way up to rounding.
  torch::Tensor scaled = points.clone();
  scaled.slice(2, 0, 3).mul_(2);
  EXPECT_TRUE(torch::equal(encoder->forward(scaled), z));
  // The colour channels reach the embedding.
  torch::Tensor recoloured = points.clone();
  recoloured.slice(2, 3).uniform_();
  EXPECT_FALSE(torch::allclose(encoder->forward(recoloured), z));
  // Without the internal normalisation the scale matters.
  EncoderConfig raw = encoder_preset("small");
  raw.normalise = false;
  torch::manual_seed(3);
  PointNet2Encoder unnormalised(raw);
  unnormalised->eval();
  EXPECT_FALSE(torch::allclose(unnormalised->forward(scaled), unnormalised->forward(points)));
}

TEST(PointNet2Encoder, MaxPoolingAndNoBatchNormBuild) {
  torch::manual_seed(4);
  EncoderConfig c = encoder_preset("small");
  c.pooling = Pooling::kMax;
  c.batch_norm = false;
  PointNet2Encoder encoder(c);
  const torch::Tensor z = encoder->forward(random_clouds(2, 512));
  EXPECT_EQ(z.sizes(), (std::vector<int64_t>{2, 128}));
  EXPECT_TRUE(torch::isfinite(z).all().item<bool>());
}

TEST(PointNet2Encoder, SiameseStepsReduceTheMetricLoss) {
  torch::manual_seed(5);
  // A two-stage miniature of the architecture keeps the optimiser steps within a few seconds.
  EncoderConfig c = encoder_preset("small");
  c.num_points = 128;
  c.stages = {{0.5, 0.3, 16, {6, 16, 16}}, {0.5, 0.6, 16, {19, 32, 64}}};
  c.head = {64, 32};
  c.embedding_dim = 32;
  PointNet2Encoder encoder(c);
  // Four clouds and a rotated copy of each by known angles about z (quaternion (cos, 0, 0, sin)).
  const int64_t b = 4;
  const torch::Tensor clouds = random_clouds(b, 128);
  const torch::Tensor angles = torch::tensor({0.3f, 1.0f, 2.0f, 3.0f});
  torch::Tensor rotated = clouds.clone();
  for (int64_t i = 0; i < b; ++i) {
    const float c = std::cos(angles[i].item<float>()), s = std::sin(angles[i].item<float>());
    const torch::Tensor rot = torch::tensor({c, -s, 0.f, s, c, 0.f, 0.f, 0.f, 1.f}).view({3, 3});
    rotated[i].slice(1, 0, 3) = clouds[i].slice(1, 0, 3).matmul(rot.t());
  }
  const torch::Tensor q1 = torch::tensor({1.f, 0.f, 0.f, 0.f}).repeat({b, 1});
  const torch::Tensor q2 = torch::stack(
      {torch::cos(angles / 2), torch::zeros({b}), torch::zeros({b}), torch::sin(angles / 2)}, 1);
  const torch::Tensor target = geodesic_angle(q1, q2);
  ASSERT_TRUE(torch::allclose(target, angles, 1e-5, 1e-6));
  torch::optim::Adam adam(encoder->parameters(), torch::optim::AdamOptions(3e-3));
  const torch::Tensor both = torch::cat({clouds, rotated});  // one batch: shared BN statistics
  float first = 0, last = 0;
  for (int step = 0; step < 20; ++step) {
    const torch::Tensor z = encoder->forward(both);
    const torch::Tensor loss = metric_loss(z.slice(0, 0, b), z.slice(0, b), target);
    adam.zero_grad();
    loss.backward();
    if (step == 0) {
      first = loss.item<float>();
      for (const auto& p : encoder->named_parameters()) {
        ASSERT_TRUE(p.value().grad().defined()) << p.key();
        EXPECT_TRUE(torch::isfinite(p.value().grad()).all().item<bool>()) << p.key();
      }
    }
    last = loss.item<float>();
    adam.step();
  }
  EXPECT_LT(last, 0.1f * first) << "first " << first << " last " << last;
}

}  // namespace
}  // namespace reorient::nn
