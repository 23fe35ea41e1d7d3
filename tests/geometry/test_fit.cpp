#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "planepose/geometry.hpp"

namespace planepose {
namespace {

Rigid3 random_motion(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Rigid3 t;
  t.rotation = Quat(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
  t.translation = Vec3(g(rng), g(rng), g(rng)) * 3000;
  return t;
}

TEST(PlaneFit, ExactOnNoiseFreePointsOfAnyOrientation) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-3000, 3000);
  for (int i = 0; i < 200; ++i) {
    const Rigid3 t = random_motion(rng);
    std::vector<Vec3> pts;
    for (int k = 0; k < 8; ++k) pts.push_back(t * Vec3(u(rng), u(rng), 0.0));
    const auto fit = fit_plane_tls(pts);
    ASSERT_TRUE(fit);
    const Vec3 n = t.rotation.col(2);
    EXPECT_NEAR(std::abs(fit->plane.normal.dot(n)), 1.0, 1e-12);
    for (const Vec3& p : pts) EXPECT_NEAR(fit->plane.signed_distance(p), 0.0, 1e-8);
    EXPECT_LT(fit->rms_residual, 1e-8);
  }
}

TEST(PlaneFit, VerticalPlaneThatDefeatsThePapersParametrisation) {
  // A fan plane containing the z axis (x = 0): z = ax + by + c cannot describe it.
  const std::vector<Vec3> pts = {
      {0, -100, -4000}, {0, 100, -4000}, {0, -300, 4000}, {0, 300, 4000}};
  EXPECT_FALSE(fit_plane_paper_abc(pts));
  const auto fit = fit_plane_tls(pts);
  ASSERT_TRUE(fit);
  EXPECT_NEAR(std::abs(fit->plane.normal.x()), 1.0, 1e-12);
}

TEST(PlaneFit, PapersParametrisationAgreesWhereItIsDefined) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-2000, 2000);
  std::normal_distribution<double> g(0, 1.0);
  std::vector<Vec3> pts;
  for (int k = 0; k < 50; ++k) {
    const double x = u(rng), y = u(rng);
    pts.push_back({x, y, 0.2 * x - 0.1 * y + 30 + g(rng)});
  }
  const auto abc = fit_plane_paper_abc(pts);
  ASSERT_TRUE(abc);
  EXPECT_NEAR(abc->a, 0.2, 2e-3);
  EXPECT_NEAR(abc->b, -0.1, 2e-3);
  const auto fit = fit_plane_tls(pts);
  ASSERT_TRUE(fit);
  const Vec3 n_abc = Vec3(abc->a, abc->b, -1).normalized();  // eq. 24
  EXPECT_GT(std::abs(n_abc.dot(fit->plane.normal)), 1 - 1e-5);
}

TEST(PlaneFit, RejectsTooFewAndCollinearPoints) {
  EXPECT_FALSE(fit_plane_tls(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}}));
  EXPECT_FALSE(fit_plane_tls(std::vector<Vec3>{{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {5, 5, 5}}, 1e-6));
}

TEST(PlaneFit, InvariantUnderRigidMotion) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0, 1000);
  std::vector<Vec3> pts, moved;
  for (int k = 0; k < 10; ++k) pts.push_back({g(rng), g(rng), 0.01 * g(rng)});
  const Rigid3 t = random_motion(rng);
  for (const Vec3& p : pts) moved.push_back(t * p);
  const auto a = fit_plane_tls(pts), b = fit_plane_tls(moved);
  ASSERT_TRUE(a && b);
  EXPECT_NEAR(std::abs((t.rotation * a->plane.normal).dot(b->plane.normal)), 1.0, 1e-12);
  EXPECT_NEAR(a->rms_residual, b->rms_residual, 1e-9);
}

TEST(SkewLines, ClosestPointsAndDistance) {
  const Line3 a{{0, 0, 0}, {1, 0, 0}};
  const Line3 b{{5, 3, 7}, {0, 0, 1}};
  const auto r = closest_points(a, b);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->closest_on_a.isApprox(Vec3(5, 0, 0)));
  EXPECT_TRUE(r->closest_on_b.isApprox(Vec3(5, 3, 0)));
  EXPECT_NEAR(r->distance, 3.0, 1e-12);
  EXPECT_TRUE(r->midpoint.isApprox(Vec3(5, 1.5, 0)));
  EXPECT_FALSE(closest_points(a, Line3{{0, 1, 0}, {1, 0, 0}}));
}

TEST(DiskCenter, BothMethodsExactForIntersectingBeams) {
  std::mt19937_64 rng(12);
  for (int i = 0; i < 100; ++i) {
    const Rigid3 t = random_motion(rng);
    const Vec3 c = t.translation;
    std::vector<Line3> beams;
    for (double a : {-22.5, -7.5, 7.5, 22.5}) {
      const Vec3 d = t.rotation * Vec3(std::sin(deg_to_rad(a)), 0, std::cos(deg_to_rad(a)));
      beams.push_back(Line3::through(c - 5500 * d, c + 5500 * d));
    }
    for (CenterMethod m : {CenterMethod::kPaper, CenterMethod::kLeastSquares}) {
      const auto got = disk_center(beams, m);
      ASSERT_TRUE(got);
      EXPECT_LT((*got - c).norm(), 1e-6) << to_string(m);
    }
  }
}

TEST(DiskCenter, PaperWeightsFollowEquation27) {
  // Three beams: two meet at the origin, the third passes 2 mm from both: its intersections
  // get weight 1/2, the coplanar pair weight 1 (eq. 26's d = 0 rule).
  std::vector<Line3> beams = {
      {{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {0, 1, 0}}, {{0, 0, 2}, Vec3(1, 1, 0).normalized()}};
  const auto got = disk_center(beams, CenterMethod::kPaper);
  ASSERT_TRUE(got);
  Vec3 expected = Vec3::Zero() * 1.0;
  double wsum = 1.0;
  for (int k : {0, 1}) {
    const auto r = closest_points(beams[static_cast<size_t>(k)], beams[2]);
    expected += r->midpoint / r->distance;
    wsum += 1.0 / r->distance;
  }
  EXPECT_TRUE(got->isApprox(expected / wsum, 1e-12));
}

TEST(DiskCenter, LeastSquaresRejectsParallelBeams) {
  std::vector<Line3> beams = {{{0, 0, 0}, {1, 0, 0}}, {{0, 1, 0}, {1, 0, 0}}};
  EXPECT_FALSE(disk_center(beams, CenterMethod::kLeastSquares));
  EXPECT_FALSE(disk_center(beams, CenterMethod::kPaper));
  EXPECT_FALSE(disk_center(std::vector<Line3>{beams[0]}, CenterMethod::kLeastSquares));
}

TEST(AbsoluteOrientation, RecoversAnyRigidMotion) {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0, 500);
  for (int i = 0; i < 200; ++i) {
    const Rigid3 t = random_motion(rng);
    std::vector<Vec3> src, dst;
    for (int k = 0; k < 8; ++k) {
      src.push_back({g(rng), g(rng), g(rng)});
      dst.push_back(t * src.back());
    }
    const auto got = absolute_orientation(src, dst);
    ASSERT_TRUE(got);
    EXPECT_LT((got->rotation - t.rotation).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((got->translation - t.translation).norm(), 1e-8);
    EXPECT_NEAR(got->rotation.determinant(), 1.0, 1e-12);
  }
  EXPECT_FALSE(absolute_orientation(std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}},
                                    std::vector<Vec3>{{0, 0, 0}, {1, 0, 0}}));
}

}  // namespace
}  // namespace planepose
