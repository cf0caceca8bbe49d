#include "engine/nn/threads.h"

#include <gtest/gtest.h>

#include <mutex>
#include <set>

namespace reorient::nn {
namespace {

// at::parallel_for is a header template that runs its body serially unless the file including
// it is compiled with OpenMP (ATen/ParallelOpenMP.h tests _OPENMP); the project's own kernels
// (FPS, ball query, the fused MLP kernels, the pair sampler) rely on it really splitting.
TEST(TorchThreads, ParallelForInOurCodeRunsOnTwoThreads) {
  const int saved = at::get_num_threads();
  ASSERT_EQ(set_torch_threads(2), 2);
  ASSERT_EQ(at::get_num_threads(), 2);
  std::set<int> seen;
  std::mutex m;
  at::parallel_for(0, 2, 1, [&](int64_t, int64_t) {
    std::lock_guard<std::mutex> lock(m);
    seen.insert(at::get_thread_num());
  });
  at::set_num_threads(saved);
  EXPECT_EQ(seen, (std::set<int>{0, 1}));
}

}  // namespace
}  // namespace reorient::nn
