// reorient bench encoder: training and inference clouds/s of the PointNet++ encoder, against a
// pure-PyTorch model of the same architecture (bench/encoder_baseline.py, Debian's python3-torch)
// measured in the same run, with stock glibc malloc and with the tuned allocator
// (engine/core/alloc.h) on both sides.
#include <torch/torch.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "bench/benchmarks.h"
#include "engine/core/fs.h"
#include "engine/nn/encoder.h"
#include "engine/nn/metric_loss.h"
#include "engine/nn/threads.h"

namespace reorient::bench {
namespace {

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) out.push_back(std::stoi(tok));
  return out;
}

std::vector<std::string> parse_words(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) out.push_back(tok);
  return out;
}

/// Seconds per training step on `batch` clouds (batch/2 pairs through the metric loss) or per
/// inference call.
double time_cpp(const nn::EncoderConfig& cfg, int batch, bool train, double seconds) {
  torch::manual_seed(0);
  nn::PointNet2Encoder model(cfg);
  torch::optim::Adam opt(model->parameters(), 1e-3);
  const auto x = torch::rand({batch, cfg.num_points, cfg.in_channels});
  const int half = std::max(1, batch / 2);
  const auto angle = torch::rand({half}) * M_PI;
  return time_per_call(
      [&] {
        if (train) {
          model->train();
          const auto z = model->forward(x);
          const auto loss = batch >= 2 ? nn::metric_loss(z.slice(0, 0, half), z.slice(0, half, 2 * half), angle)
                                       : z.pow(2).mean();
          opt.zero_grad();
          loss.backward();
          opt.step();
        } else {
          torch::NoGradGuard g;
          model->eval();
          model->forward(x);
        }
      },
      seconds, 2);
}

/// Runs the PyTorch baseline in a child process; returns seconds per call or -1.
double time_pytorch(const std::filesystem::path& arch, int batch, bool train, double seconds,
                    bool tuned_malloc) {
  // The baseline gets the BLAS threading the C++ side runs with (nn::set_torch_threads gives
  // OpenBLAS one thread unless OPENBLAS_NUM_THREADS says otherwise): its fastest setting here.
  const char* blas_env = std::getenv("OPENBLAS_NUM_THREADS");
  std::string cmd = "OPENBLAS_NUM_THREADS=" + std::string(blas_env ? blas_env : "1") + " ";
  if (tuned_malloc)
    cmd += "GLIBC_TUNABLES=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1073741824:"
           "glibc.malloc.top_pad=67108864 ";
  cmd += "/usr/bin/python3 " + std::string(REORIENT_SOURCE_DIR) + "/bench/encoder_baseline.py bench --arch " +
         arch.string() + " --mode " + (train ? "train" : "infer") + " --batch " + std::to_string(batch) +
         " --seconds " + std::to_string(seconds) + " --threads " +
         std::to_string(at::get_num_threads()) + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  std::string out;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  if (pclose(p) != 0) return -1;
  try {
    return json::parse(out)["seconds_per_call"].get<double>();
  } catch (...) {
    return -1;
  }
}

/// The machine's sgemm rate: a 1024² GEMM with OpenBLAS given every core for the measurement
/// (the encoder itself keeps OpenBLAS on one thread and splits rows over torch's threads).
double sgemm_gflops(int threads) {
  torch::NoGradGuard g;
  const int n = 1024;
  auto a = torch::randn({n, n}), b = torch::randn({n, n}), c = torch::empty({n, n});
  nn::set_blas_threads(threads);
  const double s = time_per_call([&] { torch::mm_out(c, a, b); }, 0.5);
  if (std::getenv("OPENBLAS_NUM_THREADS") == nullptr) nn::set_blas_threads(1);
  return 2.0 * n * n * n / s / 1e9;
}

}  // namespace

int bench_encoder(const std::vector<std::string>& args) {
  std::vector<std::string> presets = {"small", "paper"};
  std::vector<int> batches_small = {1, 2, 4, 8, 16, 32, 64};
  std::vector<int> batches_paper = {1, 4, 16};
  double seconds = 1.0;
  int repeats = 3;
  bool baseline = true;
  std::vector<std::string> modes = {"train", "infer"};
  for (std::size_t i = 0; i < args.size(); ++i) {
    auto next = [&]() -> std::string {
      if (i + 1 >= args.size()) throw std::invalid_argument(args[i] + " needs a value");
      return args[++i];
    };
    if (args[i] == "--presets") presets = parse_words(next());
    else if (args[i] == "--batches") batches_small = batches_paper = parse_list(next());
    else if (args[i] == "--seconds") seconds = std::stod(next());
    else if (args[i] == "--repeats") repeats = std::max(1, std::stoi(next()));
    else if (args[i] == "--modes") modes = parse_words(next());
    else if (args[i] == "--no-baseline") baseline = false;
    else {
      std::fprintf(stderr, "bench encoder: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  const bool tuned = std::getenv("REORIENT_STOCK_MALLOC") == nullptr;
  const int threads = nn::set_torch_threads(0);
  const double peak = sgemm_gflops(threads);
  emit("encoder", json{{"measure", "sgemm"}, {"n", 1024}, {"threads", threads}, {"gflops", peak}});
  const auto dir = std::filesystem::temp_directory_path() / ("reorient_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  for (const auto& preset : presets) {
    const nn::EncoderConfig cfg = nn::encoder_preset(preset, "--presets");
    const auto arch = dir / (preset + ".json");
    write_file_atomic(arch, config::to_json(cfg).dump());
    const double flop_fwd = 2.0 * static_cast<double>(nn::encoder_macs(cfg));
    for (const auto& mode : modes) {
      const bool train = mode == "train";
      for (int batch : preset == "paper" ? batches_paper : batches_small) {
        if (train && batch < 2) continue;
        // The C++ side and the baselines are timed in turn, `repeats` rounds, and each keeps
        // its fastest round: on a shared VM a round can lose a core to another tenant, and
        // the fastest is the least disturbed.
        double s = 0, ps[2] = {-1, -1};
        for (int r = 0; r < repeats; ++r) {
          const double t = time_cpp(cfg, batch, train, seconds);
          s = r == 0 ? t : std::min(s, t);
          if (!baseline) continue;
          for (int py_tuned = 0; py_tuned < 2; ++py_tuned) {
            const double p = time_pytorch(arch, batch, train, seconds, py_tuned == 1);
            if (p > 0) ps[py_tuned] = ps[py_tuned] > 0 ? std::min(ps[py_tuned], p) : p;
          }
        }
        // FLOPs in the reference's order (encoder_macs: the first layer of a stage applied to
        // every neighbourhood row, which encoder.cpp does not do), so the fraction of sgemm can
        // exceed 1 where that layer dominates (the paper preset's stage 4). Training costs about
        // 3x the forward FLOPs (forward + backward wrt inputs and weights).
        const double gflops = (train ? 3.0 : 1.0) * flop_fwd * batch / s / 1e9;
        json m = {{"preset", preset}, {"mode", mode}, {"batch", batch}, {"threads", threads},
                  {"allocator", tuned ? "tuned" : "stock"}, {"repeats", repeats},
                  {"cpp_clouds_per_s", batch / s}, {"cpp_gflops", gflops},
                  {"fraction_of_sgemm", gflops / peak}};
        if (baseline) {
          for (int py_tuned = 0; py_tuned < 2; ++py_tuned) {
            const std::string key = py_tuned == 1 ? "pytorch_tuned" : "pytorch_stock";
            if (ps[py_tuned] > 0) {
              m[key + "_clouds_per_s"] = batch / ps[py_tuned];
              m["speedup_vs_" + key] = ps[py_tuned] / s;
            } else {
              m[key + "_clouds_per_s"] = nullptr;
            }
          }
        }
        emit("encoder", m);
      }
    }
  }
  std::filesystem::remove_all(dir);
  return 0;
}

}  // namespace reorient::bench
