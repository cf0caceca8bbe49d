// Lit frames for people, encoded PNG / JPEG.
#include "engine/render/frames.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "engine/assets/mesh_builders.h"
#include "tests/render/render_fixture.h"

namespace reorient::render {
namespace {

TEST(Frames, LitFrameDecodesAndShowsTheObjectShaded) {
  REORIENT_RENDERER_OR_SKIP(r);
  Mesh ball = mesh_build::ellipsoid(Eigen::Vector3f::Constant(0.05f), 24, 48);
  ball.default_color = {0.9f, 0.2f, 0.1f};
  const int id = r.add_mesh(ball);
  const ViewerConfig viewer;
  const CameraRigConfig rig;
  const Camera cam = viewer_camera(viewer, rig.target);
  Instance inst;
  inst.mesh = id;
  inst.pose.translation() = Eigen::Vector3f(0, 0, 0.5f);
  const Snapshot png = frame_snapshot(&r, cam, {inst}, "viewer", 3, FrameFormat::kPng);
  EXPECT_EQ(png.kind, Snapshot::Kind::kFrame);
  EXPECT_EQ(png.mime, "image/png");
  EXPECT_EQ(png.step, 3);
  const cv::Mat img =
      cv::imdecode(std::vector<uchar>(png.bytes.begin(), png.bytes.end()), cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 480);
  ASSERT_EQ(img.rows, 360);
  // Background at the corner, a red ball at the centre, brighter where it faces the camera.
  const cv::Vec3b corner = img.at<cv::Vec3b>(2, 2);
  EXPECT_NEAR(corner[2], 0.93 * 255, 2);
  const cv::Vec3b centre = img.at<cv::Vec3b>(180, 240);
  EXPECT_GT(centre[2], 200);
  EXPECT_LT(centre[1], 80);
  const Eigen::Vector3f rim_px =
      cam.project(Eigen::Vector3f(0, 0, 0.5f) + 0.048f * cam.world_from_camera.linear().col(0));
  const cv::Vec3b rim = img.at<cv::Vec3b>(int(rim_px.y()), int(rim_px.x()));
  EXPECT_LT(rim[2] + 20, centre[2]) << "rim is darker than the centre (Lambert)";
  const Snapshot jpg = frame_snapshot(&r, cam, {inst}, "viewer", 3, FrameFormat::kJpeg, 80);
  EXPECT_EQ(jpg.mime, "image/jpeg");
  ASSERT_GT(jpg.bytes.size(), 3u);
  EXPECT_EQ(static_cast<unsigned char>(jpg.bytes[0]), 0xFF);
  EXPECT_EQ(static_cast<unsigned char>(jpg.bytes[1]), 0xD8);
  EXPECT_THROW(parse_frame_format("gif"), std::invalid_argument);
}

}  // namespace
}  // namespace reorient::render
