// Issue 7's numbers on config/paper-sim.yaml: ML against the Cramer-Rao bound and against PM,
// the honesty of its covariance (NEES, 3-sigma containment), and the bound's Euler Jacobian.
#include <gtest/gtest.h>

#include <random>

#include "planepose/config.hpp"
#include "planepose/study.hpp"

namespace planepose {
namespace {

void expect_issue7_numbers(const MonteCarloResult& r, const std::string& what) {
  ASSERT_TRUE(r.has_crlb) << what;
  const MethodResult& ml = r.method("ML");
  const MethodResult& pm = r.method("PM");
  const MethodResult& ls = r.method("PM-LS");
  EXPECT_EQ(ml.errors.failures, 0) << what;
  for (int k = 0; k < kNumErrorKeys; ++k)
    EXPECT_NEAR(ml.errors.rms[k] / r.crlb_rms[k], 1.0, 0.15) << what << " " << kErrorKeyNames[k];
  for (int k : {kXmm, kYmm, kZmm}) {
    EXPECT_LE(ml.errors.rms[k], 0.75 * pm.errors.rms[k]) << what << " " << kErrorKeyNames[k];
    EXPECT_LE(ml.errors.rms[k], ls.errors.rms[k]) << what << " " << kErrorKeyNames[k];
  }
  ASSERT_TRUE(ml.has_covariance);
  EXPECT_NEAR(ml.nees_mean, 6.0, 0.6) << what;
  for (int k = 0; k < kNumErrorKeys; ++k)
    EXPECT_GE(ml.within_3sigma[k], 0.99) << what << " " << kErrorKeyNames[k];
}

MonteCarloOptions study(double noise_3d_mm, double noise_px) {
  MonteCarloOptions o;  // paper-5.1 motion at 100 Hz for 10 s
  o.trials = 10;
  o.seed = 7;
  o.noise_3d_mm = noise_3d_mm;
  o.noise_px = noise_px;
  o.predict = false;  // the bound is ML's prediction; PM's is tested elsewhere
  return o;
}

TEST(MlStudy, InWallNoiseMeetsTheBound) {
  const Config c = load_config(std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-sim.yaml");
  expect_issue7_numbers(run_montecarlo(c.rig, c.solver, study(2.0, 0.0)), "noise_3d_mm 2");
}

TEST(MlStudy, ImageNoiseMeetsTheBound) {
  const Config c = load_config(std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-sim.yaml");
  // Image noise alone (ML fits the centroids), and on top of the in-wall noise (ML fits wall
  // points with the image noise carried onto the wall).
  expect_issue7_numbers(run_montecarlo(c.rig, c.solver, study(0.0, 0.5)), "noise_px 0.5");
  expect_issue7_numbers(run_montecarlo(c.rig, c.solver, study(2.0, 0.5)),
                        "noise_3d_mm 2 + noise_px 0.5");
}

TEST(MlStudy, BoundScalesWithTheNoise) {
  const Config c = load_config(std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-sim.yaml");
  const Trajectory traj(TrajectoryKind::kPaper51);
  const CrlbSummary a = trajectory_crlb(c.rig, traj, 10.0, 10.0, {1.0, 0.0});
  const CrlbSummary b = trajectory_crlb(c.rig, traj, 10.0, 10.0, {3.0, 0.0});
  EXPECT_EQ(a.failures, 0);
  EXPECT_EQ(a.instants, 100);
  for (int k = 0; k < kNumErrorKeys; ++k) {
    EXPECT_GT(a.rms[k], 0.0);
    EXPECT_NEAR(b.rms[k] / a.rms[k], 3.0, 1e-9);
    EXPECT_GE(a.worst[k], a.rms[k]);
  }
}

TEST(ErrorVariances, EulerJacobianMatchesFiniteDifferences) {
  // A covariance v v^T along one left-perturbation direction v gives variances (de_k/ds)^2 for
  // the error keys e_k of exp(s v) R.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 50; ++i) {
    const Rigid3 pose{rotation_from_euler({0.4 * u(rng), 0.6 * u(rng), 0.4 * u(rng), false}),
                      Vec3(u(rng), u(rng), u(rng))};
    Vec6 v;
    for (int k = 0; k < 6; ++k) v[k] = u(rng);
    const ErrorVector var = error_variances(v * v.transpose(), pose);
    const double h = 1e-6;
    const Rigid3 plus{exp_so3(h * v.head<3>()) * pose.rotation, pose.translation + h * v.tail<3>()};
    const Rigid3 minus{exp_so3(-h * v.head<3>()) * pose.rotation,
                       pose.translation - h * v.tail<3>()};
    const ErrorVector ep = pose_error(plus, pose), em = pose_error(minus, pose);
    for (int k = 0; k < kNumErrorKeys; ++k) {
      const double d = (ep[k] - em[k]) / (2 * h);
      EXPECT_NEAR(std::sqrt(var[k]), std::abs(d), 1e-5 * (1 + std::abs(d))) << kErrorKeyNames[k];
    }
  }
}

}  // namespace
}  // namespace planepose
