// Rigs built in code for the tests: the default rig of docs/rig.md and variations of it that the
// shipped configs do not cover (beam counts, unequal angles, non-parallel walls).
#pragma once

#include <vector>

#include "planepose/rig.hpp"

namespace planepose::testing {

// A copy of the rig with its first camera only: the tests of one camera's stream.
inline Rig first_camera_only(Rig rig) {
  rig.cameras.resize(1);
  return rig;
}

struct RigSpec {
  double wall_distance_mm = 8000.0;
  double wall2_tilt_deg = 0.0;  // rotation of wall 2 about world y: non-parallel walls
  std::vector<double> angles_a_deg = {-7.5, -2.5, 2.5, 7.5};
  std::vector<double> angles_b_deg = {-7.5, -2.5, 2.5, 7.5};
  Vec3 center_a = {0, 0, 100};
  Vec3 center_b = {0, 0, -100};
  double half_width_mm = 1e5;  // wall rectangles (large: every spot lands)
  bool cameras = true;
};

inline Disk make_fan(const char* id, const Vec3& center, const Vec3& normal, const Vec3& axis,
                     const std::vector<double>& angles_deg) {
  Disk d;
  d.id = id;
  d.center_in_body = center;
  d.normal_in_body = normal.normalized();
  const Vec3 side = d.normal_in_body.cross(axis.normalized());
  for (double a : angles_deg)
    d.beam_directions_in_body.push_back(
        (std::cos(deg_to_rad(a)) * axis.normalized() + std::sin(deg_to_rad(a)) * side)
            .normalized());
  return d;
}

// A camera behind the wall at `distance` looking at wall point (cx, cy), image x = -wall x.
inline Camera make_camera(const char* id, int wall, bool looks_along_plus_z, double cx_mm,
                          double cy_mm, double distance_mm, double f_px, int w, int h) {
  Camera c;
  c.id = id;
  c.wall = wall;
  c.model.width = w;
  c.model.height = h;
  c.model.intrinsics = {f_px, f_px, (w - 1) / 2.0, (h - 1) / 2.0};
  c.model.distortion = {-0.05, 0.01, 0.0002, -0.0001, 0.0};
  const Mat3 base = looks_along_plus_z ? Vec3(-1, -1, 1).asDiagonal().toDenseMatrix()
                                       : Vec3(1, -1, -1).asDiagonal().toDenseMatrix();
  const Mat3 tilt =
      rotation_from_euler({deg_to_rad(1.0), deg_to_rad(-1.5), deg_to_rad(0.5), false});
  c.model.camera_from_wall.rotation = tilt * base;
  const Vec3 centre_in_wall(cx_mm, cy_mm, looks_along_plus_z ? -distance_mm : distance_mm);
  c.model.camera_from_wall.translation = -(c.model.camera_from_wall.rotation * centre_in_wall);
  c.link_speed_mbps = 10000;
  return c;
}

inline Rig make_rig(const RigSpec& s = {}) {
  Rig rig;
  Wall w1;
  w1.id = "wall1";
  w1.x_min_mm = w1.y_min_mm = -s.half_width_mm;
  w1.x_max_mm = w1.y_max_mm = s.half_width_mm;
  Wall w2 = w1;
  w2.id = "wall2";
  w2.world_from_wall.rotation = rot_y(deg_to_rad(s.wall2_tilt_deg));
  w2.world_from_wall.translation = {0, 0, s.wall_distance_mm};
  rig.walls = {w1, w2};
  rig.world_from_ground.translation = {3000, 2000, s.wall_distance_mm / 2};
  rig.target.disks.push_back(make_fan("A", s.center_a, {0, 1, 0}, {0, 0, 1}, s.angles_a_deg));
  rig.target.disks.push_back(make_fan("B", s.center_b, {-1, 0, 0}, {0, 0, 1}, s.angles_b_deg));
  for (int i = 0; i < 8; ++i)
    rig.target.tm_points_in_body.push_back(
        Vec3(i & 1 ? 500 : -500, i & 2 ? 500 : -500, i & 4 ? 500 : -500));
  if (s.cameras) {
    const double d = s.wall_distance_mm * 0.5625;  // 4500 mm behind for the default rig
    rig.cameras.push_back(make_camera("cam1", 0, true, 3000, 2000, d, 960, 1280, 1024));
    rig.cameras.push_back(make_camera("cam2", 1, false, 3000, 2000, d, 960, 1280, 1024));
  }
  return rig;
}

}  // namespace planepose::testing
