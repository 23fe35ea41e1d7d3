// The rate filter (rates.hpp) on synthetic pose streams: poses of a known motion with noise of a
// known ground-frame covariance, as the ML solver reports it (left perturbation, docs/lcm.md).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "planepose/rates.hpp"
#include "planepose/trajectory.hpp"

namespace planepose {
namespace {

constexpr int64_t kPeriodNs = 10'000'000;

// The ML poses' noise on the default rig's paper-5.2 run (tests/pipeline/test_pipeline_ml.cpp
// prints it): sigmas about the ground x, y, z axes and along them.
Mat6 paper_pose_covariance() {
  Vec6 sigma;
  sigma << deg_to_rad(0.0007), deg_to_rad(0.0003), deg_to_rad(0.0027), 0.05, 0.02, 0.18;
  return sigma.cwiseProduct(sigma).asDiagonal();
}

Rigid3 noisy(const Rigid3& truth, const Mat6& covariance, std::mt19937_64* rng) {
  const Eigen::LLT<Mat6> llt(covariance);
  std::normal_distribution<double> n01;
  Vec6 z;
  for (int i = 0; i < 6; ++i) z[i] = n01(*rng);
  const Vec6 e = llt.matrixL() * z;
  return {exp_so3(e.head<3>()) * truth.rotation, truth.translation + e.tail<3>()};
}

// A motion with its rates: paper-5.2's attitude and, unlike it, a translation (sines of 50, 20
// and 10 mm at 0.1, 0.15 and 0.25 Hz), so that the linear rates have something to follow.
struct Motion {
  Trajectory attitude = *Trajectory::named("paper-5.2");
  bool moves = true;
  Rigid3 pose(double t) const {
    Rigid3 g = attitude.ground_from_body(t);
    if (moves)
      g.translation = Vec3(50 * std::sin(0.2 * kPi * t), 20 * std::cos(0.3 * kPi * t),
                           10 * std::sin(0.5 * kPi * t));
    return g;
  }
  BodyRates rates(double t) const {
    BodyRates r = attitude.rates(t);
    if (moves)
      r.velocity_in_ground =
          Vec3(50 * 0.2 * kPi * std::cos(0.2 * kPi * t), -20 * 0.3 * kPi * std::sin(0.3 * kPi * t),
               10 * 0.5 * kPi * std::cos(0.5 * kPi * t));
    return r;
  }
};

struct RateRun {
  int n = 0;  // poses with rates
  Vec3 angular_rms_deg_s = Vec3::Zero(), angular_mean_deg_s = Vec3::Zero();
  Vec3 linear_rms_mm_s = Vec3::Zero();
  double angular_nees = 0, linear_nees = 0;
};

// `seconds` of `motion` at 100 Hz through a filter, every pose with `covariance`.
RateRun run(const Motion& motion, double seconds, const Mat6& covariance,
            const RateOptions& options, uint64_t seed) {
  RateFilter filter(options);
  std::mt19937_64 rng(seed);
  RateRun r;
  Vec3 sum = Vec3::Zero(), sq = Vec3::Zero(), vsq = Vec3::Zero();
  const int poses = static_cast<int>(std::lround(seconds * 1e9 / kPeriodNs));
  for (int k = 0; k < poses; ++k) {
    const double t = static_cast<double>(k) * kPeriodNs * 1e-9;
    const Rigid3 measured = noisy(motion.pose(t), covariance, &rng);
    const RateEstimate e =
        filter.update(k * kPeriodNs, RateInput::kMeasurement, measured, covariance);
    if (!e.valid) continue;
    const BodyRates truth = motion.rates(t);
    const Vec3 ew = e.angular_velocity_in_body - truth.angular_velocity_in_body;
    const Vec3 ev = e.velocity_in_ground - truth.velocity_in_ground;
    sum += ew;
    sq += ew.cwiseProduct(ew);
    vsq += ev.cwiseProduct(ev);
    r.angular_nees += ew.dot(e.covariance.topLeftCorner<3, 3>().ldlt().solve(ew));
    r.linear_nees += ev.dot(e.covariance.bottomRightCorner<3, 3>().ldlt().solve(ev));
    ++r.n;
  }
  r.angular_rms_deg_s = (sq / r.n).cwiseSqrt() * (180 / kPi);
  r.angular_mean_deg_s = sum / r.n * (180 / kPi);
  r.linear_rms_mm_s = (vsq / r.n).cwiseSqrt();
  r.angular_nees /= r.n;
  r.linear_nees /= r.n;
  std::printf(
      "[rates] %d poses: angular RMS %.4f %.4f %.4f deg/s, mean %+.4f %+.4f %+.4f deg/s, NEES "
      "%.3f; linear RMS %.4f %.4f %.4f mm/s, NEES %.3f\n",
      r.n, r.angular_rms_deg_s[0], r.angular_rms_deg_s[1], r.angular_rms_deg_s[2],
      r.angular_mean_deg_s[0], r.angular_mean_deg_s[1], r.angular_mean_deg_s[2], r.angular_nees,
      r.linear_rms_mm_s[0], r.linear_rms_mm_s[1], r.linear_rms_mm_s[2], r.linear_nees);
  return r;
}

// The numbers, here on synthetic poses of the pipeline's noise over the pipeline test's
// 10 s (the pipeline's own run is in tests/pipeline/test_pipeline_ml.cpp): RMS <= 0.1 deg/s and
// |mean| <= 0.02 deg/s per axis, NEES within 20 % of 3 for both rates, over every pose with
// rates from the first on, for several noise draws.
TEST(RateFilter, PaperMotionFromNoisyPosesIsAccurateAndHonest) {
  for (uint64_t seed : {1, 2, 3, 4}) {
    const RateRun r = run(Motion{}, 10.0, paper_pose_covariance(), RateOptions{}, seed);
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(r.angular_rms_deg_s[k], 0.1) << "axis " << k << ", seed " << seed;
      EXPECT_LE(std::abs(r.angular_mean_deg_s[k]), 0.02) << "axis " << k << ", seed " << seed;
    }
    EXPECT_NEAR(r.angular_nees, 3.0, 0.6) << "seed " << seed;
    EXPECT_NEAR(r.linear_nees, 3.0, 0.6) << "seed " << seed;
  }
}

// The adaptation is what keeps the covariance honest when the densities the filter starts from
// are wrong by far: from 100 times too much and 100 times too little jerk it ends honest too
// (over the whole minute, the start included).
TEST(RateFilter, AdaptationMakesTheCovarianceHonestFromAWrongStart) {
  for (double factor : {100.0, 0.01}) {
    RateOptions o;
    o.angular_jerk_psd *= factor;
    o.linear_jerk_psd *= factor;
    const RateRun r = run(Motion{}, 60.0, paper_pose_covariance(), o, 11);
    EXPECT_NEAR(r.angular_nees, 3.0, 0.6) << "start x" << factor;
    EXPECT_NEAR(r.linear_nees, 3.0, 0.6) << "start x" << factor;
    for (int k = 0; k < 3; ++k) EXPECT_LE(r.angular_rms_deg_s[k], 0.1) << "start x" << factor;
  }
}

// Without adaptation the covariance is only as honest as the density given: far too much jerk
// makes it pessimistic (NEES well below 3), far too little optimistic. The adaptation above is
// what the honesty rests on, not the default.
TEST(RateFilter, WithoutAdaptationTheDensityDecidesTheHonesty) {
  RateOptions o;
  o.adapt = false;
  o.angular_jerk_psd = 1e-1;
  EXPECT_LT(run(Motion{}, 10.0, paper_pose_covariance(), o, 5).angular_nees, 2.0);
  o.angular_jerk_psd = 1e-6;
  EXPECT_GT(run(Motion{}, 10.0, paper_pose_covariance(), o, 5).angular_nees, 6.0);
}

// Restarts do not bias the densities: only states past the start's transient take part in the
// adaptation. A stream with a 60-ms gap every 30 poses (about 200 restarts in a minute) keeps an
// honest covariance, as the stream without gaps does.
TEST(RateFilter, FrequentRestartsKeepTheCovarianceHonest) {
  const Motion motion;
  const Mat6 c = paper_pose_covariance();
  RateFilter gappy;
  std::mt19937_64 rng(17);
  int64_t t_ns = 0;
  double nees = 0;
  int n = 0;
  for (int64_t k = 0; k < 6000; ++k) {
    const double t = k * 0.01;
    t_ns += k % 30 == 0 && k > 0 ? 6 * kPeriodNs : kPeriodNs;
    const RateEstimate e =
        gappy.update(t_ns, RateInput::kMeasurement, noisy(motion.pose(t), c, &rng), c);
    if (!e.valid) continue;
    const Vec3 ew = e.angular_velocity_in_body - motion.rates(t).angular_velocity_in_body;
    nees += ew.dot(e.covariance.topLeftCorner<3, 3>().ldlt().solve(ew));
    ++n;
  }
  std::printf("[rates] %d restarts, %d poses with rates: angular NEES %.3f\n",
              static_cast<int>(gappy.restarts()), n, nees / n);
  EXPECT_GE(gappy.restarts(), 190);
  EXPECT_NEAR(nees / n, 3.0, 0.6);
}

// A rotation at a constant rate about a tilted axis and a constant velocity, measured without
// noise: the filter's rates are the motion's, to the prior's leftover.
TEST(RateFilter, ConstantRatesAreRecovered) {
  const Vec3 w_body(0.1, -0.05, 0.2);  // rad/s
  const Vec3 v(30.0, -10.0, 5.0);      // mm/s
  const Mat3 start = exp_so3(Vec3(0.3, 0.2, -0.1));
  Mat6 c = Mat6::Identity() * 1e-14;
  RateFilter filter;
  RateEstimate e;
  for (int k = 0; k < 50; ++k) {
    const double t = k * 0.01;
    const Rigid3 pose{start * exp_so3(w_body * t), v * t};
    e = filter.update(k * kPeriodNs, RateInput::kMeasurement, pose, c);
    EXPECT_EQ(e.valid, k >= 2) << k;
  }
  EXPECT_LT((e.angular_velocity_in_body - w_body).norm(), 1e-6);
  EXPECT_LT((e.velocity_in_ground - v).norm(), 1e-4);
  EXPECT_EQ(e.updates_since_reset, 50);
  EXPECT_EQ(filter.restarts(), 0);
}

// No pose, no rates; a gap or a step back in time restarts the filter, which then needs three
// poses again; a pose without a covariance worth using carries the predicted rates, with a
// covariance that grows.
TEST(RateFilter, GapsRestartAndPosesWithoutAPoseHaveNoRates) {
  const Motion motion;
  const Mat6 c = paper_pose_covariance();
  RateFilter filter;
  auto pose_at = [&](int64_t k) { return motion.pose(k * kPeriodNs * 1e-9); };
  RateEstimate e;
  for (int64_t k = 0; k < 100; ++k)
    e = filter.update(k * kPeriodNs, RateInput::kMeasurement, pose_at(k), c);
  ASSERT_TRUE(e.valid);
  const double var = e.covariance(2, 2);
  EXPECT_FALSE(filter.update(100 * kPeriodNs, RateInput::kNone, Rigid3{}, c).valid);
  const RateEstimate p = filter.update(101 * kPeriodNs, RateInput::kPredictOnly, Rigid3{}, c);
  ASSERT_TRUE(p.valid);
  EXPECT_GT(p.covariance(2, 2), var);
  EXPECT_EQ(filter.restarts(), 0);
  // Within max_gap_periods (5, 50 ms at the default 10 ms) of the last step: no restart.
  EXPECT_TRUE(filter.update(105 * kPeriodNs, RateInput::kMeasurement, pose_at(105), c).valid);
  EXPECT_EQ(filter.restarts(), 0);
  // 60 ms: a restart, and rates again from the third pose.
  EXPECT_FALSE(filter.update(111 * kPeriodNs, RateInput::kMeasurement, pose_at(111), c).valid);
  EXPECT_EQ(filter.restarts(), 1);
  EXPECT_FALSE(filter.update(112 * kPeriodNs, RateInput::kMeasurement, pose_at(112), c).valid);
  EXPECT_TRUE(filter.update(113 * kPeriodNs, RateInput::kMeasurement, pose_at(113), c).valid);
  // Back in time: a restart.
  EXPECT_FALSE(filter.update(50 * kPeriodNs, RateInput::kMeasurement, pose_at(50), c).valid);
  EXPECT_EQ(filter.restarts(), 2);
  // The limit is in frame periods: at 20 Hz, 50-ms steps are no gap.
  RateFilter slow(RateOptions{}, 50'000'000);
  for (int64_t k = 0; k < 10; ++k)
    EXPECT_EQ(slow.update(k * 50'000'000, RateInput::kMeasurement, pose_at(5 * k), c).valid,
              k >= 2);
  EXPECT_EQ(slow.restarts(), 0);
  // A restart cannot start from a prediction.
  filter.reset();
  EXPECT_FALSE(filter.update(200 * kPeriodNs, RateInput::kPredictOnly, pose_at(200), c).valid);
}

// An OK pose without covariance (the PM solver) is measured with the configured sigmas.
TEST(RateFilter, PosesWithoutCovarianceUseTheConfiguredSigmas) {
  const Motion motion;
  RateOptions o;
  o.sigma_without_covariance_deg = 0.003;
  o.sigma_without_covariance_mm = 0.2;
  RateFilter filter(o);
  std::mt19937_64 rng(3);
  Vec6 sigma;
  sigma << Vec3::Constant(deg_to_rad(0.003)), Vec3::Constant(0.2);
  const Mat6 c = sigma.cwiseProduct(sigma).asDiagonal();
  double sq = 0;
  int n = 0;
  for (int64_t k = 0; k < 2000; ++k) {
    const double t = k * kPeriodNs * 1e-9;
    const RateEstimate e = filter.update(k * kPeriodNs, RateInput::kUncovaried,
                                         noisy(motion.pose(t), c, &rng), Mat6::Zero());
    if (k < 2) {
      EXPECT_FALSE(e.valid);
    }
    if (!e.valid) continue;
    const Vec3 err = e.angular_velocity_in_body - motion.rates(t).angular_velocity_in_body;
    sq += err.squaredNorm();
    ++n;
  }
  EXPECT_EQ(n, 1998);
  EXPECT_LE(rad_to_deg(std::sqrt(sq / n / 3)), 0.1);
}

TEST(RateFilter, DisabledGivesNoRates) {
  RateOptions o;
  o.enabled = false;
  RateFilter filter(o);
  for (int64_t k = 0; k < 5; ++k)
    EXPECT_FALSE(
        filter.update(k * kPeriodNs, RateInput::kMeasurement, Rigid3{}, Mat6::Identity()).valid);
}

TEST(RateOptions, CheckNamesTheKey) {
  EXPECT_EQ(RateOptions{}.check(), "");
  RateOptions o;
  o.adapt_gain = 0.0;
  EXPECT_NE(o.check().find("rates.adapt_gain"), std::string::npos) << o.check();
  o = {};
  o.angular_jerk_psd = -1;
  EXPECT_NE(o.check().find("rates.angular_jerk_psd"), std::string::npos) << o.check();
  o = {};
  o.adapt_range = 0.5;
  EXPECT_NE(o.check().find("rates.adapt_range"), std::string::npos) << o.check();
}

}  // namespace
}  // namespace planepose
