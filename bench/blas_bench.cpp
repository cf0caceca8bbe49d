#include <torch/torch.h>

#include <sstream>
#include <thread>

#include "bench/benchmarks.h"

namespace reorient::bench {

int bench_blas(const std::vector<std::string>& args) {
  std::vector<int> sizes = {256, 512, 1024};
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--sizes" && i + 1 < args.size()) {
      sizes = int_list(args[++i]);
    } else {
      std::fprintf(stderr, "bench blas: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  torch::NoGradGuard no_grad;
  const int max_threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  for (int threads = 1; threads <= max_threads; threads *= 2) {
    at::set_num_threads(threads);
    for (int n : sizes) {
      auto a = torch::randn({n, n});
      auto b = torch::randn({n, n});
      auto c = torch::empty({n, n});
      const double s = time_per_call([&] { torch::mm_out(c, a, b); });
      emit("blas", json{{"op", "sgemm"}, {"n", n}, {"threads", threads},
                        {"seconds", s}, {"gflops", 2.0 * n * n * n / s / 1e9}});
    }
    if (threads == max_threads) break;
    if (threads * 2 > max_threads) threads = max_threads / 2;
  }
  at::set_num_threads(max_threads);
  return 0;
}

}  // namespace reorient::bench
