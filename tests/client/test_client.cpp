// planepose::client::PoseBuffer (include/planepose/client.hpp): interpolation, extrapolation with
// the rates, the grown covariance, and a status that is never OK from a DEGRADED pose, a gap or
// a horizon past the limit. Built as C++17 and without Eigen, as a consumer would build it.
#include <gtest/gtest.h>

#include <cmath>

#include "planepose/client.hpp"

namespace planepose {
namespace {

using client::Answer;
using client::PoseBuffer;
namespace d = client::detail;

constexpr int64_t kT0 = 1'700'000'000'000'000;  // us
constexpr int64_t kStepUs = 10'000;
const double kW[3] = {0.1, -0.25, 0.2};   // rad/s, body
const double kV[3] = {30.0, -10.0, 5.0};  // mm/s, ground
const d::Q kQ0 = d::normalized({0.9, 0.1, -0.3, 0.2});

// The motion at t seconds: a constant body rate about a tilted axis, a constant velocity.
d::Q attitude(double t) {
  const double turn[3] = {kW[0] * t, kW[1] * t, kW[2] * t};
  return d::mul(kQ0, d::exp_rv(turn));
}

pose_t pose_at(int64_t k, int8_t status = pose_t::OK, bool rates = true) {
  pose_t m{};
  m.utime = kT0 + k * kStepUs;
  m.seq = k;
  m.status = status;
  const double t = static_cast<double>(k) * kStepUs * 1e-6;
  const d::Q q = attitude(t);
  m.orientation[0] = q.w, m.orientation[1] = q.x, m.orientation[2] = q.y, m.orientation[3] = q.z;
  for (int i = 0; i < 3; ++i) m.position_mm[i] = 100.0 * i + kV[i] * t;
  for (int i = 0; i < 6; ++i) m.covariance[7 * i] = i < 3 ? 1e-8 : 1e-2;
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 3; ++i) {
    m.angular_velocity[i] = rates ? kW[i] : nan;
    m.velocity_mm_s[i] = rates ? kV[i] : nan;
  }
  if (rates)
    for (int i = 0; i < 6; ++i) m.rates_covariance[7 * i] = i < 3 ? 1e-6 : 4.0;
  return m;
}

// Rotation angle between the answer's attitude and q, rad.
double angle_to(const Answer& a, const d::Q& q) {
  const d::Q r =
      d::mul({a.orientation[0], -a.orientation[1], -a.orientation[2], -a.orientation[3]}, q);
  return 2 * std::atan2(std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z), std::abs(r.w));
}

TEST(PoseBuffer, InterpolatesAndExtrapolatesAConstantRateMotionExactly) {
  PoseBuffer b;
  for (int64_t k = 0; k < 20; ++k) ASSERT_TRUE(b.add(pose_at(k)));
  for (const double t_ms : {50.0, 53.7, 189.99, 190.0}) {
    const Answer a = b.at(kT0 + static_cast<int64_t>(std::lround(t_ms * 1e3)));
    const double t = std::lround(t_ms * 1e3) * 1e-6;
    EXPECT_EQ(+a.status, Answer::OK) << t_ms << " " << a.why;
    EXPECT_LT(angle_to(a, attitude(t)), 1e-12) << t_ms;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.position_mm[i], 100.0 * i + kV[i] * t, 1e-9);
  }
  EXPECT_EQ(+b.at(kT0 + 55'000).kind, Answer::INTERPOLATED);
  // 10 ms past the newest pose (190 ms): the rates carry it on.
  const Answer e = b.at(kT0 + 200'000);
  EXPECT_EQ(+e.status, Answer::OK) << e.why;
  EXPECT_EQ(e.kind, Answer::EXTRAPOLATED);
  EXPECT_NEAR(e.horizon_ms, 10.0, 1e-12);
  EXPECT_LT(angle_to(e, attitude(0.2)), 1e-12);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(e.position_mm[i], 100.0 * i + kV[i] * 0.2, 1e-9);
    EXPECT_EQ(e.angular_velocity[i], kW[i]);
  }
}

// Past the newest pose the covariance grows with the horizon h by the rates' covariance: h² C_v
// for the position, h² R C_w Rᵀ for the rotation (isotropic here, so h² C_w).
TEST(PoseBuffer, CovarianceGrowsWithTheHorizon) {
  PoseBuffer b;
  for (int64_t k = 0; k < 5; ++k) b.add(pose_at(k));
  const Answer at_pose = b.at(kT0 + 4 * kStepUs);
  EXPECT_NEAR(at_pose.covariance[0], 1e-8, 1e-20);
  for (const double h : {0.005, 0.01, 0.02}) {
    const Answer a = b.at(kT0 + 4 * kStepUs + static_cast<int64_t>(h * 1e6));
    EXPECT_NEAR(a.covariance[0], 1e-8 + 1e-6 * h * h, 1e-18) << h;
    EXPECT_NEAR(a.covariance[14], 1e-8 + 1e-6 * h * h, 1e-18) << h;
    EXPECT_NEAR(a.covariance[21], 1e-2 + 4.0 * h * h, 1e-12) << h;
    EXPECT_NEAR(a.covariance[1], 0.0, 1e-18);
  }
}

TEST(PoseBuffer, NeverOkFromADegradedPoseAGapOrBeyondTheLimit) {
  {
    PoseBuffer b;
    b.add(pose_at(0));
    b.add(pose_at(1, pose_t::DEGRADED));
    b.add(pose_at(2));
    const Answer between = b.at(kT0 + 15'000);
    EXPECT_EQ(+between.status, Answer::DEGRADED);
    EXPECT_STREQ(between.why, "from a DEGRADED pose");
    EXPECT_EQ(+b.at(kT0 + 5'000).status, Answer::DEGRADED);  // between 0 and 1
    EXPECT_EQ(+b.at(kT0 + 20'000).status, Answer::OK);       // pose 2 itself
    EXPECT_EQ(+b.at(kT0 + 25'000).status, Answer::OK);       // extrapolated from pose 2
    EXPECT_EQ(+b.at(kT0 + 25'000).kind, Answer::EXTRAPOLATED);
  }
  {
    PoseBuffer b;  // seq 3 missing: a gap between 2 and 4
    for (int64_t k : {0, 1, 2, 4, 5}) b.add(pose_at(k));
    EXPECT_EQ(+b.at(kT0 + 15'000).status, Answer::OK);
    const Answer across = b.at(kT0 + 30'000);
    EXPECT_EQ(+across.status, Answer::DEGRADED);
    EXPECT_STREQ(across.why, "a gap between the poses around the instant");
    EXPECT_LT(angle_to(across, attitude(0.03)), 1e-12);  // still the best estimate
    EXPECT_EQ(+b.at(kT0 + 45'000).status, Answer::OK);
  }
  {
    PoseBuffer b;  // an INVALID pose: a gap too, and after the newest it spoils extrapolation
    b.add(pose_at(0));
    b.add(pose_at(1));
    b.add(pose_at(2, pose_t::INVALID));
    EXPECT_EQ(b.size(), 2u);
    EXPECT_EQ(+b.at(kT0 + 15'000).status, Answer::DEGRADED);
    b.add(pose_at(3));
    EXPECT_EQ(+b.at(kT0 + 25'000).status, Answer::DEGRADED);
    EXPECT_EQ(+b.at(kT0 + 35'000).status, Answer::OK);
  }
  {
    PoseBuffer b;  // the limit
    client::Options o;
    o.max_extrapolation_ms = 20.0;
    b = PoseBuffer(o);
    b.add(pose_at(0));
    b.add(pose_at(1));
    EXPECT_EQ(+b.at(kT0 + 30'000).status, Answer::OK);
    const Answer far = b.at(kT0 + 30'001);
    EXPECT_EQ(+far.status, Answer::DEGRADED);
    EXPECT_STREQ(far.why, "beyond max_extrapolation_ms past the newest pose");
    EXPECT_LT(angle_to(far, attitude(0.030001)), 1e-12);
  }
}

// seq decides what a gap is, whatever the rate: 20 Hz poses, 50 ms apart, are none.
TEST(PoseBuffer, ConsecutivePosesOfASlowStreamHaveNoGap) {
  PoseBuffer b;
  for (int64_t k = 0; k < 5; ++k) {
    pose_t m = pose_at(5 * k);
    m.seq = k;
    b.add(m);
  }
  EXPECT_EQ(+b.at(kT0 + 125'000).status, Answer::OK);
  EXPECT_LT(angle_to(b.at(kT0 + 125'000), attitude(0.125)), 1e-12);
  client::Options o;
  o.max_step_ms = 20;  // a limit the consumer sets: 50 ms steps are then gaps
  PoseBuffer strict(o);
  for (int64_t k = 0; k < 5; ++k) {
    pose_t m = pose_at(5 * k);
    m.seq = k;
    strict.add(m);
  }
  EXPECT_EQ(+strict.at(kT0 + 125'000).status, Answer::DEGRADED);
}

TEST(PoseBuffer, WithoutRatesTheNewestPoseIsHeld) {
  PoseBuffer b;
  b.add(pose_at(0, pose_t::OK, false));
  b.add(pose_at(1, pose_t::OK, false));
  const Answer a = b.at(kT0 + 15'000);
  EXPECT_EQ(+a.status, Answer::DEGRADED);
  EXPECT_EQ(a.kind, Answer::HELD);
  EXPECT_LT(angle_to(a, attitude(0.01)), 1e-12);
  EXPECT_TRUE(std::isnan(a.angular_velocity[0]));
  EXPECT_EQ(+b.at(kT0 + 5'000).status, Answer::OK);  // interpolation needs no rates
  EXPECT_TRUE(std::isnan(b.at(kT0 + 5'000).angular_velocity[0]));
}

TEST(PoseBuffer, BeforeTheOldestPoseKeptThereIsNoAnswer) {
  client::Options o;
  o.capacity = 8;
  PoseBuffer b(o);
  EXPECT_EQ(+b.at(kT0).status, Answer::INVALID);
  EXPECT_TRUE(std::isnan(b.at(kT0).orientation[0]));
  for (int64_t k = 0; k < 20; ++k) b.add(pose_at(k));
  EXPECT_EQ(b.size(), 8u);
  const Answer old = b.at(kT0 + 115'000);  // pose 11 is forgotten, 12 is the oldest kept
  EXPECT_EQ(+old.status, Answer::INVALID);
  EXPECT_STREQ(old.why, "before the oldest pose kept");
  EXPECT_EQ(+b.at(kT0 + 125'000).status, Answer::OK);
  EXPECT_FALSE(b.add(pose_at(10)));  // older than the newest: ignored
  EXPECT_EQ(b.size(), 8u);
}

}  // namespace
}  // namespace planepose
