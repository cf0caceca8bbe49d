// Weight interop with PyTorch: the state_dict reorient exports loads into the pure-PyTorch
// model of bench/encoder_baseline.py, which then computes the same embeddings.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "engine/core/fs.h"
#include "engine/learn/checkpoint.h"
#include "engine/nn/encoder.h"

namespace reorient::learn {
namespace {

namespace fs = std::filesystem;

bool python_torch_available() {
  return std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;
}

TEST(Interop, PyTorchLoadsTheExportedWeightsAndAgrees) {
  if (!python_torch_available())
    GTEST_SKIP() << "Debian's python3-torch is not installed (scripts/setup.sh installs it)";
  const fs::path dir = fs::temp_directory_path() / ("reorient_interop_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);

  torch::manual_seed(3);
  nn::EncoderConfig cfg;
  cfg.num_points = 96;
  cfg.stages = {{0.5, 0.4, 12, {6, 16, 24}}, {0.5, 0.9, 12, {27, 32, 48}}};
  cfg.head = {32, 16};
  cfg.embedding_dim = 16;
  nn::PointNet2Encoder model(cfg);
  // A few training-mode passes so the BatchNorm running statistics are not the defaults.
  {
    torch::NoGradGuard g;
    for (int i = 0; i < 3; ++i) model->forward(torch::rand({8, 96, 6}));
  }
  model->eval();
  const torch::Tensor x = torch::rand({5, 96, 6});
  torch::Tensor z;
  {
    torch::NoGradGuard g;
    z = model->forward(x).contiguous();
  }
  export_state_dict(dir / "sd.pt", *model);
  write_file_atomic(dir / "arch.json", config::to_json(cfg).dump());
  const std::vector<char> xb = torch::pickle_save(x);
  write_file_atomic(dir / "x.pt", std::string_view(xb.data(), xb.size()));

  const std::string cmd = std::string("/usr/bin/python3 ") + REORIENT_SOURCE_DIR +
                          "/bench/encoder_baseline.py check --arch " + (dir / "arch.json").string() +
                          " --state " + (dir / "sd.pt").string() + " --input " +
                          (dir / "x.pt").string() + " --output " + (dir / "z.pt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const std::string raw = read_file(dir / "z.pt.f32");
  ASSERT_EQ(raw.size(), static_cast<std::size_t>(z.numel()) * sizeof(float));
  const torch::Tensor zp =
      torch::from_blob(const_cast<char*>(raw.data()), z.sizes(), torch::kFloat32).clone();
  EXPECT_TRUE(torch::allclose(z, zp, 1e-4, 1e-5))
      << "max difference " << (z - zp).abs().max().item<float>();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace reorient::learn
