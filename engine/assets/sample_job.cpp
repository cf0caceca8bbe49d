#include "engine/assets/sample_job.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "engine/assets/preview.h"
#include "engine/geometry/cloud_codec.h"
#include "engine/core/error.h"
#include "engine/geometry/ply.h"
#include "engine/geometry/so3.h"
#include "engine/plot/plot.h"

namespace reorient {
namespace {

json vec_json(const Eigen::Vector3f& v) { return json::array({v.x(), v.y(), v.z()}); }

std::string format_quat(const std::array<double, 4>& q) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "wxyz = (%.3f, %.3f, %.3f, %.3f)", q[0], q[1], q[2], q[3]);
  return buf;
}

}  // namespace

void AssetsSampleConfig::validate(const std::string& path) const {
  if (orientation) {
    double norm2 = 0.0;
    for (double c : *orientation) norm2 += c * c;
    if (!(norm2 > 1e-12))
      throw ConfigError(path + ".orientation", "must be a non-zero quaternion (w, x, y, z)");
  }
}

void run_assets_sample(const AssetsSampleConfig& config, RunContext& ctx) {
  ctx.progress(0.0, "loading the object");
  ObjectModel loaded;
  const ObjectModel* model = nullptr;
  if (config.mesh_path) {
    std::vector<std::string> warnings;
    try {
      loaded = load_obj(*config.mesh_path, &warnings);
    } catch (const MeshLoadError& e) {
      throw RunError(e.what());
    }
    for (const std::string& w : warnings) ctx.log("warning: " + w);
    model = &loaded;
  } else {
    model = &library_object(config.object);
  }
  ctx.log("object " + model->name + ": " + std::to_string(model->mesh.num_faces()) + " faces");

  // Independent streams: the orientation does not change with num_points and vice versa.
  const Rng root(static_cast<std::uint64_t>(config.seed));
  Rng orientation_rng = root.split(1), sample_rng = root.split(2);
  const so3::Quat q = so3::canonical(config.orientation ? so3::from_wxyz(*config.orientation)
                                                        : so3::random_uniform(orientation_rng));
  const std::array<double, 4> wxyz = so3::to_wxyz(q);
  ctx.progress(0.1, "sampling " + std::to_string(config.num_points) + " points");

  PointCloud cloud;
  try {
    cloud = sample_surface(model->mesh, static_cast<std::size_t>(config.num_points), sample_rng);
  } catch (const std::invalid_argument& e) {
    throw RunError(std::string("cannot sample ") + model->name + ": " + e.what());
  }
  rotate(&cloud, q);
  if (config.normalise) normalise_unit_sphere(&cloud);
  if (ctx.should_stop()) {
    ctx.log("stopped before writing anything");
    return;
  }
  ctx.progress(0.5, "writing cloud.ply");

  const std::filesystem::path dir = ctx.artifacts_dir();
  write_ply(dir / "cloud.ply", cloud, config.ply_format);
  ctx.artifact("cloud.ply");
  ctx.progress(0.7, "rendering preview.png");

  PreviewOptions options;
  options.size = config.preview_size;
  options.caption = model->name + "\n" + format_quat(wxyz);
  options.frame = q;
  publish_image(ctx, Snapshot::Kind::kFrame, "preview.png",
                plot::encode_png(render_preview(cloud, options)));
  // The cloud itself, for the dashboard's 3D viewer.
  ctx.snapshot({Snapshot::Kind::kCloud, "cloud", 0, "application/x-reorient-cloud",
                encode_clouds({&cloud})});

  Eigen::AlignedBox3f box;
  for (std::size_t i = 0; i < cloud.size(); ++i) box.extend(Eigen::Vector3f(cloud.xyz(i)));
  json summary = json::object();
  summary["object"] = model->name;
  summary["num_points"] = cloud.size();
  summary["orientation_wxyz"] = json::array({wxyz[0], wxyz[1], wxyz[2], wxyz[3]});
  summary["bbox_min"] = vec_json(box.min());
  summary["bbox_max"] = vec_json(box.max());
  summary["centroid"] = vec_json(centroid(cloud));
  summary["mesh_faces"] = model->mesh.num_faces();
  summary["surface_area_m2"] = surface_area(model->mesh);
  summary["mass_kg"] = model->mass_kg;
  ctx.summary(summary);
  ctx.progress(1.0, "done");
}

}  // namespace reorient
