#include "engine/core/error.h"

#include <cstdio>
#include <cstdlib>

namespace reorient {

void check_failed(const char* expr, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "reorient: internal error at %s:%d: check `%s` failed: %s\n", file, line,
               expr, msg.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace reorient
