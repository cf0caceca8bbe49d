// The readers of PLY and OBJ files take a path: the fuzz input goes to a file of its own
// (in /dev/shm when it exists), rewritten for every input.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

namespace reorient::fuzz {

inline std::filesystem::path input_file(const char* name, const std::uint8_t* data,
                                        std::size_t size) {
  static const std::filesystem::path dir = [] {
    std::error_code ec;
    const std::filesystem::path shm = "/dev/shm";
    return std::filesystem::is_directory(shm, ec) ? shm : std::filesystem::temp_directory_path();
  }();
  const auto path = dir / ("reorient_fuzz_" + std::to_string(::getpid()) + "_" + name);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) __builtin_trap();
  if (size && std::fwrite(data, 1, size, f) != size) __builtin_trap();
  std::fclose(f);
  return path;
}

}  // namespace reorient::fuzz
