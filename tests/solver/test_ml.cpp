// The ML refinement, its covariance and the Cramer-Rao bound: the forward model against the
// rig's, the analytic Jacobian against central differences, exact recovery without noise,
// invariance under a rigid motion of the whole rig, outliers, the chi-square test and NEES.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "planepose/solver.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

using testing::make_rig;
using testing::RigSpec;

Rigid3 pose_at(const Rig& rig, double a_deg, double b_deg, double g_deg, const Vec3& dp) {
  const Rigid3 ground{
      rotation_from_euler({deg_to_rad(a_deg), deg_to_rad(b_deg), deg_to_rad(g_deg), false}), dp};
  return world_from_body(rig, ground);
}

// Noise-free image observations of every spot a camera sees, at pixel sigma `sigma_px`.
std::vector<Observation> image_observations(const Rig& rig, const Rigid3& pose, double sigma_px) {
  std::vector<Observation> out;
  for (const PredictedPixel& p : predict_pixels(rig, pose)) {
    Observation o;
    o.label = p.spot.label;
    o.wall = p.spot.wall;
    o.camera = p.camera;
    o.space = ObservationSpace::kImage;
    o.value = p.pixel;
    o.covariance = sigma_px * sigma_px * Mat2::Identity();
    out.push_back(o);
  }
  return out;
}

std::vector<Observation> wall_observations(const Rig& rig, const Rigid3& pose, double sigma_mm) {
  std::vector<Observation> out;
  for (const PredictedSpot& s : predict_spots(rig, pose)) {
    out.push_back(wall_observation(s, sigma_mm * sigma_mm * Mat2::Identity()));
  }
  return out;
}

Rigid3 perturbed(const Rigid3& p, const Vec3& dtheta, const Vec3& dt) {
  return {exp_so3(dtheta) * p.rotation, p.translation + dt};
}

double angle_deg(const Rigid3& a, const Rigid3& b) {
  return rad_to_deg(log_so3(a.rotation * b.rotation.transpose()).norm());
}

TEST(MlForwardModel, MatchesTheRigsPredictionOfPixelsAndWallPoints) {
  const Rig rig = make_rig({.wall2_tilt_deg = 3.0});
  const Rigid3 pose = pose_at(rig, 7, -12, 4, {40, -30, 60});
  const auto pixels = predict_pixels(rig, pose);
  ASSERT_EQ(pixels.size(), 16u);
  for (const Observation& o : image_observations(rig, pose, 0.1)) {
    Vec2 pred;
    ASSERT_TRUE(predict_observation(rig, o, pose, &pred));
    EXPECT_LT((pred - o.value).norm(), 1e-8);
  }
  for (const Observation& o : wall_observations(rig, pose, 1.0)) {
    Vec2 pred;
    ASSERT_TRUE(predict_observation(rig, o, pose, &pred));
    EXPECT_LT((pred - o.value).norm(), 1e-8);
  }
}

TEST(MlForwardModel, AnalyticJacobianMatchesCentralDifferences) {
  const Rig rig = make_rig({.wall2_tilt_deg = 3.0});
  const Rigid3 pose = pose_at(rig, -8, 15, -6, {-50, 20, 80});
  std::vector<Observation> obs = image_observations(rig, pose, 0.1);
  const auto wall = wall_observations(rig, pose, 1.0);
  obs.insert(obs.end(), wall.begin(), wall.end());
  for (const Observation& o : obs) {
    Vec2 pred;
    Mat26 j;
    ASSERT_TRUE(predict_observation(rig, o, pose, &pred, &j));
    Mat26 num;
    for (int k = 0; k < 6; ++k) {
      const double h = k < 3 ? 1e-7 : 1e-4;  // rad, mm
      Vec3 dth = Vec3::Zero(), dt = Vec3::Zero();
      (k < 3 ? dth : dt)(k % 3) = h;
      Vec2 plus, minus;
      ASSERT_TRUE(predict_observation(rig, o, perturbed(pose, dth, dt), &plus));
      ASSERT_TRUE(predict_observation(rig, o, perturbed(pose, -dth, -dt), &minus));
      num.col(k) = (plus - minus) / (2 * h);
    }
    EXPECT_LT((j - num).norm(), 1e-6 * j.norm() + 1e-9) << "analytic\n"
                                                        << j << "\nnumeric\n"
                                                        << num;
  }
}

TEST(MlSolver, RecoversTheExactPoseWithoutNoise) {
  const Rig rig = make_rig({.wall2_tilt_deg = 3.0});
  MlSolver solver(rig, SolverOptions{});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 20; ++i) {
    const Rigid3 truth = pose_at(rig, 10 * u(rng), 20 * u(rng), 10 * u(rng),
                                 Vec3(200 * u(rng), 200 * u(rng), 200 * u(rng)));
    // A start well off the truth (1 deg, 20 mm), as from a poor PM pose.
    const Rigid3 start = perturbed(truth, Vec3(0.01, -0.01, 0.01), Vec3(20, -15, 10));
    for (int space = 0; space < 2; ++space) {
      const auto obs =
          space == 0 ? image_observations(rig, truth, 0.1) : wall_observations(rig, truth, 2.0);
      const MlSolution& s = solver.solve(obs, start);
      ASSERT_EQ(s.status, MlStatus::kOk);
      EXPECT_EQ(s.used, static_cast<int>(obs.size()));
      EXPECT_LT((s.world_from_body.translation - truth.translation).norm(), 1e-6);
      EXPECT_LT(angle_deg(s.world_from_body, truth), 1e-8);
      EXPECT_LT(s.chi2, 1e-10);
    }
  }
}

TEST(MlSolver, InvariantUnderARigidMotionOfTheWholeRig) {
  const Rig rig = make_rig({.wall2_tilt_deg = 3.0});
  // The same rig and scene seen from another world frame.
  const Rigid3 t{rotation_from_euler({0.3, -0.2, 0.5, false}), Vec3(1000, -500, 250)};
  Rig moved = rig;
  for (Wall& w : moved.walls) w.world_from_wall = t * w.world_from_wall;
  moved.world_from_ground = t * rig.world_from_ground;

  const Rigid3 truth = pose_at(rig, 6, -14, 3, {30, 10, -40});
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 0.15);
  auto obs = image_observations(rig, truth, 0.15);
  for (Observation& o : obs) o.value += Vec2(g(rng), g(rng));
  const Rigid3 start = perturbed(truth, Vec3(0.002, 0.001, -0.002), Vec3(3, -2, 4));

  MlSolver a(rig, SolverOptions{}), b(moved, SolverOptions{});
  const MlSolution sa = a.solve(obs, start);
  const MlSolution sb = b.solve(obs, t * start);
  ASSERT_EQ(sa.status, MlStatus::kOk);
  ASSERT_EQ(sb.status, MlStatus::kOk);
  const Rigid3 back = t.inverse() * sb.world_from_body;
  // The two solves agree to within where each one's stopping rule leaves it: a last step that
  // changes the cost by under 1e-10 of it (ml.cpp, function_tolerance) stops within about
  // sqrt(1e-10 chi2) of the optimum in the pose's own metric (its covariance), per solve; the
  // difference in that metric (world-frame perturbation: rotation vector, then translation).
  // Measured 1.5e-6 mm apart with clang's floating point, 5e-7 with GCC's.
  Vec6 d;
  const Eigen::AngleAxisd turn(back.rotation * sa.world_from_body.rotation.transpose());
  d << turn.angle() * turn.axis(), back.translation - sa.world_from_body.translation;
  const double apart = std::sqrt(d.dot(sa.covariance_world.ldlt().solve(d)));
  const double stop = 2 * std::sqrt(1e-10 * std::max(1.0, sa.chi2));
  std::printf(
      "invariance: translations %.2e mm apart, %.2e in the pose's metric; stopping rule "
      "%.2e\n",
      (back.translation - sa.world_from_body.translation).norm(), apart, stop);
  EXPECT_LT(apart, stop);
  EXPECT_LT(angle_deg(back, sa.world_from_body), 1e-8);
  EXPECT_NEAR(sa.chi2, sb.chi2, 1e-8 * (1 + sa.chi2));
  // Covariances: the world frame turns by t; the ground frame does not change at all.
  Mat6 rot = Mat6::Zero();
  rot.topLeftCorner<3, 3>() = t.rotation;
  rot.bottomRightCorner<3, 3>() = t.rotation;
  const Mat6 expect = rot * sa.covariance_world * rot.transpose();
  EXPECT_LT((sb.covariance_world - expect).norm(), 1e-6 * expect.norm());
  const Mat6 ga = covariance_in_ground(rig, sa.covariance_world);
  const Mat6 gb = covariance_in_ground(moved, sb.covariance_world);
  EXPECT_LT((ga - gb).norm(), 1e-6 * ga.norm());
}

TEST(MlSolver, FlagsAndExcludesAnOutlier) {
  const Rig rig = make_rig();
  const Rigid3 truth = pose_at(rig, -4, 9, 2, {10, 0, 20});
  MlSolver solver(rig, SolverOptions{});
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 0.1);
  auto obs = image_observations(rig, truth, 0.1);
  for (Observation& o : obs) o.value += Vec2(g(rng), g(rng));
  const MlSolution clean = solver.solve(obs, truth);
  ASSERT_EQ(clean.status, MlStatus::kOk);
  const Rigid3 clean_pose = clean.world_from_body;
  // One spot 3 px (30 sigma) off: a false detection taken for the beam.
  obs[5].value += Vec2(2.4, -1.8);
  const MlSolution& s = solver.solve(obs, truth);
  EXPECT_EQ(s.status, MlStatus::kOutliers);
  for (size_t i = 0; i < obs.size(); ++i) EXPECT_EQ(s.outlier[i], i == 5 ? 1 : 0) << i;
  EXPECT_GT(s.normalized_residual[5], 20.0);
  EXPECT_EQ(s.used, static_cast<int>(obs.size()) - 1);
  // Excluded, not down-weighted: the pose is the one of the other 15 spots, within a small
  // fraction of its own uncertainty of the clean solve.
  EXPECT_LT((s.world_from_body.translation - clean_pose.translation).norm(), 0.5);
  EXPECT_LT(angle_deg(s.world_from_body, clean_pose), 2e-3);
}

TEST(MlSolver, ChiSquareTestRejectsAnUnderstatedNoise) {
  const Rig rig = make_rig();
  const Rigid3 truth = pose_at(rig, 3, -6, 1, {0, 5, 0});
  MlSolver solver(rig, SolverOptions{});
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 0.4);  // four times what the covariances claim
  int inconsistent = 0;
  for (int i = 0; i < 20; ++i) {
    auto obs = image_observations(rig, truth, 0.1);
    for (Observation& o : obs) o.value += Vec2(g(rng), g(rng));
    inconsistent += solver.solve(obs, truth).status == MlStatus::kInconsistent;
  }
  EXPECT_GE(inconsistent, 19);
}

TEST(MlSolver, CovarianceIsHonestAndMeetsTheBound) {
  // NEES over noisy solves averages 6 (within 10%) and the covariance equals the Cramer-Rao
  // bound of the same observations at the truth.
  const Rig rig = make_rig({.wall2_tilt_deg = 3.0});
  MlSolver solver(rig, SolverOptions{});
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1, 1);
  double nees = 0.0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const Rigid3 truth = pose_at(rig, 10 * u(rng), 20 * u(rng), 10 * u(rng), Vec3::Zero());
    auto obs = image_observations(rig, truth, 0.2);
    // Correlated, anisotropic centroid noise, as the detector reports for elongated spots.
    Mat2 c;
    c << 0.04, 0.012, 0.012, 0.02;
    const Mat2 l = c.llt().matrixL();
    for (Observation& o : obs) {
      o.covariance = c;
      o.value += l * Vec2(g(rng), g(rng));
    }
    const MlSolution& s = solver.solve(obs, truth);
    ASSERT_NE(s.status, MlStatus::kFailed);
    Vec6 e;
    e.head<3>() = log_so3(s.world_from_body.rotation * truth.rotation.transpose());
    e.tail<3>() = s.world_from_body.translation - truth.translation;
    nees += e.dot(s.covariance_world.ldlt().solve(e));
    if (i < 5) {
      const PoseCrlb b = pose_crlb(rig, truth, obs);
      ASSERT_TRUE(b.ok);
      for (int k = 0; k < 6; ++k)
        EXPECT_NEAR(s.covariance_world(k, k), b.covariance(k, k), 0.01 * b.covariance(k, k));
    }
  }
  EXPECT_NEAR(nees / n, 6.0, 0.6);
}

TEST(MlSolver, FailsCleanlyOnTooFewSpots) {
  const Rig rig = make_rig();
  const Rigid3 truth = pose_at(rig, 0, 0, 0, Vec3::Zero());
  auto obs = image_observations(rig, truth, 0.1);
  obs.resize(2);
  MlSolver solver(rig, SolverOptions{});
  EXPECT_EQ(solver.solve(obs, truth).status, MlStatus::kFailed);
  EXPECT_FALSE(pose_crlb(rig, truth, obs).ok);
}

TEST(ChiSquare, UpperTailMatchesTables) {
  EXPECT_NEAR(chi2_upper_tail(5.991, 2), 0.05, 1e-4);  // 2 dof: exp(-x/2)
  EXPECT_NEAR(chi2_upper_tail(18.307, 10), 0.05, 1e-4);
  EXPECT_NEAR(chi2_upper_tail(3.940, 10), 0.95, 1e-4);
  EXPECT_NEAR(chi2_upper_tail(43.773, 30), 0.05, 1e-4);
  EXPECT_NEAR(chi2_upper_tail(0.0, 4), 1.0, 1e-12);
}

}  // namespace
}  // namespace planepose
