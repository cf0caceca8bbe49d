// The precompiled header of the engine modules that use libtorch (CMakeLists.txt): most of
// their files include libtorch's headers, directly or through engine headers, and parsing them
// was most of each file's compile time. Only headers that change with a Debian upgrade belong
// here; the project's own headers stay out (a change to one would rebuild every module).
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>
