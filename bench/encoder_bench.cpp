// reorient bench encoder: training and inference clouds/s of the PointNet++ encoder, against
// pure-PyTorch models of the same architecture (bench/encoder_baseline.py, Debian's
// python3-torch: nn.Linear rows and the usual 1x1 Conv2d on channels-last tensors, which runs
// on oneDNN) measured in the same run with the tuned allocator (engine/core/alloc.h), and the
// roofline of the best GEMM libtorch offers here (OpenBLAS sgemm, oneDNN).
#include <torch/torch.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "bench/benchmarks.h"
#include "engine/core/fs.h"
#include "engine/nn/encoder.h"
#include "engine/core/isa.h"
#include "engine/nn/metric_loss.h"
#include "engine/nn/threads.h"

namespace reorient::bench {
namespace {

/// Seconds per training step on `batch` clouds (batch/2 pairs through the metric loss) or per
/// inference call; `composed` keeps inference on the ATen path (set_fast_inference(false)).
double time_cpp(const nn::EncoderConfig& cfg, int batch, bool train, double seconds,
                bool composed = false) {
  torch::manual_seed(0);
  nn::PointNet2Encoder model(cfg);
  model->set_fast_inference(!composed);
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

/// Runs a variant of the PyTorch baseline in a child process, with the tuned allocator
/// settings; returns seconds per call or -1.
double time_pytorch(const std::filesystem::path& arch, const std::string& variant, int batch,
                    bool train, double seconds) {
  // The baseline gets the BLAS threading the C++ side runs with (nn::set_torch_threads gives
  // OpenBLAS one thread unless OPENBLAS_NUM_THREADS says otherwise): its fastest setting here.
  const char* blas_env = std::getenv("OPENBLAS_NUM_THREADS");
  std::string cmd = "OPENBLAS_NUM_THREADS=" + std::string(blas_env ? blas_env : "1") + " ";
  cmd += "GLIBC_TUNABLES=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1073741824:"
         "glibc.malloc.top_pad=67108864 ";
  cmd += "/usr/bin/python3 " + std::string(REORIENT_SOURCE_DIR) + "/bench/encoder_baseline.py bench --arch " +
         arch.string() + " --variant " + variant + " --mode " + (train ? "train" : "infer") +
         " --batch " + std::to_string(batch) + " --seconds " + std::to_string(seconds) +
         " --threads " + std::to_string(at::get_num_threads()) + " 2>/dev/null";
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

/// The best GEMM rates libtorch offers here, on every core (the roofline of the encoder's
/// multiply-adds): OpenBLAS sgemm (a 1024² product, OpenBLAS given every thread for the
/// measurement) and oneDNN (the same product as a 1×1 convolution of a channels-last tensor,
/// which ATen runs on oneDNN's JIT kernels for this CPU).
struct Roofline {
  double sgemm = 0, onednn = 0;
  double best() const { return std::max(sgemm, onednn); }
};

Roofline roofline(int threads) {
  torch::NoGradGuard g;
  const int n = 1024;
  const double flop = 2.0 * n * n * n;
  Roofline r;
  auto a = torch::randn({n, n}), b = torch::randn({n, n}), c = torch::empty({n, n});
  nn::set_blas_threads(threads);
  r.sgemm = flop / time_per_call([&] { torch::mm_out(c, a, b); }, 0.5) / 1e9;
  if (std::getenv("OPENBLAS_NUM_THREADS") == nullptr) nn::set_blas_threads(1);
  // (R, C) row-major is the channels-last layout of (1, C, R, 1).
  const auto x = a.view({1, n, 1, n}).permute({0, 3, 1, 2});
  const auto w = b.view({n, n, 1, 1});
  r.onednn = flop / time_per_call([&] { torch::conv2d(x, w); }, 0.5) / 1e9;
  return r;
}

}  // namespace

int bench_encoder(const std::vector<std::string>& args) {
  std::vector<std::string> presets = {"small", "paper"};
  std::vector<int> batches_small = {1, 16, 64, 128};
  std::vector<int> batches_paper = {1, 4, 16};
  double seconds = 1.0;
  int repeats = 3;
  bool baseline = true;
  std::vector<std::string> modes = {"train", "infer"};
  std::vector<std::string> variants = {"linear", "conv"};
  for (std::size_t i = 0; i < args.size(); ++i) {
    auto next = [&]() -> std::string {
      if (i + 1 >= args.size()) throw std::invalid_argument(args[i] + " needs a value");
      return args[++i];
    };
    if (args[i] == "--presets") presets = comma_list(next());
    else if (args[i] == "--batches") batches_small = batches_paper = int_list(next());
    else if (args[i] == "--seconds") seconds = std::stod(next());
    else if (args[i] == "--repeats") repeats = std::max(1, std::stoi(next()));
    else if (args[i] == "--modes") modes = comma_list(next());
    else if (args[i] == "--baselines") variants = comma_list(next());
    else if (args[i] == "--no-baseline") baseline = false;
    else {
      std::fprintf(stderr, "bench encoder: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  for (const auto& m : modes)
    if (m != "train" && m != "infer")
      throw std::invalid_argument("--modes: unknown mode '" + m + "' (train, infer)");
  for (const auto& v : variants)
    if (v != "linear" && v != "conv")
      throw std::invalid_argument("--baselines: unknown variant '" + v + "' (linear, conv)");
  const bool tuned = std::getenv("REORIENT_STOCK_MALLOC") == nullptr;
  const int threads = nn::set_torch_threads(0);
  const Roofline roof = roofline(threads);
  emit("encoder", json{{"measure", "roofline"}, {"n", 1024}, {"threads", threads},
                       {"sgemm_gflops", roof.sgemm}, {"onednn_gflops", roof.onednn},
                       {"isa", isa_name(active_isa())}});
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
        // reorient (training: the composed path, the only one with gradients; inference: the
        // engine, and the composed path beside it) and each baseline are timed in turn,
        // `repeats` rounds, each keeping its fastest: on a shared VM a round can lose a core to
        // another tenant, and the fastest is the least disturbed.
        double s = 0, composed = 0;
        std::vector<double> ps(variants.size(), -1);
        for (int r = 0; r < repeats; ++r) {
          const double t = time_cpp(cfg, batch, train, seconds);
          s = r == 0 ? t : std::min(s, t);
          if (!train) {
            const double c = time_cpp(cfg, batch, false, seconds, /*composed=*/true);
            composed = r == 0 ? c : std::min(composed, c);
          }
          if (!baseline) continue;
          for (std::size_t v = 0; v < variants.size(); ++v) {
            const double p = time_pytorch(arch, variants[v], batch, train, seconds);
            if (p > 0) ps[v] = ps[v] > 0 ? std::min(ps[v], p) : p;
          }
        }
        // FLOPs in the reference's order (encoder_macs: the first layer of a stage applied to
        // every neighbourhood row, which reorient does not do), so the fraction of the roofline
        // can exceed 1 where that layer dominates (the paper preset's stage 4). Training costs
        // about 3x the forward FLOPs (forward + backward wrt inputs and weights).
        const double gflops = (train ? 3.0 : 1.0) * flop_fwd * batch / s / 1e9;
        json m = {{"preset", preset}, {"mode", mode}, {"batch", batch}, {"threads", threads},
                  {"allocator", tuned ? "tuned" : "stock"}, {"repeats", repeats},
                  {"cpp_clouds_per_s", batch / s}, {"cpp_gflops", gflops},
                  {"fraction_of_roofline", gflops / roof.best()}};
        if (!train) {
          m["cpp_composed_clouds_per_s"] = batch / composed;
          m["speedup_vs_composed"] = composed / s;
        }
        if (baseline) {
          double best = -1;
          std::string best_name;
          for (std::size_t v = 0; v < variants.size(); ++v) {
            const std::string key = "pytorch_" + variants[v] + "_clouds_per_s";
            m[key] = ps[v] > 0 ? json(batch / ps[v]) : json();
            if (ps[v] > 0 && (best < 0 || ps[v] < best)) {
              best = ps[v];
              best_name = variants[v];
            }
          }
          if (best > 0) {
            m["best_baseline"] = best_name;
            m["speedup_vs_best_baseline"] = best / s;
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
