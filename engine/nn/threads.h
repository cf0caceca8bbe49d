// Torch's intra-op thread count. Debian's libtorch starts with one OpenMP thread on this class
// of machine (omp_get_max_threads() == 1 although two cores are online), so every job sets it.
#pragma once

#include <ATen/Parallel.h>

#include <algorithm>
#include <thread>

namespace reorient::nn {

/// requested > 0: that many threads; 0: every core of the machine. Returns the count set.
inline int set_torch_threads(int requested) {
  const int n = requested > 0 ? requested
                              : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  at::set_num_threads(n);
  return n;
}

}  // namespace reorient::nn
