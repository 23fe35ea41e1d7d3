#include <gtest/gtest.h>

#include <random>

#include "planepose/geometry.hpp"

namespace planepose {
namespace {

CameraModel test_camera() {
  CameraModel cam;
  cam.width = 1280;
  cam.height = 1024;
  cam.intrinsics = {960.0, 962.0, 639.5, 511.5};
  cam.distortion = {-0.08, 0.02, 0.0004, -0.0003, 0.001};
  cam.camera_from_wall.rotation = rot_z(deg_to_rad(1.0)) * rot_y(deg_to_rad(-2.0)) *
                                  Vec3(-1, -1, 1).asDiagonal().toDenseMatrix();
  cam.camera_from_wall.translation = -(cam.camera_from_wall.rotation * Vec3(3000, 2000, -4500));
  return cam;
}

TEST(Distortion, UndistortInvertsDistortAcrossTheSensor) {
  const Distortion d{-0.08, 0.02, 0.0004, -0.0003, 0.001};
  for (double x = -0.7; x <= 0.7; x += 0.05) {
    for (double y = -0.55; y <= 0.55; y += 0.05) {
      const Vec2 xn(x, y);
      const auto back = undistort(d, distort(d, xn));
      ASSERT_TRUE(back);
      EXPECT_LT((*back - xn).norm(), 1e-12);
    }
  }
  EXPECT_TRUE(undistort(Distortion{}, Vec2(0.3, 0.2))->isApprox(Vec2(0.3, 0.2)));
}

TEST(Distortion, MatchesOpenCvsPolynomial) {
  // Hand-evaluated OpenCV model at one point.
  const Distortion d{0.1, 0.01, 0.001, 0.002, 0.0001};
  const double x = 0.3, y = -0.2, r2 = x * x + y * y;
  const double radial = 1 + 0.1 * r2 + 0.01 * r2 * r2 + 0.0001 * r2 * r2 * r2;
  const Vec2 expected(x * radial + 2 * 0.001 * x * y + 0.002 * (r2 + 2 * x * x),
                      y * radial + 0.001 * (r2 + 2 * y * y) + 2 * 0.002 * x * y);
  EXPECT_LT((distort(d, Vec2(x, y)) - expected).norm(), 1e-15);
}

TEST(PlaneConstrained3d, BackProjectionInvertsProjection) {
  const CameraModel cam = test_camera();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> ux(800, 5200), uy(600, 3400);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 p(ux(rng), uy(rng), 0.0);
    const auto px = project_wall_point(cam, p);
    ASSERT_TRUE(px);
    ASSERT_TRUE(in_image(cam, *px)) << px->transpose();
    const auto back = backproject_to_wall(cam, *px);
    ASSERT_TRUE(back);
    EXPECT_LT((*back - p).norm(), 1e-8);
    EXPECT_EQ(back->z(), 0.0);
  }
}

TEST(PlaneConstrained3d, PointBehindTheCameraIsNotProjected) {
  const CameraModel cam = test_camera();
  EXPECT_FALSE(project_wall_point(cam, Vec3(3000, 2000, -9000)));
  EXPECT_FALSE(project(cam, Vec3(0, 0, -1)));
}

TEST(PlaneConstrained3d, RayParallelToTheWallHasNoPoint) {
  CameraModel cam;
  cam.intrinsics = {1000, 1000, 500, 500};
  // Optical axis along the wall's x, 1 m in front of it: the principal ray never meets z = 0.
  cam.camera_from_wall.rotation << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  cam.camera_from_wall.translation = -(cam.camera_from_wall.rotation * Vec3(0, 0, 1000));
  EXPECT_FALSE(backproject_to_wall(cam, Vec2(500, 500)));
}

}  // namespace
}  // namespace planepose
