// Job kinds of the renderer:
//  * `dataset.render`: library objects at uniformly random orientations in the rig, occluded
//    by capsules/boxes between the cameras and the object or held by the simulated Shadow Hand
//    (OccluderConfig below); stores the fused partial clouds + orientations and positions
//    (artifacts/rendered_clouds.bin, format below) and publishes a lit frame of the first sample.
//  * `encoder.finetune`: fine-tunes an encoder checkpoint written by encoder.train on pairs of
//    rendered clouds of the same object (metric loss, Adam, linear warm-up + cosine), and reports
//    the Pearson correlation of latent distance vs geodesic angle on held-out rendered pairs
//    before and after.
//
// rendered_clouds.bin (little-endian):
//   char[8] "RRCLOUD1"; u32 num_samples; u32 num_points N; u32 num_objects;
//   num_objects x (u32 length, bytes name);
//   num_samples x (u32 object index; u32 visible rows; f64[4] orientation wxyz (object -> world);
//                  f32[3] object position (m); f32[N*6] cloud x y z r g b (world frame, rows
//                  [0, visible) rendered points, the rest padding); u8[N] validity mask).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "engine/assets/objects.h"
#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/geometry/point_cloud.h"
#include "engine/render/camera.h"
#include "engine/render/frames.h"
#include "engine/render/observation.h"

namespace reorient {

class JobRegistry;

struct RenderedSample {
  int object = 0;
  std::size_t visible = 0;
  so3::Quat orientation = so3::Quat::Identity();
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  PointCloud cloud;
  std::vector<std::uint8_t> mask;
};

struct RenderedDataset {
  std::vector<std::string> objects;
  std::size_t num_points = 0;
  std::vector<RenderedSample> samples;
};

/// Atomic write / read of the format above. Throws RunError naming the file on a bad file.
void write_rendered_dataset(const std::filesystem::path& path, const RenderedDataset& data);
RenderedDataset read_rendered_dataset(const std::filesystem::path& path);

/// What hides parts of the object. "primitives": capsules and boxes between the cameras and
/// the object. "hand": the simulated Shadow Hand holding it after `hand_settle_steps` policy
/// steps of random joint targets in [-r, r] (engine/jobs/hand_scenes.h), with the task's in-hand
/// point p_ref at the rig target; samples then store where the object came to rest.
struct OccluderConfig {
  std::string kind = "primitives";
  int count = 3;              ///< primitives per sample
  double min_radius = 0.008;  ///< capsule radius / box half-width (m)
  double max_radius = 0.014;
  double distance = 0.07;  ///< from the object centre (m)
  int hand_settle_steps = 30;
  double hand_action_range = 0.6;

  template <class V>
  void visit(V& v) {
    v("kind", kind, "\"primitives\" (capsules and boxes) or \"hand\" (the simulated Shadow Hand)",
      Rule().one_of({"primitives", "hand"}));
    v("count", count, "primitives: occluders per sample (segment = hand)", Rule().ge(0).le(16));
    v("min_radius", min_radius, "primitives: smallest occluder radius (m)", Rule().gt(0));
    v("max_radius", max_radius, "primitives: largest occluder radius (m)", Rule().gt(0));
    v("distance", distance, "primitives: distance from the object centre (m)", Rule().gt(0));
    v("hand_settle_steps", hand_settle_steps,
      "hand: policy steps (1/60 s) of random hand motion before a sample", Rule().ge(1).le(600));
    v("hand_action_range", hand_action_range,
      "hand: the random actions' range r, uniform in [-r, r] per joint", Rule().gt(0).le(1));
  }
};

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

struct EncoderFinetuneConfig {
  std::string checkpoint;
  std::string dataset;
  int epochs = 4;
  int pairs_per_epoch = 256;
  int batch_pairs = 8;
  double lr = 1e-3;
  int warmup_steps = 4;
  double holdout_fraction = 0.25;
  int eval_pairs = 128;
  std::uint64_t seed = 0;
  int threads = 0;

  template <class V>
  void visit(V& v) {
    v("checkpoint", checkpoint, "encoder checkpoint (.pt written by encoder.train)",
      Rule().non_empty());
    v("dataset", dataset, "rendered_clouds.bin written by dataset.render", Rule().non_empty());
    v("epochs", epochs, "epochs over the training pairs", Rule().ge(1));
    v("pairs_per_epoch", pairs_per_epoch, "pairs of the same object per epoch", Rule().ge(1));
    v("batch_pairs", batch_pairs, "pairs per optimiser step", Rule().ge(1));
    v("lr", lr, "Adam learning rate (no weight decay)", Rule().gt(0));
    v("warmup_steps", warmup_steps, "linear warm-up steps before cosine annealing", Rule().ge(0));
    v("holdout_fraction", holdout_fraction, "samples per object held out for evaluation",
      Rule().gt(0).lt(1));
    v("eval_pairs", eval_pairs, "held-out pairs of the before/after evaluation", Rule().ge(4));
    v("seed", seed, "random seed");
    v("threads", threads, "torch threads (0 = all cores)", Rule().ge(0));
  }
};

void run_dataset_render(const DatasetRenderConfig& config, RunContext& ctx);
void run_encoder_finetune(const EncoderFinetuneConfig& config, RunContext& ctx);

void register_render_kinds(JobRegistry* registry);

}  // namespace reorient
