#include "engine/nn/encoder.h"

#include <cmath>

#include "engine/nn/batch_norm_relu.h"
#include "engine/nn/metric_loss.h"
#include "engine/nn/pointnet2_ops.h"
#include "engine/nn/shared_linear.h"

namespace reorient::nn {
namespace {

std::string index_path(const std::string& path, const char* field, std::size_t i) {
  return path + "." + field + "[" + std::to_string(i) + "]";
}

void validate_stage(const SetAbstractionConfig& s, const std::string& path, int expected_input,
                    const std::string& input_reason) {
  if (!(s.ratio > 0 && s.ratio <= 1))
    throw ConfigError(path + ".ratio", "must be in (0, 1], got " + std::to_string(s.ratio));
  if (!(std::isfinite(s.radius) && s.radius > 0))
    throw ConfigError(path + ".radius", "must be > 0, got " + std::to_string(s.radius));
  if (s.max_neighbours < 1)
    throw ConfigError(path + ".max_neighbours",
                      "must be >= 1, got " + std::to_string(s.max_neighbours));
  if (s.mlp.size() < 2)
    throw ConfigError(path + ".mlp", "needs the input width and at least one layer width, got " +
                                         std::to_string(s.mlp.size()) + " elements");
  for (std::size_t j = 0; j < s.mlp.size(); ++j)
    if (s.mlp[j] <= 0)
      throw ConfigError(index_path(path, "mlp", j), "must be > 0, got " + std::to_string(s.mlp[j]));
  if (s.mlp[0] != expected_input)
    throw ConfigError(index_path(path, "mlp", 0), "input width must be " + input_reason + " = " +
                                                      std::to_string(expected_input) + ", got " +
                                                      std::to_string(s.mlp[0]));
}

}  // namespace

void EncoderConfig::validate(const std::string& path) const {
  if (num_points < 1)
    throw ConfigError(path + ".num_points", "must be >= 1, got " + std::to_string(num_points));
  if (in_channels < 3)
    throw ConfigError(path + ".in_channels",
                      "must be >= 3 (xyz first), got " + std::to_string(in_channels));
  if (stages.empty()) throw ConfigError(path + ".stages", "must not be empty");
  for (std::size_t i = 0; i < stages.size(); ++i) {
    int expected;
    std::string reason;
    if (i == 0) {
      expected = in_channels;
      reason =
          "3 relative xyz + " + std::to_string(in_channels - 3) + " input features (in_channels)";
    } else {
      const std::vector<int>& prev = stages[i - 1].mlp;
      const int prev_out = prev.empty() ? 0 : prev.back();
      expected = 3 + prev_out;
      reason = "3 relative xyz + " + std::to_string(prev_out) + " (stages[" +
               std::to_string(i - 1) + "] output)";
    }
    validate_stage(stages[i], index_path(path, "stages", i), expected, reason);
  }
  if (!find_enum<Pooling>(enum_name(pooling)))  // a value cast from outside the list
    throw ConfigError(path + ".pooling", "must be one of [" + enum_name_join<Pooling>() +
                                             "], got value " + std::to_string(int(pooling)));
  if (head.empty()) throw ConfigError(path + ".head", "must not be empty");
  for (std::size_t j = 0; j < head.size(); ++j)
    if (head[j] <= 0)
      throw ConfigError(index_path(path, "head", j), "must be > 0, got " + std::to_string(head[j]));
  if (embedding_dim < 1)
    throw ConfigError(path + ".embedding_dim",
                      "must be >= 1, got " + std::to_string(embedding_dim));
  if (head.back() != embedding_dim)
    throw ConfigError(index_path(path, "head", head.size() - 1),
                      "the last head width is the embedding and must equal embedding_dim = " +
                          std::to_string(embedding_dim) + ", got " + std::to_string(head.back()));
}

EncoderConfig encoder_preset(const std::string& name, const std::string& field) {
  return encoder_preset(parse_enum<Preset>(name, field));
}

EncoderConfig encoder_preset(Preset preset) {
  if (preset == Preset::kPaper) return EncoderConfig{};
  EncoderConfig c;  // small
  c.num_points = 512;
  c.stages = {
      {0.5, 0.20, 32, {6, 16, 16}},
      {0.5, 0.40, 32, {19, 32, 32}},
      {0.5, 0.60, 32, {35, 48, 128}},
      {0.5, 1.00, 32, {131, 128, 128}},
  };
  c.head = {128, 128};
  c.embedding_dim = 128;
  return c;
}

std::int64_t stage_centres(double ratio, std::int64_t n) {
  const std::int64_t m = std::llround(ratio * static_cast<double>(n));
  return std::max<std::int64_t>(1, std::min(m, n));
}

std::int64_t encoder_macs(const EncoderConfig& config) {
  std::int64_t n = config.num_points;
  std::int64_t macs = 0;
  for (const auto& s : config.stages) {
    n = stage_centres(s.ratio, n);
    std::int64_t per_row = 0;
    for (std::size_t j = 0; j + 1 < s.mlp.size(); ++j)
      per_row += static_cast<std::int64_t>(s.mlp[j]) * s.mlp[j + 1];
    macs += n * s.max_neighbours * per_row;
  }
  std::int64_t width = config.stages.back().mlp.back();
  for (int h : config.head) {
    macs += width * h;
    width = h;
  }
  return macs;
}

NormalisedClouds normalise_clouds(const torch::Tensor& points) {
  TORCH_CHECK(points.defined() && points.dim() == 3 && points.size(2) >= 3 && points.size(1) >= 1,
              "normalise_clouds: points must be (B, N >= 1, C >= 3) with xyz first, got ",
              points.defined() ? points.sizes() : c10::IntArrayRef{});
  TORCH_CHECK(points.is_floating_point(), "normalise_clouds: points must be floating point");
  const torch::Tensor xyz = points.narrow(2, 0, 3);
  const torch::Tensor centroid = xyz.mean(1);                 // (B, 3)
  const torch::Tensor centred = xyz - centroid.unsqueeze(1);  // (B, N, 3)
  const torch::Tensor radius = std::get<0>(safe_norm(centred, 2).max(1, /*keepdim=*/true));
  const torch::Tensor scale = torch::where(radius > 0, radius, torch::ones_like(radius));
  torch::Tensor scaled = centred / scale.unsqueeze(2);
  if (points.size(2) > 3) scaled = torch::cat({scaled, points.narrow(2, 3, points.size(2) - 3)}, 2);
  return {scaled, centroid};
}

SetAbstractionImpl::SetAbstractionImpl(const SetAbstractionConfig& config, bool batch_norm,
                                       const std::string& path)
    : config_(config) {
  // The input width is free here (3 + whatever features the caller passes); the encoder checks
  // it against the previous stage.
  validate_stage(config_, path, config_.mlp.empty() ? 0 : config_.mlp[0], "mlp[0]");
  mlp_ = torch::nn::Sequential();
  for (std::size_t j = 0; j + 1 < config_.mlp.size(); ++j) {
    const int64_t in = config_.mlp[j];
    const int64_t out = config_.mlp[j + 1];
    // A bias in front of BatchNorm is cancelled by the mean subtraction, so it is left out.
    mlp_->push_back(torch::nn::Linear(torch::nn::LinearOptions(in, out).bias(!batch_norm)));
    if (batch_norm) mlp_->push_back(torch::nn::BatchNorm1d(out));
    // In place: the backward of BatchNorm and of Linear needs their input, not their output,
    // and ReLU's needs only its own output, so the layer's output buffer is reused.
    mlp_->push_back(torch::nn::ReLU(torch::nn::ReLUOptions().inplace(true)));
  }
  register_module("mlp", mlp_);
}

std::pair<torch::Tensor, torch::Tensor> SetAbstractionImpl::forward(const torch::Tensor& xyz,
                                                                    const torch::Tensor& features) {
  TORCH_CHECK(xyz.dim() == 3 && xyz.size(2) == 3, "SetAbstraction: xyz must be (B, N, 3), got ",
              xyz.sizes());
  const int64_t feature_width = config_.mlp[0] - 3;
  if (feature_width == 0) {
    TORCH_CHECK(!features.defined() || features.size(2) == 0,
                "SetAbstraction: mlp[0] = 3 reads no features, but features were given");
  } else {
    TORCH_CHECK(features.defined() && features.dim() == 3 && features.size(2) == feature_width,
                "SetAbstraction: expected features (B, N, ", feature_width,
                ") for mlp[0] = ", config_.mlp[0], ", got ",
                features.defined() ? features.sizes() : c10::IntArrayRef{});
  }
  const int64_t batch = xyz.size(0);
  const int64_t m = stage_centres(config_.ratio, xyz.size(1));
  const int64_t k = config_.max_neighbours;

  const torch::Tensor centre_idx = farthest_point_sample(xyz, m);
  const torch::Tensor centres = gather_points(xyz, centre_idx);  // (B, M, 3)
  const torch::Tensor neighbours = ball_query(xyz, centres, config_.radius, k);

  // The first layer is linear, so it commutes with the gather: W·[x_j − c, f_j] =
  // (W·[x_j, f_j]) − W_xyz·c. Projecting the N points once and the M centres once, then
  // gathering the C₁-wide result, is the same function as grouping and multiplying every one of
  // the M·K neighbourhood rows (the reference's order), with K·M/N times fewer multiply-adds in
  // that layer and no (B, M, K, 3 + C) grouped tensor. Parameters (and their names) are those of
  // mlp_[0], so checkpoints and the PyTorch export are unchanged.
  const torch::nn::LinearImpl& first = *mlp_[0]->as<torch::nn::LinearImpl>();
  const torch::Tensor& w = first.weight;  // (C₁, 3 + C)
  const torch::Tensor table = feature_width > 0 ? torch::cat({xyz, features}, 2) : xyz;
  const torch::Tensor per_point =  // (B, N, C₁)
      shared_linear(table.reshape({-1, table.size(2)}), w).view({batch, -1, w.size(0)});
  torch::Tensor per_centre = torch::matmul(centres, w.narrow(1, 0, 3).t());      // (B, M, C₁)
  if (first.bias.defined()) per_centre = per_centre - first.bias;
  const int64_t width1 = w.size(0);
  torch::Tensor h =  // (B·M·K, C₁): each neighbour's projection minus its centre's
      gather_minus_centre(per_point, per_centre, neighbours).view({batch * m * k, width1});
  // The later layers: Linear (shared_linear.h), then BatchNorm + ReLU fused (batch_norm_relu.h),
  // on the last layer together with the max over the K neighbours; without BatchNorm, bias +
  // ReLU.
  const std::size_t modules = mlp_->size();
  bool pooled = false;
  for (std::size_t i = 1; i < modules; ++i) {
    const std::shared_ptr<torch::nn::Module> module = mlp_->ptr(i);
    if (const auto* linear = module->as<torch::nn::LinearImpl>()) {
      h = shared_linear(h, linear->weight);
      if (linear->bias.defined()) h = h + linear->bias;
    } else if (auto* bn = module->as<torch::nn::BatchNorm1dImpl>()) {
      TORCH_INTERNAL_ASSERT(i + 1 < modules && mlp_->ptr(i + 1)->as<torch::nn::ReLUImpl>(),
                            "SetAbstraction: BatchNorm not followed by ReLU");
      pooled = i + 2 == modules;  // BatchNorm, ReLU end the MLP: the stage's last layer
      h = pooled ? batch_norm_relu_max(h, *bn, k) : batch_norm_relu(h, *bn);
      ++i;  // the ReLU is done
    } else {
      h = (mlp_->begin() + static_cast<std::ptrdiff_t>(i))->forward(h);
    }
  }
  if (pooled) {
    h = h.view({batch, m, config_.mlp.back()});
  } else {
    // Max over the neighbours with the arg-max kept: its backward scatters each gradient to one
    // slot, where amax's compares the whole (B, M, K, C) input with the result and divides by
    // the tie count. Ties are padding slots (copies of one source point, whose gradients the
    // gather's backward sums anyway) or ReLU zeros (whose gradient the ReLU masks), so the
    // gradient reaching the parameters and inputs is the same.
    h = std::get<0>(h.view({batch, m, k, config_.mlp.back()}).max(2));
  }
  return {centres, h};
}

PointNet2EncoderImpl::PointNet2EncoderImpl(EncoderConfig config, const std::string& path)
    : config_(std::move(config)) {
  config_.validate(path);
  for (std::size_t i = 0; i < config_.stages.size(); ++i)
    stages_.push_back(register_module("sa" + std::to_string(i + 1),
                                      SetAbstraction(config_.stages[i], config_.batch_norm,
                                                     path + ".stages[" + std::to_string(i) + "]")));
  head_ = torch::nn::Sequential();
  int64_t width = config_.stages.back().mlp.back();
  for (std::size_t j = 0; j < config_.head.size(); ++j) {
    head_->push_back(torch::nn::Linear(width, config_.head[j]));
    if (j + 1 < config_.head.size()) head_->push_back(torch::nn::ReLU());
    width = config_.head[j];
  }
  register_module("head", head_);
}

EncoderInference& PointNet2EncoderImpl::inference() {
  std::vector<std::pair<const void*, std::uint32_t>> key;
  for (const torch::Tensor& t : parameters()) key.emplace_back(t.data_ptr(), t._version());
  for (const torch::Tensor& t : buffers()) key.emplace_back(t.data_ptr(), t._version());
  if (!inference_ || key != inference_key_) {
    inference_ = std::make_unique<EncoderInference>(*this);
    inference_key_ = std::move(key);
  }
  return *inference_;
}

torch::Tensor PointNet2EncoderImpl::forward(const torch::Tensor& points) {
  if (fast_inference_ && !is_training() && !at::GradMode::is_enabled() &&
      EncoderInference::accepts(points)) {
    check_points(points);
    std::lock_guard<std::mutex> lock(inference_mutex_);
    return inference().embed(points);
  }
  return forward_composed(points);
}

void PointNet2EncoderImpl::check_points(const torch::Tensor& points) const {
  TORCH_CHECK(points.defined() && points.dim() == 3 && points.size(1) == config_.num_points &&
                  points.size(2) == config_.in_channels,
              "PointNet2Encoder: expected points (B, ", config_.num_points, ", ",
              config_.in_channels, "), got ",
              points.defined() ? points.sizes() : c10::IntArrayRef{});
}

torch::Tensor PointNet2EncoderImpl::forward_composed(const torch::Tensor& points) {
  check_points(points);
  const torch::Tensor x = config_.normalise ? normalise_clouds(points).points : points;
  torch::Tensor xyz = x.narrow(2, 0, 3).contiguous();
  torch::Tensor features;
  if (config_.in_channels > 3) features = x.narrow(2, 3, config_.in_channels - 3).contiguous();
  for (auto& stage : stages_) std::tie(xyz, features) = stage->forward(xyz, features);
  const torch::Tensor global =
      config_.pooling == Pooling::kMax ? features.amax(1) : features.mean(1);
  return head_->forward(global);
}

torch::Tensor embed_clouds(PointNet2Encoder& encoder, const torch::Tensor& clouds,
                           std::int64_t chunk) {
  TORCH_CHECK(chunk >= 1, "embed_clouds: chunk must be >= 1, got ", chunk);
  torch::NoGradGuard no_grad;
  const std::int64_t n = clouds.size(0);
  if (n == 0) return torch::empty({0, encoder->config().embedding_dim}, clouds.options());
  if (n <= chunk) return encoder->forward(clouds);
  std::vector<torch::Tensor> parts;
  for (std::int64_t b = 0; b < n; b += chunk)
    parts.push_back(encoder->forward(clouds.slice(0, b, std::min(n, b + chunk))));
  return torch::cat(parts);
}

}  // namespace reorient::nn
