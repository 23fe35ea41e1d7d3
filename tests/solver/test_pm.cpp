#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "planepose/solver.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

using testing::make_rig;
using testing::RigSpec;

std::vector<WorldSpot> world_spots(const Rig& rig, const Rigid3& world_from_body) {
  std::vector<WorldSpot> out;
  for (const PredictedSpot& s : predict_spots(rig, world_from_body))
    out.push_back({s.label, s.wall, s.point_in_world});
  return out;
}

// Random poses within the paper's motion envelope (alpha 10, beta 20, gamma 10 deg), with the
// body origin moved by up to 200 mm so that position is exercised too.
Rigid3 random_ground_pose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> a(-10, 10), b(-20, 20), g(-10, 10), t(-200, 200);
  return {rotation_from_euler({deg_to_rad(a(rng)), deg_to_rad(b(rng)), deg_to_rad(g(rng)), false}),
          Vec3(t(rng), t(rng), t(rng))};
}

void expect_pose_near(const Rigid3& got, const Rigid3& want, double mm, double deg,
                      const std::string& what) {
  EXPECT_LT((got.translation - want.translation).norm(), mm) << what;
  EXPECT_LT(rad_to_deg(log_so3(got.rotation * want.rotation.transpose()).norm()), deg) << what;
}

struct RigCase {
  const char* name;
  RigSpec spec;
};

class NoiseFree : public ::testing::TestWithParam<RigCase> {};

TEST_P(NoiseFree, RecoversThousandRandomPosesExactly) {
  const Rig rig = make_rig(GetParam().spec);
  for (CenterMethod center : {CenterMethod::kPaper, CenterMethod::kLeastSquares}) {
    SolverOptions opt;
    opt.center = center;
    PmSolver pm(rig.target, opt);
    std::mt19937_64 rng(42);
    for (int i = 0; i < 1000; ++i) {
      const Rigid3 truth = random_ground_pose(rng);
      const auto spots = world_spots(rig, world_from_body(rig, truth));
      ASSERT_EQ(static_cast<int>(spots.size()), rig.spots_expected());
      const PoseSolution sol = pm.solve(spots);  // no prior: the spots alone orient the normals
      ASSERT_EQ(sol.status, PoseStatus::kOk) << to_string(sol.reason);
      const Rigid3 got = ground_from_body(rig, sol.world_from_body);
      expect_pose_near(got, truth, 1e-6, 1e-6, GetParam().name);
      EXPECT_LT(orthonormality_error(sol.world_from_body.rotation), 1e-12);
    }
  }
}

RigSpec with_beams(std::vector<double> a, std::vector<double> b) {
  RigSpec s;
  s.angles_a_deg = std::move(a);
  s.angles_b_deg = std::move(b);
  return s;
}

RigSpec tilted_walls() {
  RigSpec s;
  s.wall2_tilt_deg = 4.0;
  return s;
}

RigSpec offset_disks() {
  RigSpec s;
  s.center_a = {150, -40, 120};
  s.center_b = {-60, 80, -90};
  return s;
}

INSTANTIATE_TEST_SUITE_P(
    Rigs, NoiseFree,
    ::testing::Values(
        RigCase{"default", RigSpec{}}, RigCase{"three_beams", with_beams({-6, 0, 6}, {-5, 1, 7})},
        RigCase{"eight_beams",
                with_beams({-14, -10, -6, -2, 2, 6, 10, 14}, {-14, -10, -6, -2, 2, 6, 10, 14})},
        RigCase{"unequal_angles", with_beams({-9.1, -2.2, 3.7, 11.0}, {-12, -1, 2.5, 5})},
        RigCase{"non_parallel_walls", tilted_walls()},
        RigCase{"offset_disk_centres", offset_disks()}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(Pm, ThroughTheCamerasWithDistortion) {
  const Rig rig = make_rig();
  PmSolver pm(rig.target, SolverOptions{});
  std::mt19937_64 rng(5);
  for (int i = 0; i < 300; ++i) {
    const Rigid3 truth = random_ground_pose(rng);
    std::vector<WorldSpot> spots;
    for (const PredictedPixel& p : predict_pixels(rig, world_from_body(rig, truth))) {
      const auto q = pixel_to_world(rig, p.camera, p.pixel);
      ASSERT_TRUE(q);
      spots.push_back({p.spot.label, p.spot.wall, *q});
    }
    ASSERT_EQ(spots.size(), 16u);
    const PoseSolution sol = pm.solve(spots);
    ASSERT_EQ(sol.status, PoseStatus::kOk);
    expect_pose_near(ground_from_body(rig, sol.world_from_body), truth, 1e-6, 1e-6, "pixels");
  }
}

TEST(Pm, OrientsNormalsWithoutAPriorEvenWhenTheVehicleIsTurnedAround) {
  // 180 deg of yaw swaps which wall each beam end meets: labels, not walls, fix the signs.
  const Rig rig = make_rig();
  PmSolver pm(rig.target, SolverOptions{});
  for (double yaw : {179.0, -170.0, 135.0}) {
    const Rigid3 truth{rotation_from_euler({deg_to_rad(5), deg_to_rad(yaw), deg_to_rad(-3), false}),
                       Vec3::Zero()};
    const auto spots = world_spots(rig, world_from_body(rig, truth));
    const PoseSolution sol = pm.solve(spots);
    ASSERT_EQ(sol.status, PoseStatus::kOk);
    expect_pose_near(ground_from_body(rig, sol.world_from_body), truth, 1e-6, 1e-6, "turned");
  }
}

TEST(Pm, InvariantUnderRigidMotionOfTheWholeScene) {
  // Moving walls, spots and vehicle together moves the estimate by the same motion.
  const Rig rig = make_rig();
  std::mt19937_64 rng(8);
  std::normal_distribution<double> g(0, 2.0);
  const Rigid3 truth = random_ground_pose(rng);
  auto spots = world_spots(rig, world_from_body(rig, truth));
  for (WorldSpot& s : spots) s.point_in_world += Vec3(g(rng), g(rng), 0);
  const Rigid3 motion{rotation_from_euler({0.3, -0.2, 0.1, false}), Vec3(100, -2000, 500)};
  auto moved = spots;
  for (WorldSpot& s : moved) s.point_in_world = motion * s.point_in_world;
  PmSolver pm(rig.target, SolverOptions{});
  const Rigid3 a = pm.solve(spots).world_from_body;
  const Rigid3 b = pm.solve(moved).world_from_body;
  expect_pose_near(b, motion * a, 1e-6, 1e-8, "moved");
}

TEST(Pm, WorksWithMissingSpots) {
  const Rig rig = make_rig();
  PmSolver pm(rig.target, SolverOptions{});
  const Rigid3 truth{rotation_from_euler({0.1, 0.2, -0.1, false}), Vec3(10, 20, 30)};
  const auto all = world_spots(rig, world_from_body(rig, truth));

  // Drop the wall-2 spot of two beams of disk A: 2 complete beams remain, still OK.
  std::vector<WorldSpot> some;
  for (const WorldSpot& s : all)
    if (!(s.label.disk == 0 && s.label.beam < 2 && s.label.end > 0)) some.push_back(s);
  PoseSolution sol = pm.solve(some);
  ASSERT_EQ(sol.status, PoseStatus::kOk);
  expect_pose_near(ground_from_body(rig, sol.world_from_body), truth, 1e-6, 1e-6, "missing");

  // Disk A with one complete beam: normal still oriented, centre from disk B only.
  some.clear();
  for (const WorldSpot& s : all)
    if (!(s.label.disk == 0 && s.label.beam < 3 && s.label.end > 0)) some.push_back(s);
  sol = pm.solve(some);
  ASSERT_EQ(sol.status, PoseStatus::kDegraded);
  EXPECT_EQ(sol.reason, SolveReason::kSingleCenter);
  expect_pose_near(ground_from_body(rig, sol.world_from_body), truth, 1e-6, 1e-6, "one centre");

  // One wall alone sees each fan as a line: no plane.
  some.clear();
  for (const WorldSpot& s : all)
    if (s.wall == 0) some.push_back(s);
  sol = pm.solve(some, &rig.world_from_ground);
  EXPECT_EQ(sol.status, PoseStatus::kInvalid);
  EXPECT_EQ(sol.reason, SolveReason::kDegeneratePlane);

  // Disk A with no complete beam (two beams seen on each wall): its plane is known but the
  // normal's sign needs a prior, and its centre is unknown.
  some.clear();
  for (const WorldSpot& s : all)
    if (s.label.disk == 1 || (s.label.beam < 2) == (s.label.end > 0)) some.push_back(s);
  sol = pm.solve(some);
  EXPECT_EQ(sol.status, PoseStatus::kInvalid);
  EXPECT_EQ(sol.reason, SolveReason::kNoOrientation);
  sol = pm.solve(some, &rig.world_from_ground);
  ASSERT_EQ(sol.status, PoseStatus::kDegraded);
  EXPECT_EQ(sol.reason, SolveReason::kSingleCenter);
  expect_pose_near(ground_from_body(rig, sol.world_from_body), truth, 1e-6, 1e-6, "prior");

  // Two spots on disk B: its plane is undetermined.
  some.clear();
  for (const WorldSpot& s : all)
    if (s.label.disk == 0 || s.label.beam == 0) some.push_back(s);
  sol = pm.solve(some);
  EXPECT_EQ(sol.status, PoseStatus::kInvalid);
  EXPECT_EQ(sol.reason, SolveReason::kTooFewSpots);
}

TEST(Pm, RejectsBadLabelsAndCollinearSpots) {
  const Rig rig = make_rig();
  PmSolver pm(rig.target, SolverOptions{});
  auto spots = world_spots(rig, world_from_body(rig, Rigid3::identity()));
  auto bad = spots;
  bad[0].label.beam = 9;
  EXPECT_EQ(pm.solve(bad).reason, SolveReason::kBadLabel);
  bad = spots;
  bad[1].label = bad[0].label;  // two spots claim one beam end
  EXPECT_EQ(pm.solve(bad).reason, SolveReason::kBadLabel);

  // Three spots of disk B on one line (one beam's ends plus a point between).
  std::vector<WorldSpot> collinear;
  for (const WorldSpot& s : spots)
    if (s.label.disk == 0 || (s.label.beam == 0)) collinear.push_back(s);
  const Vec3 mid =
      0.5 * (collinear.back().point_in_world + collinear[collinear.size() - 2].point_in_world);
  collinear.push_back({{1, 1, +1}, 1, mid});
  const PoseSolution sol = pm.solve(collinear);
  EXPECT_EQ(sol.status, PoseStatus::kInvalid);
  EXPECT_EQ(sol.reason, SolveReason::kDegeneratePlane);
}

TEST(Pm, ProjectionOntoSo3UnderNoise) {
  const Rig rig = make_rig();
  PmSolver pm(rig.target, SolverOptions{});
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 5.0);
  for (int i = 0; i < 200; ++i) {
    auto spots = world_spots(rig, world_from_body(rig, random_ground_pose(rng)));
    for (WorldSpot& s : spots) s.point_in_world += Vec3(g(rng), g(rng), 0);
    const PoseSolution sol = pm.solve(spots);
    ASSERT_EQ(sol.status, PoseStatus::kOk);
    EXPECT_LT(orthonormality_error(sol.world_from_body.rotation), 1e-12);
    EXPECT_GT(sol.world_from_body.rotation.determinant(), 0.0);
  }
}

TEST(SolverOptions, CheckNamesTheOption) {
  SolverOptions o;
  EXPECT_EQ(o.check(), "");
  o.min_spots_per_disk = 2;
  EXPECT_NE(o.check().find("solver.min_spots_per_disk"), std::string::npos);
  o = {};
  o.ml_outlier_p = 0.0;
  EXPECT_NE(o.check().find("solver.ml_outlier_p"), std::string::npos);
}

}  // namespace
}  // namespace planepose
