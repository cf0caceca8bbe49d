// Fuzz target: the PLY point-cloud reader (engine/geometry/ply.h) on untrusted files. A file it
// cannot read must end in a std::runtime_error (or std::invalid_argument) that names it.
#include <stdexcept>

#include "engine/geometry/ply.h"
#include "fuzz/fuzz_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = reorient::fuzz::input_file("in.ply", data, size);
  try {
    const reorient::PointCloud cloud = reorient::read_ply(path);
    (void)cloud;
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
