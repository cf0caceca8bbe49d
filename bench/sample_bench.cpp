#include <string>

#include "bench/benchmarks.h"
#include "engine/assets/objects.h"
#include "engine/geometry/mesh.h"

namespace reorient::bench {

int bench_sample(const std::vector<std::string>& args) {
  std::size_t points = 1024;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--points" && i + 1 < args.size()) {
      points = std::stoul(args[++i]);
    } else {
      std::fprintf(stderr, "bench sample: unknown argument %s\n", args[i].c_str());
      return 2;
    }
  }
  for (const auto& name : object_names()) {
    const ObjectModel& obj = library_object(name);
    Rng rng(1);
    const double s = time_per_call([&] { sample_surface(obj.mesh, points, rng); }, 0.3);
    emit("sample", json{{"object", name}, {"faces", obj.mesh.num_faces()}, {"points", points},
                        {"clouds_per_s", 1.0 / s}, {"points_per_s", points / s}});
  }
  return 0;
}

}  // namespace reorient::bench
