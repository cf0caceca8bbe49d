#include "engine/diagnostics/embedder.h"

#include <cmath>
#include <cstring>

#include "engine/core/error.h"
#include "engine/core/numbers.h"
#include "engine/learn/checkpoint.h"

namespace reorient::diagnostics {

EncoderEmbedder::EncoderEmbedder(nn::PointNet2Encoder model, json info, int batch_size)
    : model_(std::move(model)), info_(std::move(info)), batch_size_(std::max(1, batch_size)) {
  model_->eval();
}

std::unique_ptr<EncoderEmbedder> EncoderEmbedder::from_checkpoint(const std::filesystem::path& path,
                                                                  int batch_size) {
  nn::PointNet2Encoder model = learn::load_encoder(path);
  const nn::EncoderConfig arch = model->config();
  json info = {{"type", "encoder"}, {"checkpoint", path.string()}, {"trained", true},
               {"embedding_dim", arch.embedding_dim}, {"num_points", arch.num_points}};
  return std::make_unique<EncoderEmbedder>(std::move(model), std::move(info), batch_size);
}

std::unique_ptr<EncoderEmbedder> EncoderEmbedder::untrained(Preset preset,
                                                            std::uint64_t seed, int batch_size) {
  const nn::EncoderConfig arch = nn::encoder_preset(preset);
  torch::manual_seed(seed);
  nn::PointNet2Encoder model(arch, "config.encoder");
  json info = {{"type", "encoder"}, {"preset", enum_name(preset)}, {"trained", false}, {"seed", seed},
               {"embedding_dim", arch.embedding_dim}, {"num_points", arch.num_points}};
  return std::make_unique<EncoderEmbedder>(std::move(model), std::move(info), batch_size);
}

torch::Tensor EncoderEmbedder::embed(const torch::Tensor& clouds, const std::vector<so3::Quat>&) {
  torch::NoGradGuard no_grad;
  model_->eval();
  return nn::embed_clouds(model_, clouds, batch_size_).to(torch::kFloat32).contiguous();
}

StudentEmbedder::StudentEmbedder(learn::StudentPolicy student, int rows, json info, int batch_size)
    : student_(std::move(student)), rows_(rows), info_(std::move(info)),
      batch_size_(std::max(1, batch_size)) {
  if (rows_ < 1) throw RunError("a student embedder needs its rows per cloud block (> 0)");
}

std::unique_ptr<StudentEmbedder> StudentEmbedder::from_checkpoint(const std::filesystem::path& path,
                                                                  int batch_size) {
  json meta;
  learn::StudentPolicy student = learn::load_student(path, &meta);
  const int rows = meta.value("vision", json::object()).value("num_points", 0);
  json info = {{"type", "student"}, {"checkpoint", path.string()}, {"trained", true},
               {"embedding_dim", student->config().descriptor_dim()}, {"num_points", rows},
               {"teacher_checkpoint", meta.value("teacher_checkpoint", std::string())}};
  return std::make_unique<StudentEmbedder>(std::move(student), rows, std::move(info), batch_size);
}

torch::Tensor StudentEmbedder::embed(const torch::Tensor& clouds,
                                     const std::vector<so3::Quat>& rotations) {
  REORIENT_CHECK(static_cast<std::int64_t>(rotations.size()) == clouds.size(0),
                 "one rotation per cloud");
  torch::NoGradGuard no_grad;
  const std::int64_t B = clouds.size(0);
  // The goal block: each cloud rotated back to the identity (R^T applied to its xyz rows).
  torch::Tensor back = torch::empty({B, 3, 3});
  auto a = back.accessor<float, 3>();
  for (std::int64_t b = 0; b < B; ++b) {
    const Eigen::Matrix3d R = rotations[b].normalized().toRotationMatrix();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) a[b][r][c] = static_cast<float>(R(r, c));  // x R = (R^T x)^T
  }
  const torch::Tensor xyz = clouds.narrow(2, 0, 3).to(torch::kFloat32);
  const auto& off = student_->config().goal_offset;
  const torch::Tensor shift =
      torch::tensor({float(off[0]), float(off[1]), float(off[2])}).view({1, 1, 3});
  const torch::Tensor goal =
      torch::cat({torch::bmm(xyz, back) + shift, clouds.narrow(2, 3, 3).to(torch::kFloat32)}, 2);
  const torch::Tensor fused = torch::cat({clouds.to(torch::kFloat32), goal}, 1);
  const torch::Tensor mask = torch::ones({B, fused.size(1)}, torch::kUInt8);
  std::vector<torch::Tensor> out;
  for (std::int64_t s = 0; s < B; s += batch_size_) {
    const std::int64_t n = std::min<std::int64_t>(batch_size_, B - s);
    out.push_back(student_->descriptor(fused.narrow(0, s, n), mask.narrow(0, s, n)));
  }
  return torch::cat(out).contiguous();
}

torch::Tensor AnalyticEmbedder::embed(const torch::Tensor& clouds,
                                      const std::vector<so3::Quat>& rotations) {
  REORIENT_CHECK(static_cast<std::int64_t>(rotations.size()) == clouds.size(0),
                 "one rotation per cloud");
  torch::Tensor z = torch::empty({static_cast<std::int64_t>(rotations.size()), 9});
  auto a = z.accessor<float, 2>();
  for (std::size_t i = 0; i < rotations.size(); ++i) {
    const Eigen::Matrix3d R = rotations[i].normalized().toRotationMatrix();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) a[i][r * 3 + c] = static_cast<float>(scale_ * R(r, c));
  }
  return z;
}

Eigen::MatrixXd embed_clouds(Embedder& embedder, const std::vector<PointCloud>& clouds,
                             const std::vector<so3::Quat>& rotations, int batch_size) {
  REORIENT_CHECK(clouds.size() == rotations.size(), "one rotation per cloud");
  const std::int64_t n = embedder.num_points();
  Eigen::MatrixXd out(static_cast<Eigen::Index>(clouds.size()), embedder.dim());
  batch_size = std::max(1, batch_size);
  for (std::size_t s = 0; s < clouds.size(); s += batch_size) {
    const std::size_t e = std::min(clouds.size(), s + batch_size);
    torch::Tensor t = torch::empty({static_cast<std::int64_t>(e - s), n, PointCloud::kStride});
    float* dst = t.data_ptr<float>();
    for (std::size_t i = s; i < e; ++i) {
      if (static_cast<std::int64_t>(clouds[i].size()) != n)
        throw RunError("cloud has " + std::to_string(clouds[i].size()) +
                       " points, the embedder reads " + std::to_string(n));
      std::memcpy(dst + (i - s) * n * PointCloud::kStride, clouds[i].data(),
                  sizeof(float) * n * PointCloud::kStride);
    }
    const std::vector<so3::Quat> rots(rotations.begin() + s, rotations.begin() + e);
    const torch::Tensor z = embedder.embed(t, rots).to(torch::kFloat64).contiguous();
    if (z.dim() != 2 || z.size(0) != static_cast<std::int64_t>(e - s) || z.size(1) != embedder.dim())
      throw RunError("embedder returned a tensor of the wrong shape");
    const double* zp = z.data_ptr<double>();
    for (std::size_t i = s; i < e; ++i)
      for (int d = 0; d < embedder.dim(); ++d) out(i, d) = zp[(i - s) * embedder.dim() + d];
  }
  if (!out.allFinite()) throw RunError("embedder produced non-finite embeddings");
  return out;
}

Eigen::MatrixXd embed_rotations(Embedder& embedder, const PointCloud& base,
                                const std::vector<so3::Quat>& rotations, int batch_size) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rotations.size()), embedder.dim());
  batch_size = std::max(1, batch_size);
  for (std::size_t s = 0; s < rotations.size(); s += batch_size) {
    const std::size_t e = std::min(rotations.size(), s + batch_size);
    std::vector<PointCloud> clouds;
    std::vector<so3::Quat> rots(rotations.begin() + s, rotations.begin() + e);
    for (const auto& q : rots) {
      clouds.push_back(base);
      rotate(&clouds.back(), q);
    }
    out.middleRows(s, e - s) = embed_clouds(embedder, clouds, rots, batch_size);
  }
  return out;
}

so3::Quat axis_rotation(int axis, double degrees) {
  REORIENT_CHECK(axis >= 0 && axis < 3, "axis is 0, 1 or 2");
  return so3::from_axis_angle(Eigen::Vector3d::Unit(axis), degrees * kPi / 180.0);
}

const char* axis_name(int axis) {
  static const char* kNames[] = {"X", "Y", "Z"};
  REORIENT_CHECK(axis >= 0 && axis < 3, "axis is 0, 1 or 2");
  return kNames[axis];
}

std::vector<double> angle_grid(double lo, double hi, double step, const std::string& field) {
  if (!(step > 0)) throw ConfigError(field + ".step_degrees", "must be > 0");
  if (hi < lo) throw ConfigError(field + ".max_degrees", "must be >= the first angle");
  std::vector<double> out;
  for (int i = 0;; ++i) {
    const double a = lo + i * step;
    if (a > hi + 1e-9) break;
    out.push_back(a);
  }
  return out;
}

}  // namespace reorient::diagnostics
