// The distilled point-cloud student of the paper (Appendix "Distilled Point-Cloud Student"): a
// Gaussian policy on proprioception and ONE fused cloud of the current and goal points, trained
// by imitating the privileged teacher (engine/learn/distillation.h).
//
// Input (student_cloud): 2N rows of xyz rgb, N = the vision observation's rows per cloud:
//   rows 0 .. N-1    the cameras' fused current cloud (VecStep::clouds.current) with its validity
//                    mask; padding rows (mask 0) carry no information;
//   rows N .. 2N-1   the goal cloud (textured points of the canonical mesh at the goal), all valid.
// Coordinates are relative to the in-hand point (the rig target, where the current object and
// the vision observation's goal cloud both sit), and the goal block is moved by `goal_offset` --
// IsaacLab draws its goal marker beside the hand, (-0.2, -0.06, 0.12) m from the in-hand point
// -- so the two blocks occupy different places. No tag says which row is which: the network
// tells them apart by where they are (the last stages see absolute positions).
//
// Network (StudentNetConfig, the paper's values by default):
//   compaction  valid rows first in their order, then every padding row replaced by a copy of
//               the first valid row. FPS starts at row 0 and a copy of an already chosen point is
//               never farther than a new one; a ball that holds a copy holds its original, whose
//               features are the same: so the output does not depend on the padding (its values,
//               its count or where the padding rows sat). No BatchNorm, whose batch statistics
//               would see the copies.
//   3 x SA      FPS ratios (0.25, 0.25, 1.0), ball radii (0.025, 0.05, 0.1) m, <= 64 neighbours,
//               shared MLPs (6, 64, 128), (131, 192, 256), (259, 256, 256) (nn::SetAbstraction
//               without BatchNorm: Linear + bias + ReLU).
//   final MLP   per point of the last stage, [xyz, features] 259 -> 256 -> 256 (Linear + ReLU),
//               then a max over the points: the 256-d descriptor (what the diagnostics embed).
//   actor       [normalised proprio, descriptor] -> MLP (512, 256, 128) -> action mean; a learned
//               state-independent log std (the NLL loss trains it), floored at min_std.
// Cost per fused cloud of 2048 rows (the paper's): about 2.0 G multiply-adds forward (SA3 alone
// 1.1 G), half the paper encoder's 3.7 G, but a student runs forward AND backward on every
// training sample (5 epochs of 16 steps per env per iteration), where a frozen encoder only
// runs forward once per step. The small preset (512 rows, widths / 4: 16 M) trains on 2 cores.
#pragma once

#include <torch/torch.h>

#include <array>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "engine/core/config.h"
#include "engine/learn/ppo_config.h"
#include "engine/learn/ppo_modules.h"
#include "engine/learn/vec_env.h"
#include "engine/nn/encoder.h"

namespace reorient::learn {

struct StudentNetConfig {
  std::vector<nn::SetAbstractionConfig> stages = {
      {0.25, 0.025, 64, {6, 64, 128}},
      {0.25, 0.05, 64, {131, 192, 256}},
      {1.0, 0.1, 64, {259, 256, 256}},
  };
  std::vector<int> final_mlp = {259, 256, 256};  ///< input first: 3 xyz + the last stage's width
  std::vector<int> actor_hidden = {512, 256, 128};
  Activation activation = Activation::kElu;
  double init_std = 0.1;
  double min_std = 0.01;
  std::array<double, 3> goal_offset = {-0.2, -0.06, 0.12};

  template <class V>
  void visit(V& v) {
    v("stages", stages, "set-abstraction stages on the fused 2N-row cloud, in order (radii in m)",
      Rule().non_empty());
    v("final_mlp", final_mlp,
      "per-point MLP after the last stage, input first (3 xyz + the last stage's width); its "
      "last width is the descriptor",
      Rule().min_size(2).gt(0));
    v("actor_hidden", actor_hidden, "actor MLP hidden widths", Rule().non_empty().gt(0));
    v("activation", activation, "actor MLP activation");
    v("init_std", init_std, "initial action std of the student's Gaussian", Rule().gt(0));
    v("min_std", min_std, "floor of the action std (keeps the NLL bounded)", Rule().gt(0));
    v("goal_offset", goal_offset,
      "where the goal block sits relative to the current object (m, rig axes): IsaacLab's goal "
      "marker position");
  }
  /// Cross-field checks (stage widths chain, final_mlp[0] = 3 + the last stage's width,
  /// min_std < init_std). Throws ConfigError naming the field under `path`.
  void validate(const std::string& path) const;
  int descriptor_dim() const { return final_mlp.back(); }
};

/// The student preset of `preset` (engine/core/preset.h): "paper" is the default above; "small"
/// reads 512 rows with the paper's radii, the widths / 4, at most 32 neighbours and an actor of
/// (256, 128): 16 M multiply-adds per fused cloud.
StudentNetConfig student_preset(Preset preset);

/// Multiply-accumulates of one forward pass on a fused cloud of `rows` rows: the shared MLPs
/// of every stage (K slots per centre, padded or not), the final MLP and the actor MLP.
std::int64_t student_macs(const StudentNetConfig& config, int rows, int proprio_dim = 133,
                          int num_actions = 20);

/// The student's cloud input.
struct StudentCloud {
  torch::Tensor points;  ///< (E, 2N, 6) float32: current block, then goal block (see the top)
  torch::Tensor mask;    ///< (E, 2N) uint8: 1 = a sensed or goal point
};

/// The fused cloud of a vision step: xyz relative to `origin` (the rig target), the goal block
/// moved by `goal_offset`. RunError when the step has no clouds.
StudentCloud student_cloud(const CloudObs& clouds, const std::array<double, 3>& origin,
                           const std::array<double, 3>& goal_offset);

/// points (B, R, C) and mask (B, R) -> the same rows with the valid ones first (in their order)
/// and every invalid row replaced by the first valid row (a cloud with none keeps its rows).
torch::Tensor compact_valid_rows(const torch::Tensor& points, const torch::Tensor& mask);

class StudentPolicyImpl : public torch::nn::Module {
 public:
  /// Validates the config (ConfigError under `path`).
  StudentPolicyImpl(int proprio_dim, int num_actions, StudentNetConfig config,
                    const std::string& path = "config.student");

  /// The pooled descriptor (B, descriptor_dim) of fused clouds (B, R, 6) with masks (B, R).
  torch::Tensor descriptor(const torch::Tensor& points, const torch::Tensor& mask);
  /// Mean (B, A) and std (B, A) of the policy at raw proprio (B, P) and a fused cloud.
  std::pair<torch::Tensor, torch::Tensor> distribution(const torch::Tensor& proprio,
                                                       const StudentCloud& cloud);
  /// The mean action without gradient.
  torch::Tensor act_inference(const torch::Tensor& proprio, const StudentCloud& cloud);
  /// Merges the proprio batch (B, P) into the running normaliser (the runner, every step).
  void update_normalizer(const torch::Tensor& proprio);
  torch::Tensor action_std() const;  ///< (A)

  int proprio_dim() const { return proprio_dim_; }
  int num_actions() const { return num_actions_; }
  const StudentNetConfig& config() const { return config_; }

 private:
  int proprio_dim_, num_actions_;
  StudentNetConfig config_;
  std::vector<nn::SetAbstraction> stages_;
  torch::nn::Sequential final_{nullptr};
  Mlp actor_{nullptr};
  EmpiricalNormalization norm_{nullptr};
  torch::Tensor log_std_;
};
TORCH_MODULE(StudentPolicy);

/// The header's "format" of a student checkpoint.
inline constexpr const char* kStudentCheckpointFormat = "reorient.student/1";

/// The student of a checkpoint written by DistillationRunner::save, for evaluation; `meta`
/// (optional) receives the header. RunError naming the file for another kind of file.
StudentPolicy load_student(const std::filesystem::path& path, json* meta = nullptr);

}  // namespace reorient::learn
