// The precompiled header of the tests that link libtorch (cmake/ReorientTest.cmake): libtorch's
// and GoogleTest's headers were most of each such test's compile time.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>
