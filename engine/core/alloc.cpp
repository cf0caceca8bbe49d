#include "engine/core/alloc.h"

#include <malloc.h>

namespace reorient {

bool tune_allocator_for_training() {
  bool ok = true;
  ok &= mallopt(M_MMAP_MAX, 0) == 1;               // no mmap'ed chunks: freed blocks are reused
  ok &= mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1;   // keep up to 1 GiB of free heap top
  ok &= mallopt(M_TOP_PAD, 64 << 20) == 1;         // grow the heap in large steps
  return ok;
}

}  // namespace reorient
