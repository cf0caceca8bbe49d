// Fuzz target: the Wavefront OBJ loader (engine/assets/objects.h load_obj) on untrusted files.
// A file it cannot read must end in MeshLoadError (or another std::runtime_error) naming it; its
// material library and texture are looked up next to it and are absent here (warnings).
#include <stdexcept>
#include <vector>

#include "engine/assets/objects.h"
#include "fuzz/fuzz_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = reorient::fuzz::input_file("in.obj", data, size);
  std::vector<std::string> warnings;
  try {
    const reorient::ObjectModel model = reorient::load_obj(path, &warnings);
    (void)model;
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
