// What the diagnostics run on: any map from coloured point clouds to embeddings.
//
// API decision: a diagnostic always knows the rotation it applied, so it passes the rotations
// along with the clouds (`embed(clouds, rotations)`). A learned encoder ignores them; the
// analytic embedder used by the tests reads only them. This keeps the analytic embedder exact
// (no pose estimation from the points) and lets every diagnostic be checked against a closed
// form independently of any training.
//
//  * EncoderEmbedder: a PointNet2Encoder in eval mode under NoGradGuard, batched; built from an
//    encoder checkpoint (meta {"encoder": EncoderConfig JSON}, as encoder.train writes) or
//    untrained from an architecture preset and a torch seed (the paper's comparison).
//  * AnalyticEmbedder: z(R) = scale · vec(R) (row-major 3 × 3 -> 9 values). Closed forms:
//      |z(R1) - z(R2)| = scale · |R1 - R2|_F = 2·sqrt(2)·scale·sin(θ/2), θ = geodesic(R1, R2);
//      displacements d_a(θ) = z(R_a(θ)) - z(I): cos(d_X(θ1), d_Y(θ2)) = sqrt((1-cos θ1)(1-cos θ2))/4
//      (any two distinct axes), and along one axis
//      cos(d_a(θ1), d_a(θ2)) = ((1-cos θ1)(1-cos θ2) + sin θ1 sin θ2) / (2 sqrt((1-cos θ1)(1-cos θ2))).
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "engine/geometry/point_cloud.h"
#include "engine/geometry/so3.h"
#include "engine/learn/student_policy.h"
#include "engine/nn/encoder.h"

namespace reorient::diagnostics {

class Embedder {
 public:
  virtual ~Embedder() = default;
  /// clouds (B, num_points(), 6) float32 (xyz metres + rgb), cloud b being the object rotated
  /// by rotations[b] -> embeddings (B, dim()) float32 on the CPU.
  virtual torch::Tensor embed(const torch::Tensor& clouds,
                              const std::vector<so3::Quat>& rotations) = 0;
  virtual int num_points() const = 0;
  virtual int dim() const = 0;
  /// Self-description for the artifacts, e.g. {"type": "encoder", "checkpoint": ...}.
  virtual json describe() const = 0;
};

class EncoderEmbedder : public Embedder {
 public:
  /// Takes the model (switched to eval mode); `info` goes into describe().
  EncoderEmbedder(nn::PointNet2Encoder model, json info, int batch_size = 64);

  /// Reads the checkpoint's meta, builds the architecture it names and loads the weights.
  /// Throws RunError naming the file when it is not an encoder checkpoint.
  static std::unique_ptr<EncoderEmbedder> from_checkpoint(const std::filesystem::path& path,
                                                          int batch_size = 64);
  /// An untrained encoder of `preset` initialised after torch::manual_seed(seed).
  static std::unique_ptr<EncoderEmbedder> untrained(Preset preset, std::uint64_t seed,
                                                    int batch_size = 64);

  torch::Tensor embed(const torch::Tensor& clouds, const std::vector<so3::Quat>& rotations) override;
  int num_points() const override { return model_->config().num_points; }
  int dim() const override { return model_->config().embedding_dim; }
  json describe() const override { return info_; }

 private:
  nn::PointNet2Encoder model_;
  json info_;
  int batch_size_;
};

/// The point-cloud tower of a distilled student (engine/learn/student_policy.h), the paper's
/// "student encoder trained with action supervision": the embedding of an object rotated by R is
/// the 256-d (small: 64-d) pooled descriptor of the student's fused input with the rotated cloud
/// as the current block and the same points at the identity as the goal block (at the student's
/// goal offset), every row valid. So |z(R) - z(I)| is the student's response to a rotation R
/// away from its goal, the delta-norm the paper's sweeps plot for it. num_points() is the
/// student's rows per block.
class StudentEmbedder : public Embedder {
 public:
  StudentEmbedder(learn::StudentPolicy student, int rows, json info, int batch_size = 64);
  /// RunError naming the file when it is not a student checkpoint.
  static std::unique_ptr<StudentEmbedder> from_checkpoint(const std::filesystem::path& path,
                                                          int batch_size = 64);
  torch::Tensor embed(const torch::Tensor& clouds, const std::vector<so3::Quat>& rotations) override;
  int num_points() const override { return rows_; }
  int dim() const override { return student_->config().descriptor_dim(); }
  json describe() const override { return info_; }

 private:
  learn::StudentPolicy student_;
  int rows_;
  json info_;
  int batch_size_;
};

class AnalyticEmbedder : public Embedder {
 public:
  explicit AnalyticEmbedder(double scale = 1.0, int num_points = 64)
      : scale_(scale), num_points_(num_points) {}
  torch::Tensor embed(const torch::Tensor& clouds, const std::vector<so3::Quat>& rotations) override;
  int num_points() const override { return num_points_; }
  int dim() const override { return 9; }
  json describe() const override {
    return {{"type", "analytic"}, {"function", "scale * vec(R)"}, {"scale", scale_}};
  }

 private:
  double scale_;
  int num_points_;
};

/// The embeddings (M, D) of `base` rotated by each of `rotations` (about the origin of the
/// object frame), computed in batches of `batch_size` clouds.
Eigen::MatrixXd embed_rotations(Embedder& embedder, const PointCloud& base,
                                const std::vector<so3::Quat>& rotations, int batch_size = 64);

/// Embeddings (M, D) of arbitrary clouds (each with num_points() points) and their rotations.
Eigen::MatrixXd embed_clouds(Embedder& embedder, const std::vector<PointCloud>& clouds,
                             const std::vector<so3::Quat>& rotations, int batch_size = 64);

/// The rotation of `degrees` about axis 0 = X, 1 = Y, 2 = Z.
so3::Quat axis_rotation(int axis, double degrees);
/// "X", "Y", "Z".
const char* axis_name(int axis);

/// Angles lo, lo + step, ... up to hi (inclusive within 1e-9). Throws ConfigError(field) when
/// step <= 0 or hi < lo.
std::vector<double> angle_grid(double lo, double hi, double step, const std::string& field);

}  // namespace reorient::diagnostics
