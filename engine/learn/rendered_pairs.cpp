#include "engine/learn/rendered_pairs.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "engine/core/error.h"
#include "engine/core/stats.h"

namespace reorient::learn {

RenderedPairs::RenderedPairs(RenderedDataset data, const Settings& settings)
    : data_(std::move(data)), settings_(settings), rng_(settings.seed) {
  train_.resize(data_.objects.size());
  held_.resize(data_.objects.size());
  for (std::size_t o = 0; o < data_.objects.size(); ++o) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < data_.samples.size(); ++i)
      if (data_.samples[i].object == static_cast<int>(o)) {
        if (data_.samples[i].visible > 0)
          idx.push_back(i);
        else
          ++skipped_;
      }
    for (std::size_t i = idx.size(); i > 1; --i) std::swap(idx[i - 1], idx[rng_.below(i)]);
    const auto h = static_cast<std::size_t>(std::round(settings_.holdout_fraction * idx.size()));
    held_[o].assign(idx.begin(), idx.begin() + h);
    train_[o].assign(idx.begin() + h, idx.end());
  }
  eval_pairs_ = make_pairs(held_, settings_.eval_pairs);
}

std::vector<RenderedPairs::Pair> RenderedPairs::make_pairs(
    const std::vector<std::vector<std::size_t>>& groups, int count) {
  std::vector<const std::vector<std::size_t>*> usable;
  for (const auto& g : groups)
    if (g.size() >= 2) usable.push_back(&g);
  if (usable.empty()) throw RunError("encoder.finetune: no object has two usable rendered samples");
  std::vector<Pair> out;
  for (int i = 0; i < count; ++i) {
    const auto& g = *usable[rng_.below(usable.size())];
    const std::size_t a = rng_.below(g.size());
    std::size_t b = rng_.below(g.size() - 1);
    if (b >= a) ++b;
    out.push_back({g[a], g[b],
                   so3::geodesic(data_.samples[g[a]].orientation, data_.samples[g[b]].orientation)});
  }
  return out;
}

std::int64_t RenderedPairs::steps_per_epoch() const {
  return (settings_.pairs_per_epoch + settings_.batch_pairs - 1) / settings_.batch_pairs;
}

PairBatch RenderedPairs::make_batch(const std::vector<Pair>& pairs, std::size_t begin,
                                    std::size_t end, Rng& rng) const {
  const int n = settings_.num_points;
  // The rendered rows of a sample resampled to the encoder's point count, as (N, 6).
  auto cloud = [&](const RenderedSample& s) {
    PointCloud valid(s.visible);
    std::copy(s.cloud.data(), s.cloud.data() + s.visible * PointCloud::kStride, valid.data());
    PointCloud c = resample(valid, n, rng);
    return torch::from_blob(c.data(), {n, PointCloud::kStride}, torch::kFloat32).clone();
  };
  auto quat = [](const so3::Quat& q) {
    const auto w = so3::to_wxyz(q);
    return torch::tensor({w[0], w[1], w[2], w[3]}, torch::kFloat64);
  };
  std::vector<torch::Tensor> first, second, q1, q2;
  std::vector<float> angle;
  PairBatch b;
  for (std::size_t i = begin; i < end; ++i) {
    const RenderedSample& sa = data_.samples[pairs[i].a];
    const RenderedSample& sb = data_.samples[pairs[i].b];
    first.push_back(cloud(sa));
    second.push_back(cloud(sb));
    q1.push_back(quat(sa.orientation));
    q2.push_back(quat(sb.orientation));
    angle.push_back(static_cast<float>(pairs[i].angle));
    b.object.push_back(sa.object);
    b.occluded.push_back(0);
  }
  b.clouds1 = torch::stack(first);
  b.clouds2 = torch::stack(second);
  b.q1 = torch::stack(q1);
  b.q2 = torch::stack(q2);
  b.angle = torch::tensor(angle);
  return b;
}

PairBatch RenderedPairs::batch(int epoch, std::int64_t step) {
  if (pairs_epoch_ != epoch) {
    epoch_pairs_ = make_pairs(train_, settings_.pairs_per_epoch);
    pairs_epoch_ = epoch;
  }
  const std::size_t b = static_cast<std::size_t>(step) * settings_.batch_pairs;
  const std::size_t e = std::min(epoch_pairs_.size(), b + settings_.batch_pairs);
  return make_batch(epoch_pairs_, b, e, rng_);
}

double RenderedPairs::heldout_pearson(nn::PointNet2Encoder& model) const {
  torch::NoGradGuard no_grad;
  const bool was_training = model->is_training();
  model->eval();
  Rng rng(settings_.seed + 7919);  // the same resampling before and after fine-tuning
  std::vector<double> dist, angle;
  for (std::size_t b = 0; b < eval_pairs_.size(); b += 16) {
    const std::size_t e = std::min(eval_pairs_.size(), b + 16);
    const PairBatch batch = make_batch(eval_pairs_, b, e, rng);
    const auto z = model->forward(torch::cat({batch.clouds1, batch.clouds2}));
    const auto n = static_cast<std::int64_t>(e - b);
    const auto dz = (z.slice(0, 0, n) - z.slice(0, n, 2 * n)).norm(2, 1);
    for (std::int64_t i = 0; i < n; ++i) {
      dist.push_back(dz[i].item<double>());
      angle.push_back(eval_pairs_[b + i].angle);
    }
  }
  if (was_training) model->train();
  return stats::pearson(dist, angle);
}

}  // namespace reorient::learn
