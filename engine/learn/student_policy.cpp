#include "engine/learn/student_policy.h"

#include <algorithm>
#include <cmath>

#include "engine/core/error.h"
#include "engine/learn/checkpoint.h"

namespace reorient::learn {
namespace {

std::string at(const std::string& path, const char* field, std::size_t i) {
  return path + "." + field + "[" + std::to_string(i) + "]";
}

}  // namespace

void StudentNetConfig::validate(const std::string& path) const {
  if (stages.empty()) throw ConfigError(path + ".stages", "must not be empty");
  int expected = 6;
  for (std::size_t i = 0; i < stages.size(); ++i) {
    const auto& s = stages[i];
    if (s.mlp.size() < 2)
      throw ConfigError(at(path, "stages", i) + ".mlp",
                        "needs the input width and at least one layer width");
    if (s.mlp[0] != expected)
      throw ConfigError(at(path, "stages", i) + ".mlp[0]",
                        "input width must be " +
                            std::string(i == 0 ? "3 relative xyz + 3 rgb"
                                               : "3 relative xyz + the previous stage's width") +
                            " = " + std::to_string(expected) + ", got " +
                            std::to_string(s.mlp[0]));
    expected = 3 + s.mlp.back();
  }
  if (final_mlp.size() < 2)
    throw ConfigError(path + ".final_mlp", "needs the input width and at least one layer width");
  if (final_mlp[0] != expected)
    throw ConfigError(path + ".final_mlp[0]",
                      "input width must be 3 xyz + the last stage's width = " +
                          std::to_string(expected) + ", got " + std::to_string(final_mlp[0]));
  if (!(min_std > 0 && min_std < init_std))
    throw ConfigError(path + ".min_std", "must be in (0, init_std = " +
                                             config::detail::format_number(init_std) + "), got " +
                                             config::detail::format_number(min_std));
  for (std::size_t k = 0; k < 3; ++k)
    if (!std::isfinite(goal_offset[k]))
      throw ConfigError(at(path, "goal_offset", k), "must be finite");
}

StudentNetConfig student_preset(Preset preset) {
  StudentNetConfig c;
  if (preset == Preset::kSmall) {
    // 256 current + 256 goal rows: twice the paper's point spacing (about 6 mm on the cube's
    // visible faces), so the paper's radii still hold some 50 points in a first-stage ball,
    // of which the first 32 are kept; the widths are the paper's / 4.
    c.stages = {{0.25, 0.025, 32, {6, 16, 32}},
                {0.25, 0.05, 32, {35, 48, 64}},
                {1.0, 0.1, 32, {67, 64, 64}}};
    c.final_mlp = {67, 64, 64};
    c.actor_hidden = {256, 128};
  }
  return c;
}

std::int64_t student_macs(const StudentNetConfig& config, int rows, int proprio_dim,
                          int num_actions) {
  auto mlp = [](const std::vector<int>& w) {
    std::int64_t m = 0;
    for (std::size_t j = 0; j + 1 < w.size(); ++j) m += std::int64_t(w[j]) * w[j + 1];
    return m;
  };
  std::int64_t n = rows, total = 0;
  for (const auto& s : config.stages) {
    n = nn::stage_centres(s.ratio, n);
    total += n * s.max_neighbours * mlp(s.mlp);
  }
  total += n * mlp(config.final_mlp);
  std::vector<int> actor = {proprio_dim + config.descriptor_dim()};
  actor.insert(actor.end(), config.actor_hidden.begin(), config.actor_hidden.end());
  actor.push_back(num_actions);
  return total + mlp(actor);
}

StudentCloud student_cloud(const CloudObs& clouds, const std::array<double, 3>& origin,
                           const std::array<double, 3>& goal_offset) {
  if (!clouds.defined() || !clouds.goal.defined() || !clouds.current_mask.defined())
    throw RunError("the student reads the cameras' clouds; this environment gives none");
  if (clouds.current.sizes() != clouds.goal.sizes() || clouds.current.size(2) != 6)
    throw RunError("the student expects current and goal clouds of one shape (E, N, 6)");
  const auto opts = torch::TensorOptions().dtype(torch::kFloat32);
  const torch::Tensor o = torch::tensor({float(origin[0]), float(origin[1]), float(origin[2]),
                                         0.f, 0.f, 0.f}, opts);
  const torch::Tensor g =
      torch::tensor({float(origin[0] - goal_offset[0]), float(origin[1] - goal_offset[1]),
                     float(origin[2] - goal_offset[2]), 0.f, 0.f, 0.f},
                    opts);
  StudentCloud c;
  c.points = torch::cat({clouds.current.to(torch::kFloat32) - o, clouds.goal.to(torch::kFloat32) - g}, 1);
  c.mask = torch::cat({clouds.current_mask.to(torch::kUInt8),
                       torch::ones({clouds.goal.size(0), clouds.goal.size(1)},
                                   torch::TensorOptions().dtype(torch::kUInt8))},
                      1);
  return c;
}

torch::Tensor compact_valid_rows(const torch::Tensor& points, const torch::Tensor& mask) {
  TORCH_CHECK(points.dim() == 3 && mask.dim() == 2 && mask.size(0) == points.size(0) &&
                  mask.size(1) == points.size(1),
              "compact_valid_rows: points (B, R, C) and mask (B, R), got ", points.sizes(),
              " and ", mask.sizes());
  const torch::Tensor valid = mask.to(torch::kBool);
  // Stable sort of "invalid" (0 before 1): the valid rows first, each group in its order.
  const torch::Tensor order =
      std::get<1>(torch::sort(valid.logical_not().to(torch::kUInt8), /*stable=*/true, 1, false));
  const torch::Tensor idx = order.unsqueeze(2).expand({-1, -1, points.size(2)});
  torch::Tensor sorted = points.gather(1, idx);
  const torch::Tensor sorted_valid = valid.gather(1, order);
  // A cloud with no valid row keeps its rows (nothing to copy from).
  const torch::Tensor keep =
      sorted_valid.logical_or(valid.any(1, /*keepdim=*/true).logical_not()).unsqueeze(2);
  return torch::where(keep, sorted, sorted.narrow(1, 0, 1).expand_as(sorted));
}

StudentPolicyImpl::StudentPolicyImpl(int proprio_dim, int num_actions, StudentNetConfig config,
                                     const std::string& path)
    : proprio_dim_(proprio_dim), num_actions_(num_actions), config_(std::move(config)) {
  config_.validate(path);
  if (proprio_dim <= 0 || num_actions <= 0)
    throw RunError("the student needs a proprioception width and an action count > 0");
  for (std::size_t i = 0; i < config_.stages.size(); ++i)
    stages_.push_back(register_module("sa" + std::to_string(i + 1),
                                      nn::SetAbstraction(config_.stages[i], /*batch_norm=*/false,
                                                         at(path, "stages", i))));
  final_ = torch::nn::Sequential();
  for (std::size_t j = 0; j + 1 < config_.final_mlp.size(); ++j) {
    final_->push_back(torch::nn::Linear(config_.final_mlp[j], config_.final_mlp[j + 1]));
    final_->push_back(torch::nn::ReLU());
  }
  register_module("final", final_);
  actor_ = register_module("actor", Mlp(proprio_dim + config_.descriptor_dim(),
                                        config_.actor_hidden, num_actions, config_.activation));
  norm_ = register_module("proprio_norm", EmpiricalNormalization(proprio_dim));
  log_std_ = register_parameter(
      "log_std", torch::full({num_actions}, std::log(config_.init_std), torch::kFloat32));
}

torch::Tensor StudentPolicyImpl::descriptor(const torch::Tensor& points, const torch::Tensor& mask) {
  TORCH_CHECK(points.dim() == 3 && points.size(2) == 6,
              "student: fused clouds must be (B, R, 6) xyz rgb, got ", points.sizes());
  const torch::Tensor p = compact_valid_rows(points.to(torch::kFloat32), mask);
  torch::Tensor xyz = p.narrow(2, 0, 3).contiguous();
  torch::Tensor features = p.narrow(2, 3, 3).contiguous();
  for (auto& stage : stages_) std::tie(xyz, features) = stage->forward(xyz, features);
  const torch::Tensor h = final_->forward(torch::cat({xyz, features}, 2));  // (B, M, D)
  return std::get<0>(h.max(1));
}

std::pair<torch::Tensor, torch::Tensor> StudentPolicyImpl::distribution(
    const torch::Tensor& proprio, const StudentCloud& cloud) {
  TORCH_CHECK(proprio.dim() == 2 && proprio.size(1) == proprio_dim_,
              "student: proprio must be (B, ", proprio_dim_, "), got ", proprio.sizes());
  const torch::Tensor x =
      torch::cat({norm_->forward(proprio.to(torch::kFloat32)), descriptor(cloud.points, cloud.mask)}, 1);
  const torch::Tensor mean = actor_->forward(x);
  return {mean, action_std().expand_as(mean)};
}

torch::Tensor StudentPolicyImpl::act_inference(const torch::Tensor& proprio,
                                               const StudentCloud& cloud) {
  torch::NoGradGuard no_grad;
  return distribution(proprio, cloud).first;
}

void StudentPolicyImpl::update_normalizer(const torch::Tensor& proprio) {
  norm_->update(proprio.to(torch::kFloat32));
}

torch::Tensor StudentPolicyImpl::action_std() const {
  return log_std_.exp().clamp_min(config_.min_std);
}

StudentPolicy load_student(const std::filesystem::path& path, json* meta) {
  const json head = read_checkpoint_meta(path);
  if (head.value("format", std::string()) != kStudentCheckpointFormat)
    throw RunError("'" + path.string() + "' is not a student checkpoint (format '" +
                   head.value("format", std::string("none")) + "', expected '" +
                   kStudentCheckpointFormat + "')");
  StudentNetConfig cfg =
      config::parse<StudentNetConfig>(head.at("student"), path.string() + ": student");
  StudentPolicy student(head.at("proprio_dim").get<int>(), head.at("num_actions").get<int>(), cfg);
  // The runner saves the student inside a holder with its RNG state: load the same holder.
  torch::nn::Module holder;
  holder.register_module("student", student);
  holder.register_buffer("rng_state", torch::zeros({0}, torch::kUInt8));
  const json m = load_checkpoint(path, holder, nullptr);
  if (meta) *meta = m;
  student->eval();
  return student;
}

}  // namespace reorient::learn
