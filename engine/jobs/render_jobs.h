// The job kind of the renderer, `dataset.render`: library objects at uniformly random
// orientations in the rig, occluded by capsules/boxes between the cameras and the object or held
// by the simulated Shadow Hand (engine/scene/object_scenes.h); stores the fused partial clouds +
// orientations and positions (artifacts/rendered_clouds.bin, engine/geometry/rendered_dataset.h)
// and publishes a lit frame of the first sample.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/geometry/rendered_dataset.h"
#include "engine/render/camera.h"
#include "engine/render/frames.h"
#include "engine/render/observation.h"
#include "engine/scene/object_scenes.h"

namespace reorient {

class JobRegistry;

struct DatasetRenderConfig {
  std::vector<std::string> objects = {"peach", "pear", "rubiks_cube", "tuna_can"};
  int samples_per_object = 64;
  int batch_envs = 32;
  std::uint64_t seed = 0;
  render::CameraRigConfig rig;
  render::ObservationConfig observation;
  OccluderConfig occluders;
  render::ViewerConfig viewer;

  template <class V>
  void visit(V& v) {
    v("objects", objects, "library objects", Rule().non_empty().one_of(object_names()));
    v("samples_per_object", samples_per_object, "random orientations per object", Rule().ge(1));
    v("batch_envs", batch_envs, "samples rendered per batch", Rule().ge(1).le(1024));
    v("seed", seed, "random seed");
    v("rig", rig, "the three RGB-D cameras");
    v("observation", observation, "point counts, jitter, shuffling");
    v("occluders", occluders, "what hides parts of the object: primitives or the simulated hand");
    v("viewer", viewer, "the frame published for people");
  }
  void validate(const std::string& path) const { rig.validate(path + ".rig"); }
};

void run_dataset_render(const DatasetRenderConfig& config, RunContext& ctx);

void register_render_kinds(JobRegistry* registry);

}  // namespace reorient
