// Off-screen rasterisation of coloured / textured meshes into RGB-D + segmentation images, for
// many environments at once.
//
// One framebuffer holds every (environment, camera) image of a batch as a tile: tile index
// t = env * num_cameras + camera, at column t % cols and row t / cols. A batch is one clear,
// one viewport + a few draw calls per tile, and two read-backs in all (colour+segmentation,
// depth), whatever the number of environments. An articulated body is one draw: a mesh of
// parts (add_parts) posed per part by the instance, so the hand costs one call, not 24.
//
// Attachments: 0 = RGBA8 (rgb = surface colour, a = segment id), 1 = R32F (metric depth: the
// fragment shader writes the camera-frame z of the interpolated surface point, so it is exact
// for the triangle mesh, independent of depth-buffer precision), plus a 32-bit float depth
// buffer for visibility. Background: colour 0, segment 0, depth 0.
//
// Sensor images are unlit (the raw surface colour, as the encoder's mesh-sampled clouds are);
// frames for people are lit (ambient + two-sided Lambert from a light at the camera, flat normals
// from screen-space derivatives). Sensor images draw each mesh at a level of detail simplified to
// within RendererOptions::sensor_lod_error_m of its surface; frames draw the full mesh.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "engine/geometry/mesh.h"
#include "engine/render/camera.h"
#include "engine/render/egl_context.h"

namespace reorient::render {

/// Segment ids written per pixel. Ids above kHand are free for other things (occluders count
/// as hand: they stand in for it).
enum Segment : std::uint8_t { kBackground = 0, kObject = 1, kHand = 2 };

/// One mesh placed in one environment.
struct Instance {
  int mesh = 0;                                            ///< id from add_mesh / add_parts
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();  ///< mesh frame -> world
  std::uint8_t segment = kObject;
  /// Uniform scale applied before the pose (domain randomisation of object size).
  float scale = 1.f;
  /// A mesh of parts (add_parts): each part's frame -> the mesh frame, one per part, so an
  /// articulated body (the hand's 24 links) is one draw call. Empty for a plain mesh.
  std::vector<Eigen::Isometry3f, Eigen::aligned_allocator<Eigen::Isometry3f>> part_poses;
};
using SceneInstances = std::vector<Instance>;

/// The read-back of one batch: tiles of width x height pixels.
struct RgbdBatch {
  int width = 0, height = 0;  ///< tile size (pixels)
  int num_envs = 0, num_cameras = 0;
  int cols = 0, rows = 0;           ///< tile grid
  int fb_width = 0, fb_height = 0;  ///< framebuffer size
  std::vector<std::uint8_t> rgba;   ///< fb_width * fb_height * 4, top row first
  std::vector<float> depth;         ///< fb_width * fb_height

  std::size_t index(int env, int cam, int u, int v) const {
    const int t = env * num_cameras + cam;
    const std::size_t x = static_cast<std::size_t>(t % cols) * width + u;
    const std::size_t y = static_cast<std::size_t>(t / cols) * height + v;
    return y * fb_width + x;
  }
  std::uint8_t segment(int env, int cam, int u, int v) const {
    return rgba[index(env, cam, u, v) * 4 + 3];
  }
  float depth_m(int env, int cam, int u, int v) const { return depth[index(env, cam, u, v)]; }
  Eigen::Vector3f color(int env, int cam, int u, int v) const {
    const std::uint8_t* p = &rgba[index(env, cam, u, v) * 4];
    return Eigen::Vector3f(p[0], p[1], p[2]) / 255.f;
  }
};

/// Seconds spent in the last render() call.
struct RenderTimings {
  double draw_s = 0;      ///< clear + draw calls + glFinish
  double readback_s = 0;  ///< glReadPixels of both attachments
};

struct FrameStyle {
  Eigen::Vector3f background{0.93f, 0.94f, 0.96f};
  float ambient = 0.35f;
  float diffuse = 0.65f;
};

struct RendererOptions {
  /// Level of detail of the sensor cameras: each mesh is drawn into sensor images simplified to
  /// within this distance (m) of its surface (engine/geometry/mesh_simplify.h; textured meshes
  /// are not simplified). Frames for people always draw the full mesh. 0 = full meshes.
  /// The default, 0.5 mm, is a quarter of the observation jitter (2 mm) and a fifth of a pixel
  /// (2.5 mm at the rig's 0.41 m); the measured surface distance is below 0.25 mm for the
  /// library's objects.
  double sensor_lod_error_m = 5e-4;
};

class Renderer {
 public:
  /// `context` must outlive the renderer and be current on this thread.
  explicit Renderer(EglContext* context, const RendererOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Uploads a mesh (validated with Mesh::check); returns its id for Instance::mesh.
  int add_mesh(const Mesh& mesh);
  /// Uploads rigid parts drawn together, each posed by Instance::part_poses (at most
  /// kMaxParts parts, none textured); returns its id for Instance::mesh.
  int add_parts(const std::vector<Mesh>& parts);
  static constexpr int kMaxParts = 32;
  int num_meshes() const { return static_cast<int>(meshes_.size()); }
  /// Triangles mesh `id` is drawn with into sensor images (its level of detail).
  std::size_t sensor_faces(int id) const;

  /// Renders every environment through every camera (all cameras must have the same
  /// resolution). Throws std::invalid_argument on a bad mesh id or mismatched cameras, and
  /// std::runtime_error when the tile grid exceeds the GL framebuffer limits.
  const RgbdBatch& render(const std::vector<Camera>& cameras,
                          const std::vector<SceneInstances>& envs);

  /// A lit frame for people: BGR 8-bit image of the camera's resolution.
  cv::Mat render_frame(const Camera& camera, const SceneInstances& scene,
                       const FrameStyle& style = {});

  const RenderTimings& timings() const { return timings_; }
  EglContext* context() const { return context_; }

 private:
  struct GpuMesh;
  struct Target;
  void draw_tiles(Target* target, const std::vector<Camera>& cameras,
                  const std::vector<SceneInstances>& envs, int cols, bool lit,
                  const Eigen::Vector3f& clear, const FrameStyle& style);
  void read_back(Target* target, int width, int height, std::vector<std::uint8_t>* rgba,
                 std::vector<float>* depth);
  /// Throws std::invalid_argument for an unknown mesh id or part poses that do not fit.
  void check_instances(const char* what, const SceneInstances& scene) const;

  EglContext* context_;
  RendererOptions options_;
  unsigned program_ = 0;
  unsigned white_texture_ = 0;
  int max_fb_size_ = 0;
  std::vector<std::unique_ptr<GpuMesh>> meshes_;
  std::unique_ptr<Target> sensor_target_, frame_target_;
  RgbdBatch batch_;
  RenderTimings timings_;
  std::vector<float> scratch_;
};

}  // namespace reorient::render
