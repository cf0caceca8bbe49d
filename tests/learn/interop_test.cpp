// Weight interop with PyTorch: the state_dict reorient exports loads into the pure-PyTorch
// model of bench/encoder_baseline.py, which then computes the same embeddings. And reorient's
// own checkpoints: a file of another architecture or a damaged header is refused on load.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "engine/core/error.h"
#include "engine/core/fs.h"
#include "engine/learn/checkpoint.h"
#include "engine/nn/encoder.h"

namespace reorient::learn {
namespace {

namespace fs = std::filesystem;

bool python_torch_available() {
  return std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") == 0;
}

// libtorch's Module::load takes a stored tensor of any shape; load_checkpoint must not.
TEST(Checkpoint, AnotherArchitectureOrADamagedHeaderIsRefusedNamingTheFile) {
  const fs::path dir = fs::temp_directory_path() / ("reorient_ckpt_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  torch::nn::Linear wide(4, 8), narrow(4, 3);
  torch::optim::Adam opt_wide(wide->parameters(), torch::optim::AdamOptions(1e-3));
  wide->forward(torch::randn({2, 4})).sum().backward();
  opt_wide.step();
  save_checkpoint(dir / "wide.pt", *wide, &opt_wide, {{"iteration", 1}});
  // Same architecture: loads, parameters equal, the optimiser resumes.
  torch::nn::Linear same(4, 8);
  torch::optim::Adam opt_same(same->parameters(), torch::optim::AdamOptions(1e-3));
  EXPECT_EQ(load_checkpoint(dir / "wide.pt", *same, &opt_same)["iteration"], 1);
  EXPECT_TRUE(torch::equal(same->weight, wide->weight));
  same->forward(torch::randn({2, 4})).sum().backward();
  opt_same.step();
  // Another shape: refused with the parameter and both shapes named.
  try {
    load_checkpoint(dir / "wide.pt", *narrow, nullptr);
    ADD_FAILURE() << "a [8, 4] weight loaded into a [3, 4] model";
  } catch (const RunError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("wide.pt"), std::string::npos) << m;
    EXPECT_NE(m.find("weight"), std::string::npos) << m;
    EXPECT_NE(m.find("[8, 4]"), std::string::npos) << m;
    EXPECT_NE(m.find("[3, 4]"), std::string::npos) << m;
  }
  // Parameters that fit but an optimiser state that does not (a hand-made mismatch: the moments
  // of a 3-wide model stored under the 8-wide model's parameters).
  torch::nn::Linear also_narrow(4, 3);
  torch::optim::Adam opt_narrow(also_narrow->parameters(), torch::optim::AdamOptions(1e-3));
  also_narrow->forward(torch::randn({2, 4})).sum().backward();
  opt_narrow.step();
  {
    torch::serialize::OutputArchive archive, model_archive, opt_archive;
    wide->save(model_archive);
    opt_narrow.save(opt_archive);
    archive.write("model", model_archive);
    archive.write("optimizer", opt_archive);
    archive.write("meta", c10::IValue(std::string("{}")));
    archive.save_to((dir / "mixed.pt").string());
  }
  torch::nn::Linear target(4, 8);
  torch::optim::Adam opt_target(target->parameters(), torch::optim::AdamOptions(1e-3));
  EXPECT_THROW(load_checkpoint(dir / "mixed.pt", *target, &opt_target), RunError);
  // A header that is not JSON.
  {
    torch::serialize::OutputArchive archive, model_archive;
    wide->save(model_archive);
    archive.write("model", model_archive);
    archive.write("meta", c10::IValue(std::string("{not json")));
    archive.save_to((dir / "bad_meta.pt").string());
  }
  EXPECT_THROW(read_checkpoint_meta(dir / "bad_meta.pt"), RunError);
  fs::remove_all(dir);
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
