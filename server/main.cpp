#include <cstdlib>

#include "engine/core/alloc.h"
#include "server/cli.h"

int main(int argc, char** argv) {
  // Every reorient process may train or run a model: keep freed memory instead of faulting it
  // back in every step (engine/core/alloc.h).
  // REORIENT_STOCK_MALLOC=1 keeps glibc's defaults (for benchmarks that compare both).
  if (!std::getenv("REORIENT_STOCK_MALLOC")) reorient::tune_allocator_for_training();
  return reorient::cli::main(argc, argv);
}
