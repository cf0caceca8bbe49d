// Small file helpers. Every file reorient writes for a user is written atomically: a temp file
// in the same directory, fsync, rename. A reader never sees half a file.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace reorient {

/// Write `bytes` to `path` atomically (creates parent directories). Throws std::runtime_error
/// naming the path on failure.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

/// The whole file. Throws std::runtime_error naming the path when it cannot be read.
std::string read_file(const std::filesystem::path& path);

}  // namespace reorient
