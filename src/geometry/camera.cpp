#include "planepose/geometry.hpp"

#include <cmath>

namespace planepose {

Vec2 distort(const Distortion& d, const Vec2& xn) {
  const double x = xn.x(), y = xn.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double xd = x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y;
  return {xd, yd};
}

std::optional<Vec2> undistort(const Distortion& d, const Vec2& xd) {
  if (d.is_zero()) return xd;
  // Newton on f(x) = distort(x) - xd with the analytic 2x2 Jacobian: quadratic convergence,
  // unlike OpenCV's fixed-point loop, so 1e-12 residuals are reached in a handful of steps.
  Vec2 x = xd;
  for (int it = 0; it < 30; ++it) {
    const double u = x.x(), v = x.y();
    const double r2 = u * u + v * v;
    const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    const double dradial = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3);  // d radial / d r2
    const Vec2 f = distort(d, x) - xd;
    if (f.squaredNorm() < 1e-26) return x;
    Eigen::Matrix2d j;
    j(0, 0) = radial + 2.0 * u * u * dradial + 2.0 * d.p1 * v + 6.0 * d.p2 * u;
    j(0, 1) = 2.0 * u * v * dradial + 2.0 * d.p1 * u + 2.0 * d.p2 * v;
    j(1, 0) = 2.0 * u * v * dradial + 2.0 * d.p1 * u + 2.0 * d.p2 * v;
    j(1, 1) = radial + 2.0 * v * v * dradial + 6.0 * d.p1 * v + 2.0 * d.p2 * u;
    const double det = j.determinant();
    if (std::abs(det) < 1e-12) return std::nullopt;
    x -= j.inverse() * f;
    if (!x.allFinite()) return std::nullopt;
  }
  return (distort(d, x) - xd).squaredNorm() < 1e-20 ? std::optional<Vec2>(x) : std::nullopt;
}

std::optional<Vec2> project(const CameraModel& cam, const Vec3& p) {
  if (p.z() <= 0.0) return std::nullopt;
  const Vec2 xd = distort(cam.distortion, Vec2(p.x() / p.z(), p.y() / p.z()));
  const Intrinsics& k = cam.intrinsics;
  return Vec2(k.fx * xd.x() + k.cx, k.fy * xd.y() + k.cy);
}

std::optional<Vec2> project_wall_point(const CameraModel& cam, const Vec3& point_in_wall) {
  return project(cam, cam.camera_from_wall * point_in_wall);
}

bool in_image(const CameraModel& cam, const Vec2& px) {
  // Pixel centres run from 0 to width-1; a spot centre up to half a pixel outside is still
  // imaged by the edge pixels, but we keep centres strictly on the sensor.
  return px.x() >= -0.5 && px.y() >= -0.5 && px.x() <= cam.width - 0.5 &&
         px.y() <= cam.height - 0.5;
}

std::optional<Vec3> backproject_to_wall(const CameraModel& cam, const Vec2& pixel) {
  const Intrinsics& k = cam.intrinsics;
  const auto xn =
      undistort(cam.distortion, Vec2((pixel.x() - k.cx) / k.fx, (pixel.y() - k.cy) / k.fy));
  if (!xn) return std::nullopt;
  // Ray in wall frame: origin = camera centre, direction = R^T * (x, y, 1).
  const Rigid3 wall_from_camera = cam.camera_from_wall.inverse();
  const Vec3 origin = wall_from_camera.translation;
  const Vec3 dir = wall_from_camera.rotation * Vec3(xn->x(), xn->y(), 1.0);
  if (std::abs(dir.z()) < 1e-12) return std::nullopt;
  const double t = -origin.z() / dir.z();
  if (t <= 0.0) return std::nullopt;
  Vec3 p = origin + t * dir;
  p.z() = 0.0;
  return p;
}

}  // namespace planepose
