// Geometry of planepose: the camera model with OpenCV distortion, the plane-constrained 3D of
// the paper (eq. 1-4), total-least-squares plane fits (eq. 18-24), skew lines and the disk
// centre (eq. 25-27). Pure functions over value types.
#pragma once

#include "planepose/core.hpp"

#include <optional>
#include <span>
#include <vector>

namespace planepose {

// OpenCV's five-coefficient model (k1, k2, p1, p2, k3) on normalised coordinates.
struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  bool is_zero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

struct Intrinsics {
  double fx = 1, fy = 1, cx = 0, cy = 0;  // px; pixel origin at the centre of the top-left pixel
};

// A calibrated camera looking at one wall. Camera frame: x right, y down, z forward (OpenCV).
struct CameraModel {
  Intrinsics intrinsics;
  Distortion distortion;
  int width = 0, height = 0;  // px
  Rigid3 camera_from_wall;
};

// Normalised (undistorted) image coordinates -> distorted normalised coordinates.
Vec2 distort(const Distortion& d, const Vec2& xn);
// Inverse of distort(), by Newton iteration from the undistorted guess (converges in a few
// steps for the moderate distortion of measurement lenses). nullopt if it does not converge.
std::optional<Vec2> undistort(const Distortion& d, const Vec2& xd);

// Point in camera frame -> pixel. nullopt when the point is not in front of the camera.
std::optional<Vec2> project(const CameraModel& cam, const Vec3& point_in_camera);
// Point on (or off) the wall in wall frame -> pixel.
std::optional<Vec2> project_wall_point(const CameraModel& cam, const Vec3& point_in_wall);
bool in_image(const CameraModel& cam, const Vec2& pixel);

// Plane-constrained 3D (paper eq. 1-3): the ray of a pixel intersected with the wall plane
// z_wall = 0. Returns the point in wall frame (z = 0 exactly). nullopt when the ray is parallel
// to the wall, hits it behind the camera, or undistortion fails.
std::optional<Vec3> backproject_to_wall(const CameraModel& cam, const Vec2& pixel);

// A plane n . x = d with unit normal n.
struct Plane {
  Vec3 normal = Vec3::UnitZ();
  double offset = 0.0;  // d
  double signed_distance(const Vec3& p) const { return normal.dot(p) - offset; }
};

struct PlaneFit {
  Plane plane;
  Vec3 centroid = Vec3::Zero();
  double rms_residual = 0.0;  // orthogonal distances
  double conditioning = 0.0;  // sigma_2 / sigma_1 of the centred points: 0 = collinear
};

// Total least squares by SVD of the centred points (eq. 18-24 in a form valid for any plane
// orientation; the paper's z = ax + by + c cannot describe a plane that contains the z axis).
// nullopt with fewer than 3 points or (near-)collinear points (conditioning < min_conditioning).
std::optional<PlaneFit> fit_plane_tls(std::span<const Vec3> points, double min_conditioning = 1e-9);

// The paper's own parametrisation: TLS of z = a x + b y + c by SVD of [A L] (eq. 20-22).
// Kept to show where it breaks down; nullopt when V22 vanishes (plane contains the z axis).
struct PlaneAbc {
  double a = 0, b = 0, c = 0;
};
std::optional<PlaneAbc> fit_plane_paper_abc(std::span<const Vec3> points);

// A line through `point` along unit `direction`.
struct Line3 {
  Vec3 point = Vec3::Zero();
  Vec3 direction = Vec3::UnitX();
  static Line3 through(const Vec3& a, const Vec3& b) { return {a, (b - a).normalized()}; }
};

struct SkewLinesResult {
  Vec3 closest_on_a, closest_on_b;
  Vec3 midpoint;
  double distance = 0.0;
  double sin_angle = 0.0;  // |da x db|
};
// Closest points of two lines; nullopt when they are (near-)parallel (sin angle < min_sin).
std::optional<SkewLinesResult> closest_points(const Line3& a, const Line3& b,
                                              double min_sin = 1e-9);

// Intersection of a line with a plane; nullopt when (near-)parallel.
std::optional<Vec3> intersect(const Line3& line, const Plane& plane, double min_cos = 1e-12);

// Disk centre from its beam lines.
enum class CenterMethod {
  kPaper,         // eq. 25-27: mean of pairwise intersections weighted 1/d (1 when d = 0)
  kLeastSquares,  // the point minimising the squared distances to all beams
};
const char* to_string(CenterMethod m);
std::optional<Vec3> disk_center(std::span<const Line3> beams, CenterMethod method);

// Rigid transform with b_i ~ target_from_source * a_i in the least-squares sense
// (Horn / Umeyama without scale). nullopt for fewer than 3 or collinear points.
std::optional<Rigid3> absolute_orientation(std::span<const Vec3> points_in_source,
                                           std::span<const Vec3> points_in_target);

}  // namespace planepose
