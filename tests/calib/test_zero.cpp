// The zero pose from prisms and from a recording at rest.
#include <gtest/gtest.h>

#include <random>

#include "planepose/calib.hpp"

namespace planepose {
namespace {

TEST(CalibZero, FromPrisms) {
  Rigid3 truth;
  truth.rotation = rotation_from_euler({deg_to_rad(0.3), deg_to_rad(-0.2), deg_to_rad(0.1)});
  truth.translation = Vec3(3001.5, 1998.0, 4002.0);
  const std::vector<Vec3> body = {{800, 100, 300},   {-700, 150, 250},  {0, 400, -350},
                                  {600, -200, -300}, {-500, -150, 320}, {100, 300, 0}};
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0, 0.2);
  std::vector<SurveyedPoint> in_body, in_world;
  for (size_t i = 0; i < body.size(); ++i) {
    const std::string id = "P" + std::to_string(i);
    in_body.push_back({id, body[i], 0});
    in_world.push_back({id, truth * body[i] + Vec3(n(rng), n(rng), n(rng)), 0});
  }
  in_world.push_back({"extra", Vec3(1, 2, 3), 0});  // measured but not on the body list: ignored
  const ZeroCalibration z = zero_from_prisms(in_body, in_world, 1.0, "prisms.csv");
  EXPECT_TRUE(z.passed);
  EXPECT_EQ(z.samples, 6);
  EXPECT_LT((z.world_from_ground.translation - truth.translation).norm(), 0.5);
  const double rot_arcsec =
      rad_to_deg(log_so3(z.world_from_ground.rotation * truth.rotation.transpose()).norm()) * 3600;
  EXPECT_LT(rot_arcsec, 4 * z.rotation_sigma_arcsec.norm() + 1e-9);
  EXPECT_GT(z.rotation_sigma_arcsec.norm(), 0.0);
  EXPECT_NEAR(z.rms_mm, 0.2 * std::sqrt(3.0 * 3.0 / 6.0), 0.15);  // rigid fit eats 6 of 18
  // Too few common ids, and prisms in metres.
  EXPECT_THROW(zero_from_prisms({in_body[0], in_body[1]}, in_world, 1.0, "p"), CalibInputError);
  std::vector<SurveyedPoint> metres = in_world;
  for (auto& p : metres) p.position_mm /= 1000.0;
  try {
    zero_from_prisms(in_body, metres, 1.0, "p.csv");
    FAIL();
  } catch (const CalibInputError& e) {
    EXPECT_NE(std::string(e.what()).find("metres"), std::string::npos) << e.what();
  }
}

TEST(CalibZero, FromPosesAtRest) {
  Rigid3 configured;
  configured.translation = Vec3(3000, 2000, 4000);
  Rigid3 offset;  // where the vehicle really stood relative to the configured ground
  offset.rotation = rot_y(deg_to_rad(0.05));
  offset.translation = Vec3(1.0, -0.5, 2.0);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> np(0, 0.05), nr(0, deg_to_rad(2.0 / 3600));
  std::vector<Rigid3> poses;
  for (int i = 0; i < 500; ++i) {
    Rigid3 p = offset;
    p.translation += Vec3(np(rng), np(rng), np(rng));
    p.rotation = exp_so3(Vec3(nr(rng), nr(rng), nr(rng))) * p.rotation;
    poses.push_back(p);
  }
  const ZeroCalibration z = zero_from_poses(poses, configured, 0.5, 30);
  EXPECT_TRUE(z.passed);
  const Rigid3 truth = configured * offset;
  EXPECT_LT((z.world_from_ground.translation - truth.translation).norm(), 0.02);
  EXPECT_LT(
      rad_to_deg(log_so3(z.world_from_ground.rotation * truth.rotation.transpose()).norm()) * 3600,
      0.5);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(z.position_sigma_mm[i], 0.05, 0.01);
    EXPECT_NEAR(z.rotation_sigma_arcsec[i], 2.0, 0.3);
  }
  // A vehicle that moved during the recording fails the spread check.
  poses[0].translation.x() += 100;
  EXPECT_FALSE(zero_from_poses(poses, configured, 0.5, 30).passed);
}

}  // namespace
}  // namespace planepose
