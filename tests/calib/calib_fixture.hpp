// Synthetic truth for the calibration tests: the default rig, marks surveyed on wall 1 with
// total-station noise, and rendered images of them.
#pragma once

#include <random>
#include <string>
#include <vector>

#include "planepose/calib.hpp"
#include "planepose/config.hpp"
#include "planepose/imageio.hpp"
#include "planepose/render.hpp"

namespace planepose::testing {

inline Config paper_rig() {
  return load_config(std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-rig.yaml");
}

// A jittered nx x ny grid of marks over a wall's rectangle, slightly off the plane.
inline std::vector<CalibrationMark> mark_grid(const Wall& wall, int wall_index, int nx, int ny,
                                              uint64_t seed, double radius_mm = 25.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-60.0, 60.0);
  std::normal_distribution<double> off_plane(0.0, 2.0);
  std::vector<CalibrationMark> out;
  const double mx = 0.08 * (wall.x_max_mm - wall.x_min_mm);
  const double my = 0.1 * (wall.y_max_mm - wall.y_min_mm);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      CalibrationMark m;
      m.wall = wall_index;
      m.radius_mm = radius_mm;
      m.center_in_wall =
          Vec3(wall.x_min_mm + mx + (wall.x_max_mm - wall.x_min_mm - 2 * mx) * i / (nx - 1) +
                   jitter(rng),
               wall.y_min_mm + my + (wall.y_max_mm - wall.y_min_mm - 2 * my) * j / (ny - 1) +
                   jitter(rng),
               off_plane(rng));
      out.push_back(m);
    }
  return out;
}

// The total station's view of the marks: each coordinate with Gaussian noise.
inline std::vector<SurveyedPoint> survey(const std::vector<CalibrationMark>& marks, double sigma_mm,
                                         uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, sigma_mm);
  std::vector<SurveyedPoint> out;
  for (size_t i = 0; i < marks.size(); ++i)
    out.push_back({std::string("M").append(std::to_string(i + 1)),
                   marks[i].center_in_wall + Vec3(n(rng), n(rng), n(rng)), 0});
  return out;
}

// One frame of camera `camera` showing the marks on the lit wall.
inline Image render_marks(const Rig& rig, int camera, const std::vector<CalibrationMark>& marks,
                          uint64_t seed, const RenderOptions& base = RenderOptions{}) {
  RenderOptions o = base;
  o.marks.marks = marks;
  o.spot_peak_dn = 0;  // lasers off while the cameras are calibrated
  o.noise_bank_log2 = 21;
  Renderer r(rig, o, seed);
  const CameraModel& m = rig.cameras[static_cast<size_t>(camera)].model;
  Image img(m.width, m.height, rig.cameras[static_cast<size_t>(camera)].pixel_format);
  const Rigid3 zero = rig.world_from_ground;
  r.render(
      camera, 0, [&](int64_t) { return zero; }, img.view());
  return img;
}

// Manufacturing errors of a target (straight beams): each beam tilted by ~12 arcsec per axis
// (within the rig's 36 arcsec coplanarity tolerance, else the rig refuses the result), each
// centre off by ~0.7 mm per axis.
inline void add_manufacturing_errors(Target* target, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> as(0, deg_to_rad(12.0 / 3600)), mm(0, 0.7);
  for (Disk& k : target->disks) {
    k.center_in_body += Vec3(mm(rng), mm(rng), mm(rng));
    for (Vec3& b : k.beam_directions_in_body) b = exp_so3(Vec3(as(rng), as(rng), as(rng))) * b;
  }
}

inline double rotation_error_deg(const Mat3& a, const Mat3& b) {
  return rad_to_deg(log_so3(a * b.transpose()).norm());
}

}  // namespace planepose::testing
