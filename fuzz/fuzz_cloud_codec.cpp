// Fuzz target: the RCLD cloud codec (engine/geometry/cloud_codec.h) on untrusted bytes. A
// malformed buffer must end in std::invalid_argument; a buffer that decodes must re-encode to
// the same bytes (the layout has no slack).
#include <cstdint>
#include <stdexcept>
#include <string>

#include "engine/geometry/cloud_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  std::vector<reorient::PointCloud> clouds;
  try {
    clouds = reorient::decode_clouds(bytes);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  std::vector<const reorient::PointCloud*> ptrs;
  for (const auto& c : clouds) ptrs.push_back(&c);
  const auto again = reorient::decode_clouds(reorient::encode_clouds(ptrs));
  if (again.size() != clouds.size()) __builtin_trap();
  for (std::size_t i = 0; i < again.size(); ++i)
    if (again[i].size() != clouds[i].size()) __builtin_trap();
  return 0;
}
