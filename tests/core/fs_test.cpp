#include "engine/core/fs.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace reorient {
namespace {

TEST(Fs, AtomicWriteCreatesParentsAndReplaces) {
  const auto dir = std::filesystem::temp_directory_path() / "reorient_fs_test";
  std::filesystem::remove_all(dir);
  const auto p = dir / "a" / "b.txt";
  write_file_atomic(p, "first");
  EXPECT_EQ(read_file(p), "first");
  write_file_atomic(p, std::string("x\0y", 3));
  EXPECT_EQ(read_file(p), std::string("x\0y", 3));
  for (const auto& e : std::filesystem::directory_iterator(dir / "a"))
    EXPECT_EQ(e.path().filename(), "b.txt") << "temp file left behind";
  std::filesystem::remove_all(dir);
}

TEST(Fs, ErrorsNameThePath) {
  try {
    read_file("/nonexistent/reorient/file");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/reorient/file"), std::string::npos);
  }
  EXPECT_THROW(write_file_atomic("/proc/reorient_cannot_write", "x"), std::runtime_error);
}

}  // namespace
}  // namespace reorient
