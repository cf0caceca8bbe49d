#pragma once
#include "engine/core/config.h"
namespace reorient {
/// {"name", "version", "torch", "build_type", ...}: what `reorient version` and GET /api/version
/// say.
json version_info();
}  // namespace reorient
