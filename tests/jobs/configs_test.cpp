// Every preset in configs/ is a valid spec of a registered kind.
#include <gtest/gtest.h>

#include <filesystem>

#include "engine/core/fs.h"
#include "engine/jobs/registry.h"

namespace reorient {
namespace {

TEST(Configs, EveryPresetValidates) {
  const std::filesystem::path dir = std::filesystem::path(REORIENT_SOURCE_DIR) / "configs";
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    ++n;
    SCOPED_TRACE(e.path().filename().string());
    json spec;
    ASSERT_NO_THROW(spec = json::parse(read_file(e.path())));
    try {
      builtin_registry().validate(spec);
    } catch (const ConfigError& err) {
      ADD_FAILURE() << err.what();
    }
  }
  EXPECT_GE(n, 3);
}

}  // namespace
}  // namespace reorient
