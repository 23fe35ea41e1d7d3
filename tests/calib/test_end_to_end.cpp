// Issue 8's end-to-end check: calibrate walls, cameras and target from synthetic inputs made
// with the true rig, then measure the paper-5.2 motion with the calibrated rig and with the
// true one; the calibrated rig's errors stay within 20 % of the true rig's.
#include <gtest/gtest.h>

#include <random>

#include "calib_fixture.hpp"
#include "planepose/solver.hpp"
#include "planepose/trajectory.hpp"

namespace planepose {
namespace {

struct Errors {
  double rms[6] = {0, 0, 0, 0, 0, 0};  // pitch, yaw, roll (deg), x, y, z (mm)
};

// Poses of the paper-5.2 motion from spot pixels of the true rig (with centroid noise),
// back-projected and solved with `rig`.
Errors measure(const Rig& truth, const Rig& rig, double noise_px, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, noise_px);
  const Trajectory motion = *Trajectory::named("paper-5.2");
  SolverOptions so;
  so.method = SolverMethod::kPm;
  PmSolver solver(rig.target, so);
  Errors e;
  int count = 0;
  for (int i = 0; i < 200; ++i) {
    const Rigid3 g = motion.ground_from_body(10.0 * i / 200);
    std::vector<WorldSpot> spots;
    for (const PredictedPixel& p : predict_pixels(truth, world_from_body(truth, g))) {
      const auto w = pixel_to_world(rig, p.camera, p.pixel + Vec2(n(rng), n(rng)));
      if (w) spots.push_back({p.spot.label, p.spot.wall, *w});
    }
    const PoseSolution& s = solver.solve(spots);
    if (s.status == PoseStatus::kInvalid) continue;
    const Rigid3 est = ground_from_body(rig, s.world_from_body);
    const Euler a = euler_from_rotation(est.rotation), b = euler_from_rotation(g.rotation);
    const double d[6] = {
        rad_to_deg(wrap_angle(a.pitch - b.pitch)), rad_to_deg(wrap_angle(a.yaw - b.yaw)),
        rad_to_deg(wrap_angle(a.roll - b.roll)),   est.translation.x() - g.translation.x(),
        est.translation.y() - g.translation.y(),   est.translation.z() - g.translation.z()};
    for (int k = 0; k < 6; ++k) e.rms[k] += d[k] * d[k];
    ++count;
  }
  EXPECT_EQ(count, 200);
  for (double& v : e.rms) v = std::sqrt(v / std::max(1, count));
  return e;
}

// The inputs: 35 marks per wall (0.3 mm survey), 200 points per wall (0.5 mm), and the target
// at kAttitudes attitudes. The target limits the result: a disk centre's position along its
// beams is seen only through the fan's +-7.5 deg spread (sigma 0.43 mm from 20 attitudes), and
// yaw turns that error into x. With 20 attitudes x came out between 2 % and 25 % worse than
// with the true rig over the draws tried; 60 attitudes keep every axis well within the 20 %.
constexpr int kMarksX = 7, kMarksY = 5;
constexpr int kAttitudes = 60;

TEST(CalibEndToEnd, CalibratedRigMeasuresPaper52WithinTwentyPercentOfTheTrueRig) {
  const Config cfg = testing::paper_rig();
  // The truth: the designed rig with a target that has manufacturing errors.
  Rig truth = cfg.rig;
  testing::add_manufacturing_errors(&truth.target, 41);
  std::mt19937_64 rng(42);
  // What the tools start from: the design, cameras placed by tape measure.
  Rig rig = cfg.rig;
  for (Camera& c : rig.cameras) {
    const Vec3 centre = c.model.camera_from_wall.inverse().translation + Vec3(60, -50, 20);
    c.model.camera_from_wall.rotation =
        exp_so3(Vec3(deg_to_rad(1.0), deg_to_rad(-1.0), deg_to_rad(0.5))) *
        c.model.camera_from_wall.rotation;
    c.model.camera_from_wall.translation = -c.model.camera_from_wall.rotation * centre;
  }
  rig.walls[1].world_from_wall.translation += Vec3(0, 0, 40);  // the design's wall distance
  const Rig start = rig;

  // 1. Walls: 200 points per wall, 0.5 mm, from a station in the room.
  {
    const Rigid3 world_from_inst{rot_x(deg_to_rad(-90)), Vec3(2500, 1200, 3000)};  // z up
    std::normal_distribution<double> n(0, 0.5);
    std::uniform_real_distribution<double> ux(0, 6000), uy(0, 4000);
    std::vector<WallPoint> pts;
    for (int k = 0; k < 2; ++k)
      for (int i = 0; i < 200; ++i)
        pts.push_back(
            {truth.walls[static_cast<size_t>(k)].id,
             world_from_inst.inverse() * (truth.walls[static_cast<size_t>(k)].world_from_wall *
                                          Vec3(ux(rng), uy(rng), 0)) +
                 Vec3(n(rng), n(rng), n(rng)),
             i + 2});
    const WallsCalibration w = calibrate_walls(
        pts, {"wall1", "wall2"}, world_from_inst.inverse() * Vec3::Zero(), WallsOptions{}, "scan");
    ASSERT_TRUE(w.passed);
    for (size_t k = 0; k < 2; ++k) rig.walls[k].world_from_wall = w.world_from_wall[k];
  }
  // 2. Cameras: 35 marks per wall surveyed with 0.3 mm, one rendered image each.
  for (size_t c = 0; c < 2; ++c) {
    const int wall = truth.cameras[c].wall;
    const auto marks =
        testing::mark_grid(truth.walls[static_cast<size_t>(wall)], wall, kMarksX, kMarksY, 50 + c);
    const auto surveyed = testing::survey(marks, 0.3, 60 + c);
    Image img = testing::render_marks(truth, static_cast<int>(c), marks, 70 + c,
                                      cfg.simulation.render_options());
    MarkView v{"cam", detect_marks(img.view(), MarkDetectorOptions{}), {}};
    v.matches = match_marks(v.detections, surveyed, rig.cameras[c].model, MarkMatchOptions{});
    const CameraCalibration cc =
        calibrate_camera({v}, surveyed, rig.cameras[c].model, CameraCalibOptions{});
    ASSERT_TRUE(cc.passed) << c;
    rig.cameras[c].model = cc.model;
  }
  // 3. Target: kAttitudes attitudes with stage positions, spots with 0.03 px noise (true rig),
  // adjusted with the calibrated walls and cameras.
  {
    std::normal_distribution<double> n(0, 0.03);
    std::vector<Rigid3> poses;
    std::vector<TargetObservation> obs;
    for (int i = 0; i < kAttitudes; ++i) {
      const double ph = 2 * kPi * i / kAttitudes;
      Rigid3 g;
      g.rotation =
          rotation_from_euler({deg_to_rad(10 * std::sin(ph)), deg_to_rad(20 * std::cos(ph)),
                               deg_to_rad(10 * std::cos(2 * ph))});
      g.translation = Vec3(300 * std::sin(3 * ph), 200 * std::cos(3 * ph), 1500 * std::sin(2 * ph));
      poses.push_back(world_from_body(rig, g));
      for (const PredictedPixel& p : predict_pixels(truth, world_from_body(truth, g)))
        obs.push_back({i, p.camera, p.spot.label, p.pixel + Vec2(n(rng), n(rng))});
    }
    const TargetCalibration t = calibrate_target(rig, poses, obs, TargetCalibOptions{});
    ASSERT_TRUE(t.passed) << (t.problems.empty() ? "" : t.problems[0]);
    rig.target = t.target;
  }
  // 4. The paper-5.2 motion measured with both rigs from the same spots.
  const double noise_px = 0.05;
  const Errors with_true = measure(truth, truth, noise_px, 3);
  const Errors with_cal = measure(truth, rig, noise_px, 3);
  const Errors with_start = measure(truth, start, noise_px, 3);
  const char* names[6] = {"pitch_deg", "yaw_deg", "roll_deg", "x_mm", "y_mm", "z_mm"};
  for (int k = 0; k < 6; ++k) {
    std::printf("%-9s RMS: true rig %.5f, calibrated %.5f (%+.1f %%), uncalibrated %.5f\n",
                names[k], with_true.rms[k], with_cal.rms[k],
                100 * (with_cal.rms[k] / with_true.rms[k] - 1), with_start.rms[k]);
    EXPECT_LE(with_cal.rms[k], 1.2 * with_true.rms[k]) << names[k];
  }
}

}  // namespace
}  // namespace planepose
