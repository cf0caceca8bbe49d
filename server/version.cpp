#include "server/version.h"

#include <torch/version.h>

namespace reorient {

json version_info() {
  json v = json::object();
  v["name"] = "reorient";
  v["version"] = REORIENT_VERSION;
  v["torch"] = TORCH_VERSION;
#ifdef NDEBUG
  v["build_type"] = "release";
#else
  v["build_type"] = "debug";
#endif
  v["compiler"] = __VERSION__;
  return v;
}

}  // namespace reorient
