#include <gtest/gtest.h>

#include <random>

#include "planepose/core.hpp"

namespace planepose {
namespace {

Mat3 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Quat q(g(rng), g(rng), g(rng), g(rng));
  return q.normalized().toRotationMatrix();
}

TEST(Euler, MatchesThePapersAxisOrder) {
  // R = Rz(alpha) Ry(beta) Rx(gamma): a pure pitch turns body x towards world y.
  const Mat3 r = rotation_from_euler({deg_to_rad(90), 0, 0, false});
  EXPECT_TRUE((r * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-15));
  const Mat3 y = rotation_from_euler({0, deg_to_rad(90), 0, false});
  EXPECT_TRUE((y * Vec3::UnitZ()).isApprox(Vec3::UnitX(), 1e-15));
  const Mat3 x = rotation_from_euler({0, 0, deg_to_rad(90), false});
  EXPECT_TRUE((x * Vec3::UnitY()).isApprox(Vec3::UnitZ(), 1e-15));
  const Euler e{0.1, -0.2, 0.3, false};
  EXPECT_TRUE(rotation_from_euler(e).isApprox(rot_z(0.1) * rot_y(-0.2) * rot_x(0.3), 1e-15));
}

TEST(Euler, RoundTripsOverTheWholeRange) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> a(-kPi, kPi), b(-kPi / 2 + 1e-3, kPi / 2 - 1e-3);
  for (int i = 0; i < 10000; ++i) {
    const Euler e{a(rng), b(rng), a(rng), false};
    const Euler back = euler_from_rotation(rotation_from_euler(e));
    ASSERT_FALSE(back.singular);
    EXPECT_NEAR(wrap_angle(back.pitch - e.pitch), 0, 1e-9);
    EXPECT_NEAR(back.yaw, e.yaw, 1e-9);
    EXPECT_NEAR(wrap_angle(back.roll - e.roll), 0, 1e-9);
  }
}

TEST(Euler, NearNinetyDegreesYawTheRotationSurvives) {
  // Close to the singularity the angles lose precision but the rotation they describe must not.
  for (double yaw_deg : {89.0, 89.9, 89.999, 90.0, -89.999, -90.0}) {
    for (double pitch_deg : {-30.0, 0.0, 25.0}) {
      const Euler e{deg_to_rad(pitch_deg), deg_to_rad(yaw_deg), deg_to_rad(10.0), false};
      const Mat3 r = rotation_from_euler(e);
      const Euler back = euler_from_rotation(r);
      EXPECT_LT((rotation_from_euler(back) - r).cwiseAbs().maxCoeff(), 1e-9) << yaw_deg;
      if (std::abs(yaw_deg) == 90.0) {
        EXPECT_TRUE(back.singular);
      }
      if (std::abs(yaw_deg) < 89.99) {
        EXPECT_FALSE(back.singular);
      }
      // The quaternion stays a valid unit quaternion through the singularity.
      Rigid3 t;
      t.rotation = r;
      EXPECT_NEAR(t.quaternion().norm(), 1.0, 1e-15);
      EXPECT_TRUE(t.quaternion().toRotationMatrix().isApprox(r, 1e-12));
    }
  }
}

TEST(So3, ProjectionGivesARotationClosestToTheInput) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 0.05);
  for (int i = 0; i < 1000; ++i) {
    const Mat3 r = random_rotation(rng);
    Mat3 noisy = r;
    for (int k = 0; k < 9; ++k) noisy(k / 3, k % 3) += g(rng);
    const Mat3 p = project_to_so3(noisy);
    EXPECT_LT(orthonormality_error(p), 1e-12);
    EXPECT_NEAR(p.determinant(), 1.0, 1e-12);
    // Closest in Frobenius norm: no nearby rotation does better.
    const double d = (p - noisy).norm();
    for (int k = 0; k < 3; ++k) {
      Vec3 w = Vec3::Zero();
      w(k) = 1e-3;
      EXPECT_LE(d, (exp_so3(w) * p - noisy).norm() + 1e-12);
      EXPECT_LE(d, (exp_so3(-w) * p - noisy).norm() + 1e-12);
    }
  }
  // A reflection is mapped to a proper rotation, never to det = -1.
  const Mat3 reflection = Vec3(1, 1, -1).asDiagonal();
  EXPECT_NEAR(project_to_so3(reflection).determinant(), 1.0, 1e-12);
}

TEST(Rigid3, ComposesAndInverts) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1000);
  for (int i = 0; i < 100; ++i) {
    Rigid3 a{random_rotation(rng), Vec3(g(rng), g(rng), g(rng))};
    Rigid3 b{random_rotation(rng), Vec3(g(rng), g(rng), g(rng))};
    const Vec3 p(g(rng), g(rng), g(rng));
    EXPECT_TRUE(((a * b) * p).isApprox(a * (b * p), 1e-12));
    EXPECT_TRUE((a.inverse() * (a * p)).isApprox(p, 1e-12));
    const Quat q = a.quaternion();
    EXPECT_GE(q.w(), 0.0);
    EXPECT_TRUE(q.toRotationMatrix().isApprox(a.rotation, 1e-12));
  }
}

TEST(So3, LogExpRoundTrip) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 w(u(rng), u(rng), u(rng));
    if (w.norm() >= kPi) continue;
    EXPECT_TRUE(log_so3(exp_so3(w)).isApprox(w, 1e-9));
  }
  EXPECT_TRUE(exp_so3(Vec3::Zero()).isIdentity());
  EXPECT_TRUE((skew(Vec3(1, 2, 3)) * Vec3(4, 5, 6)).isApprox(Vec3(1, 2, 3).cross(Vec3(4, 5, 6))));
}

TEST(Angles, WrapIntoHalfOpenInterval) {
  EXPECT_NEAR(wrap_angle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5), 0.5, 1e-15);
  EXPECT_NEAR(wrap_angle(-0.5 - 4 * kPi), -0.5, 1e-12);
  EXPECT_STREQ(to_string(PoseStatus::kDegraded), "DEGRADED");
}

}  // namespace
}  // namespace planepose
