// Frames for people of the simulated scene (sim.rollout, policy.eval): the Shadow Hand's
// collision primitives (engine/assets/shadow_hand.h hand_link_meshes), the object's library mesh
// at its simulated pose and scale, and a smaller copy of the object at the goal orientation
// beside the hand (IsaacLab's goal marker), rendered lit by the EGL renderer
// (engine/render/frames.h) through a viewer camera looking at p_ref.
//
// Without EGL (no display, no driver, REORIENT_EGL_PLATFORM naming a platform that fails)
// SimViewer::create logs one warning line through the RunContext and returns null: jobs then run
// without frames.
//
// Example:
//   auto viewer = SimViewer::create(pool.task(), cfg.viewer, ctx);   // null: no frames
//   if (viewer) ctx.snapshot(viewer->snapshot(pool.env(0), "sim_env0", step));
#pragma once

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/render/frames.h"
#include "engine/sim/reorient_env.h"

namespace reorient {

/// The viewer of the simulated scene: the render module's camera settings, placed relative to
/// p_ref, plus the goal marker.
struct SimViewerConfig {
  int width = 480;
  int height = 360;
  double fov_y_deg = 40.0;
  /// Camera position relative to p_ref (world, m): in front of the fingertips, to the side,
  /// above the palm.
  std::array<double, 3> offset{0.21, -0.24, 0.20};
  render::FrameFormat format = render::FrameFormat::kJpeg;  ///< of the snapshots; PNG on disk
  int jpeg_quality = 85;
  bool show_goal = true;
  /// Where the goal marker sits relative to p_ref (world, m) and its scale.
  std::array<double, 3> goal_offset{-0.09, -0.05, 0.07};
  double goal_scale = 0.7;

  template <class V>
  void visit(V& v) {
    v("width", width, "frame width (pixels)", Rule().ge(16).le(4096));
    v("height", height, "frame height (pixels)", Rule().ge(16).le(4096));
    v("fov_y_deg", fov_y_deg, "vertical field of view (degrees)", Rule().gt(0).lt(180));
    v("offset", offset, "camera position relative to p_ref (m, world)");
    v("format", format, "snapshot encoding");
    v("jpeg_quality", jpeg_quality, "JPEG quality", Rule().ge(1).le(100));
    v("show_goal", show_goal, "draw the goal orientation as a marker beside the hand");
    v("goal_offset", goal_offset, "goal marker position relative to p_ref (m, world)");
    v("goal_scale", goal_scale, "goal marker scale", Rule().gt(0).le(4));
  }
};

class SimViewer {
 public:
  /// A viewer for `task`'s scene, or null (after ctx.log of a warning naming the reason) when no
  /// EGL context or renderer can be made. Use it from the calling thread only.
  static std::unique_ptr<SimViewer> create(const ReorientTask& task, const SimViewerConfig& config,
                                           RunContext& ctx);
  ~SimViewer();

  /// The lit BGR frame of one environment's current state.
  cv::Mat render(const EnvData& env);
  /// render() encoded per config.format as a kFrame snapshot.
  Snapshot snapshot(const EnvData& env, const std::string& name, std::int64_t step);
  /// Moves the camera to `offset` from p_ref (world, m), still looking at p_ref.
  void set_offset(const std::array<double, 3>& offset);
  /// render() written as a PNG file (atomically; parent folders created).
  void write_png(const EnvData& env, const std::filesystem::path& path);

  const std::string& description() const { return description_; }  ///< "EGL surfaceless: llvmpipe"

 private:
  SimViewer() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string description_;
};

}  // namespace reorient
