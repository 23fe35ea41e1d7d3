#include <gtest/gtest.h>

#include "planepose/trajectory.hpp"

namespace planepose {
namespace {

TEST(Trajectory, NamedMotionsFollowThePaper) {
  const auto t = Trajectory::named("paper-5.2");
  ASSERT_TRUE(t);
  const Euler e = euler_from_rotation(t->ground_from_body(1.25).rotation);
  EXPECT_NEAR(rad_to_deg(e.pitch), 10 * std::sin(0.2 * kPi * 1.25), 1e-9);
  EXPECT_NEAR(rad_to_deg(e.yaw), 20 * std::cos(0.2 * kPi * 1.25), 1e-9);
  EXPECT_NEAR(rad_to_deg(e.roll), 0.5 * 1.25, 1e-9);
  EXPECT_TRUE(t->ground_from_body(3.0).translation.isZero());
  for (const char* n :
       {"paper-5.1", "static", "single-axis-pitch", "single-axis-yaw", "single-axis-roll"}) {
    ASSERT_TRUE(Trajectory::named(n)) << n;
    EXPECT_EQ(Trajectory::named(n)->name(), n);
  }
  EXPECT_FALSE(Trajectory::named("loop"));
  const Euler r =
      euler_from_rotation(Trajectory::named("single-axis-roll")->ground_from_body(4).rotation);
  EXPECT_NEAR(rad_to_deg(r.roll), 2.0, 1e-12);
  EXPECT_NEAR(r.pitch, 0.0, 1e-15);
}

TEST(Trajectory, CsvTableInterpolates) {
  const std::string csv =
      "seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz\n"
      "0,1000000000,0,0,0,1,0,0,0\n"
      "1,1010000000,10,-20,30,0.9998476951563913,0,0,0.01745240643728351\n";
  const Trajectory t = Trajectory::from_csv(csv, "t.csv");
  EXPECT_NEAR(t.duration_s(), 0.01, 1e-15);
  const Rigid3 mid = t.ground_from_body(0.005);
  EXPECT_TRUE(mid.translation.isApprox(Vec3(5, -10, 15), 1e-12));
  EXPECT_NEAR(rad_to_deg(euler_from_rotation(mid.rotation).pitch), 1.0, 1e-9);  // half of 2 deg
  EXPECT_TRUE(t.ground_from_body(-1).translation.isZero());
  EXPECT_TRUE(t.ground_from_body(5).translation.isApprox(Vec3(10, -20, 30)));
}

TEST(Trajectory, BadCsvNamesTheLine) {
  const std::string header = "seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz\n";
  const struct {
    std::string text, expect;
  } cases[] = {
      {"", "t.csv: empty file"},
      {"seq,time,x\n", "t.csv:1: expected the header"},
      {header, "t.csv: no rows"},
      {header + "0,1,0,0,0,1,0,0\n", "t.csv:2: expected 9 columns"},
      {header + "0,1,0,zero,0,1,0,0,0\n", "t.csv:2: column y_mm: expected a number, found 'zero'"},
      {header + "0,5,0,0,0,1,0,0,0\n1,5,0,0,0,1,0,0,0\n", "t.csv:3: timestamp_ns must increase"},
      {header + "0,5,0,0,0,0,0,0,0\n", "t.csv:2: quaternion"},
  };
  for (const auto& c : cases) {
    try {
      Trajectory::from_csv(c.text, "t.csv");
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const TrajectoryError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace planepose
