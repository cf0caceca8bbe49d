#include "engine/nn/threads.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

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

// Every index runs exactly once, at one thread or two, and also when called from inside a
// parallel region (then serially); with a slow first item the other thread takes the rest
// instead of waiting for its half (what a static split would give it).
TEST(TorchThreads, DynamicParallelForRunsEveryIndexOnceAndBalances) {
  const int saved = at::get_num_threads();
  for (int threads : {1, 2}) {
    set_torch_threads(threads);
    for (std::int64_t n : {0, 1, 2, 7, 64}) {
      std::vector<std::atomic<int>> hits(static_cast<std::size_t>(n));
      parallel_for_dynamic(n, [&](std::int64_t i) { hits[static_cast<std::size_t>(i)]++; });
      for (std::int64_t i = 0; i < n; ++i)
        EXPECT_EQ(hits[static_cast<std::size_t>(i)].load(), 1) << threads << " threads, n " << n;
    }
  }
  set_torch_threads(2);
  std::vector<int> by(16, -1);
  parallel_for_dynamic(16, [&](std::int64_t i) {
    if (i == 0) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    by[static_cast<std::size_t>(i)] = at::get_thread_num();
  });
  int other = 0;
  for (int t : by) other += t != by[0] ? 1 : 0;
  EXPECT_EQ(other, 15) << "the thread of the slow item took others";
  std::atomic<int> nested{0};
  at::parallel_for(0, 2, 1, [&](std::int64_t, std::int64_t) {
    parallel_for_dynamic(5, [&](std::int64_t) { nested++; });
  });
  EXPECT_EQ(nested.load(), 10);
  at::set_num_threads(saved);
}

}  // namespace
}  // namespace reorient::nn
