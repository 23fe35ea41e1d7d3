// calibrate_walls on synthetic total-station scans of the default rig's walls.
#include <gtest/gtest.h>

#include <random>

#include "planepose/calib.hpp"

namespace planepose {
namespace {

// A levelled total station in the room: its z is world up (y), its x at `yaw` in the floor.
Rigid3 world_from_instrument(double yaw_deg, const Vec3& position) {
  const double a = deg_to_rad(yaw_deg);
  Rigid3 t;
  t.rotation.col(0) = Vec3(std::cos(a), 0, std::sin(a));
  t.rotation.col(1) = Vec3(std::sin(a), 0, -std::cos(a));
  t.rotation.col(2) = Vec3(0, 1, 0);
  t.translation = position;
  return t;
}

struct Scene {
  std::vector<Rigid3> world_from_wall;
  Rigid3 world_from_instrument;
  std::vector<WallPoint> points;
};

// Points spread uniformly over each 6000 x 4000 mm wall, measured with isotropic noise.
Scene scan(double wall2_tilt_deg, int per_wall, double noise_mm, uint64_t seed) {
  Scene s;
  Rigid3 w2;
  w2.rotation = rot_y(deg_to_rad(wall2_tilt_deg));
  const Vec3 n2 = w2.rotation.col(2);
  w2.translation = n2.dot(Vec3(0, 0, 8000)) * n2;  // the foot of the world origin on wall 2
  s.world_from_wall = {Rigid3::identity(), w2};
  s.world_from_instrument = world_from_instrument(30.0, Vec3(2500, 1200, 3000));
  const Rigid3 inst_from_world = s.world_from_instrument.inverse();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(0, 6000), uy(0, 4000);
  std::normal_distribution<double> n(0, noise_mm);
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < per_wall; ++i) {
      const Vec3 p = inst_from_world *
                     (s.world_from_wall[static_cast<size_t>(k)] * Vec3(ux(rng), uy(rng), 0.0));
      s.points.push_back({k == 0 ? "wall1" : "wall2", p + Vec3(n(rng), n(rng), n(rng)), i + 2});
    }
  return s;
}

Vec3 origin_of(const Scene& s) {
  return s.world_from_instrument.inverse() * Vec3::Zero();
}

// The case: 200 points per wall, 0.5 mm noise. Planes within 0.1 mm at the wall centre.
// The 0.001 deg is below what such a scan determines: the tilt of a plane fitted to 200
// points spread over 4 m with 0.5 mm noise has sigma 0.5 / (sqrt(200) * 1155 mm) = 0.0018 deg
// per wall (the fit reports it), so the angles are checked against the reported sigma, and the
// sigma itself over 20 scans.
TEST(CalibWalls, PlanesAndFramesFromNoisyPoints) {
  for (const double tilt : {0.0, 2.0}) {
    const Scene s = scan(tilt, 200, 0.5, 7);
    const WallsCalibration c =
        calibrate_walls(s.points, {"wall1", "wall2"}, origin_of(s), WallsOptions{}, "scan.csv");
    ASSERT_EQ(c.walls.size(), 2u);
    EXPECT_TRUE(c.passed) << (c.problems.empty() ? "" : c.problems[0]);
    // World is wall 1's frame: wall 2's plane in world carries both walls' errors.
    const double sigma = std::hypot(c.walls[0].normal_sigma_deg, c.walls[1].normal_sigma_deg);
    EXPECT_NEAR(c.walls[1].normal_sigma_deg, 0.0018, 0.0004);
    for (size_t k = 0; k < 2; ++k) {
      const Rigid3 est = c.world_from_wall[k];
      const Rigid3& truth = s.world_from_wall[k];
      const double angle =
          rad_to_deg(std::acos(std::min(1.0, est.rotation.col(2).dot(truth.rotation.col(2)))));
      EXPECT_LT(angle, 3 * sigma) << "wall " << k + 1 << " tilt " << tilt;
      const Vec3 centre = truth * Vec3(3000, 2000, 0);
      const double offset = est.rotation.col(2).dot(centre - est.translation);
      EXPECT_LT(std::abs(offset), 0.1) << "wall " << k + 1;
      EXPECT_LT(rad_to_deg(log_so3(est.rotation * truth.rotation.transpose()).norm()), 3 * sigma);
      EXPECT_EQ(c.walls[k].points, 200);
      EXPECT_NEAR(c.walls[k].flatness_rms_mm, 0.5, 0.08);  // the noise along the normal
    }
    // Wall 1 is world: the instrument's pose comes out of it.
    EXPECT_LT((c.world_from_instrument.translation - s.world_from_instrument.translation).norm(),
              0.5);
    EXPECT_NEAR(c.parallelism_deg[0], tilt, 3 * sigma);
    if (tilt == 0.0) {
      EXPECT_NEAR(c.distance_mm[0], 8000.0, 0.5);
    }
  }
}

// The reported sigma is the real spread: over 20 scans the errors of wall 2's normal in world,
// divided by the predicted sigma, have an RMS near 1 (two axes: near sqrt(2) for the angle).
TEST(CalibWalls, ReportedSigmaMatchesTheScatter) {
  double sum_sq = 0;
  const int scans = 20;
  for (int seed = 1; seed <= scans; ++seed) {
    const Scene s = scan(0.0, 200, 0.5, static_cast<uint64_t>(100 + seed));
    const WallsCalibration c =
        calibrate_walls(s.points, {}, origin_of(s), WallsOptions{}, "scan.csv");
    const double sigma = std::hypot(c.walls[0].normal_sigma_deg, c.walls[1].normal_sigma_deg);
    const double angle =
        rad_to_deg(std::acos(std::min(1.0, c.world_from_wall[1].rotation.col(2).z())));
    sum_sq += (angle / sigma) * (angle / sigma);
  }
  const double rms = std::sqrt(sum_sq / scans);
  // Each wall's sigma is its worst axis, so the ratio sits a little below sqrt(2) = 1.41.
  EXPECT_GT(rms, 0.6);
  EXPECT_LT(rms, 1.6);
}

TEST(CalibWalls, OutliersAreRejectedAndReported) {
  Scene s = scan(0.0, 200, 0.5, 11);
  s.points[5].position_mm += s.world_from_instrument.inverse().rotation * Vec3(0, 0, 30.0);
  const WallsCalibration c =
      calibrate_walls(s.points, {}, origin_of(s), WallsOptions{}, "scan.csv");
  ASSERT_EQ(c.walls[0].rejected_lines.size(), 1u);
  EXPECT_EQ(c.walls[0].rejected_lines[0], s.points[5].line);
  EXPECT_NEAR(std::abs(c.walls[0].rejected_mm[0]), 30.0, 2.0);
  EXPECT_EQ(c.walls[0].points, 199);
}

std::string error_of(const std::vector<WallPoint>& pts, const Vec3& origin,
                     std::vector<std::string> ids = {"wall1", "wall2"}) {
  try {
    calibrate_walls(pts, ids, origin, WallsOptions{}, "scan.csv");
  } catch (const CalibInputError& e) {
    return e.what();
  }
  return "";
}

TEST(CalibWalls, BadInputSaysWhatIsWrongAndTheFix) {
  const Scene s = scan(0.0, 200, 0.5, 3);
  // A point of wall 2 labelled wall 1.
  std::vector<WallPoint> wrong = s.points;
  wrong[0].wall = "wall2";
  {
    const std::string e = error_of(wrong, origin_of(s));
    EXPECT_NE(e.find("scan.csv:2: point labelled wall 'wall2'"), std::string::npos) << e;
    EXPECT_NE(e.find("belongs to wall 'wall1'"), std::string::npos) << e;
  }
  // Metres instead of millimetres.
  std::vector<WallPoint> metres = s.points;
  for (WallPoint& p : metres) p.position_mm /= 1000.0;
  EXPECT_NE(error_of(metres, origin_of(s) / 1000.0).find("look like metres"), std::string::npos);
  // Too few points on a wall.
  std::vector<WallPoint> few;
  for (const WallPoint& p : s.points)
    if (p.wall == "wall1" || few.size() < 210) few.push_back(p);
  EXPECT_NE(error_of(few, origin_of(s)).find("wall 'wall2' has 10 points"), std::string::npos)
      << error_of(few, origin_of(s));
  // An unknown wall id.
  std::vector<WallPoint> unknown = s.points;
  unknown[3].wall = "wall3";
  EXPECT_NE(error_of(unknown, origin_of(s)).find("scan.csv:5: unknown wall 'wall3'"),
            std::string::npos);
  // Points along one line.
  std::vector<WallPoint> line;
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 40; ++i)
      line.push_back(
          {k ? "wall2" : "wall1",
           s.world_from_instrument.inverse() * Vec3(150.0 * i, 2000.0 + 0.3 * (i % 3), k * 8000.0),
           i + 2});
  EXPECT_NE(error_of(line, origin_of(s)).find("spread in two directions"), std::string::npos)
      << error_of(line, origin_of(s));
}

TEST(CalibWalls, CsvLayout) {
  const auto pts = parse_wall_points_csv("wall,x_mm,y_mm,z_mm\nwall1,1,2,3\n\nwall2,4,5,6\n", "f");
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_EQ(pts[1].wall, "wall2");
  EXPECT_EQ(pts[1].line, 4);
  EXPECT_EQ(pts[1].position_mm, Vec3(4, 5, 6));
  EXPECT_THROW(parse_wall_points_csv("x,y,z\n", "f"), CalibInputError);
  try {
    parse_wall_points_csv("wall,x_mm,y_mm,z_mm\nwall1,1,two,3\n", "f.csv");
    FAIL();
  } catch (const CalibInputError& e) {
    EXPECT_NE(std::string(e.what()).find("f.csv:2: column y_mm: expected a number"),
              std::string::npos);
  }
  const auto marks = parse_points_csv("id,x_mm,y_mm\nA,1,2\n", "m");
  EXPECT_EQ(marks[0].position_mm, Vec3(1, 2, 0));
  EXPECT_THROW(parse_points_csv("id,x_mm,y_mm\nA,1,2\nA,3,4\n", "m"), CalibInputError);
  EXPECT_THROW(parse_points_csv("id,x_mm,y_mm\nA,1,2\n", "m", true), CalibInputError);
}

}  // namespace
}  // namespace planepose
