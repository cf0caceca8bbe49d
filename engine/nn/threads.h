// Torch's intra-op thread count. Debian's libtorch starts with one OpenMP thread on this class
// of machine (omp_get_max_threads() == 1 although two cores are online), so every job sets it.
#pragma once

#include <ATen/Parallel.h>
#include <dlfcn.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <thread>

namespace reorient::nn {

/// Threads of OpenBLAS's own pool, when the BLAS behind torch is OpenBLAS (found with dlsym;
/// nothing happens with another BLAS). Returns whether it was OpenBLAS.
inline bool set_blas_threads(int n) {
  using SetThreads = void (*)(int);
  auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (set == nullptr) return false;
  set(n);
  return true;
}

/// requested > 0: that many threads; 0: every core of the machine. Returns the count set.
/// OpenBLAS is given ONE thread: its pthread pool spins in sched_yield between calls and fights
/// torch's OpenMP pool for the cores (measured on the 2-core machine, small-preset training
/// step, batch 64, two torch threads: 0.38 s with both pools, 0.25 s with OpenBLAS on one
/// thread). An OPENBLAS_NUM_THREADS in the environment is respected (e.g. for a large GEMM-bound
/// model on a many-core machine).
inline int set_torch_threads(int requested) {
  const int n = requested > 0 ? requested
                              : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  at::set_num_threads(n);
  if (std::getenv("OPENBLAS_NUM_THREADS") == nullptr) set_blas_threads(1);
  return n;
}

/// body(i) for i in [0, n) on torch's threads, each thread taking the next index when it is
/// done (at::parallel_for splits a range into equal blocks up front, which leaves a thread idle
/// at the end of a step when items cost unequal amounts: clouds with more neighbours in reach,
/// views with more of the hand in front). What body(i) computes must not depend on the thread.
template <typename F>
void parallel_for_dynamic(std::int64_t n, const F& body) {
  if (n <= 0) return;
  const std::int64_t workers = std::min<std::int64_t>(n, at::get_num_threads());
  if (workers <= 1 || at::in_parallel_region()) {
    for (std::int64_t i = 0; i < n; ++i) body(i);
    return;
  }
  std::atomic<std::int64_t> next{0};
  at::parallel_for(0, workers, 1, [&](std::int64_t, std::int64_t) {
    for (std::int64_t i; (i = next.fetch_add(1, std::memory_order_relaxed)) < n;) body(i);
  });
}

}  // namespace reorient::nn
