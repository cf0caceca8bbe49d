#include "engine/jobs/in_hand_pair_source.h"

#include "engine/core/error.h"

namespace reorient {

InHandPairSource::InHandPairSource(const Settings& settings,
                                   std::vector<const ObjectModel*> mesh_objects,
                                   const learn::OcclusionConfig& occlusion,
                                   const learn::AugmentConfig& augment)
    : settings_(settings) {
  if (settings_.objects.empty()) throw ConfigError("config.in_hand.objects", "no objects");
  if (settings_.pairs.states < 2)
    throw ConfigError("config.in_hand.states", "fine-tuning needs at least 2 states per object");
  if (settings_.in_hand_per_batch < 1)
    throw ConfigError("config.in_hand.in_hand_per_batch", "must be >= 1");
  if (!mesh_objects.empty() && settings_.mesh_per_batch > 0)
    mesh_ = std::make_unique<learn::PairSampler>(std::move(mesh_objects),
                                                 settings_.vision.num_points, 16, occlusion,
                                                 augment);
}

std::int64_t InHandPairSource::steps_per_epoch() const {
  // Two pairs per state; the last, partial batch is dropped (dropped states make the count
  // uncertain until the epoch is drawn, so this is the count before drops, and batch() wraps).
  const std::int64_t pairs =
      2LL * settings_.pairs.states * static_cast<std::int64_t>(settings_.objects.size());
  return std::max<std::int64_t>(1, pairs / settings_.in_hand_per_batch);
}

void InHandPairSource::prepare(int epoch) {
  if (epoch_ == epoch) return;
  std::vector<torch::Tensor> c1, c2, a;
  InHandPairsConfig pc = settings_.pairs;
  for (std::size_t k = 0; k < settings_.objects.size(); ++k) {
    pc.seed = settings_.pairs.seed + 7919ULL * static_cast<std::uint64_t>(epoch) + 104729ULL * k;
    const InHandPairs p = sample_in_hand_pairs(settings_.objects[k], pc, settings_.vision);
    if (p.current.size(0) == 0) continue;
    c1.push_back(p.current2);
    c2.push_back(p.goal);
    a.push_back(p.angle.to(torch::kFloat32));
    c1.push_back(p.current);
    c2.push_back(p.goal_same);
    a.push_back(torch::zeros({p.current.size(0)}, torch::kFloat32));
  }
  if (c1.empty())
    throw RunError("no in-hand state kept the object in the hand; lower in_hand.action_range");
  clouds1_ = torch::cat(c1);
  clouds2_ = torch::cat(c2);
  angle_ = torch::cat(a);
  // A seeded shuffle of the epoch's pairs.
  Rng rng = Rng(settings_.seed).split(static_cast<std::uint64_t>(epoch));
  std::vector<std::int64_t> order(clouds1_.size(0));
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<std::int64_t>(i);
  for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.below(i)]);
  const torch::Tensor idx = torch::tensor(order, torch::kInt64);
  clouds1_ = clouds1_.index_select(0, idx);
  clouds2_ = clouds2_.index_select(0, idx);
  angle_ = angle_.index_select(0, idx);
  if (mesh_) {
    Rng plan_rng = Rng(settings_.seed ^ 0x6d657368ULL).split(static_cast<std::uint64_t>(epoch));
    const int per_object = static_cast<int>(
        (steps_per_epoch() * settings_.mesh_per_batch + mesh_->num_objects() - 1) /
        mesh_->num_objects());
    mesh_plan_ = mesh_->epoch_plan(per_object, settings_.mesh_occlusion, plan_rng);
  }
  epoch_ = epoch;
}

learn::PairBatch InHandPairSource::batch(int epoch, std::int64_t step) {
  prepare(epoch);
  const std::int64_t n = clouds1_.size(0);
  const std::int64_t b = settings_.in_hand_per_batch;
  // In-hand pairs [step * b, step * b + b), wrapping when drops made the epoch shorter.
  std::vector<std::int64_t> rows;
  for (std::int64_t i = 0; i < b; ++i) rows.push_back((step * b + i) % n);
  const torch::Tensor idx = torch::tensor(rows, torch::kInt64);
  learn::PairBatch out;
  out.clouds1 = clouds1_.index_select(0, idx);
  out.clouds2 = clouds2_.index_select(0, idx);
  out.angle = angle_.index_select(0, idx);
  if (mesh_ && !mesh_plan_.empty()) {
    const std::size_t begin =
        static_cast<std::size_t>(step * settings_.mesh_per_batch) % mesh_plan_.size();
    const std::size_t end = std::min(mesh_plan_.size(), begin + settings_.mesh_per_batch);
    const Rng base = Rng(settings_.seed ^ 0x5851f42d4c957f2dULL).split(static_cast<std::uint64_t>(epoch));
    const learn::PairBatch m = mesh_->make_batch(mesh_plan_, begin, end, base);
    out.clouds1 = torch::cat({out.clouds1, m.clouds1});
    out.clouds2 = torch::cat({out.clouds2, m.clouds2});
    out.angle = torch::cat({out.angle, m.angle.to(torch::kFloat32)});
  }
  return out;
}

}  // namespace reorient
