#include <gtest/gtest.h>

#include <random>

#include "planepose/solver.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

TEST(Tm, RecoversThePoseFromNoiseFreeFeaturePoints) {
  const Rig rig = testing::make_rig();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> a(-0.5, 0.5), t(-300, 300);
  for (int i = 0; i < 100; ++i) {
    const Rigid3 w{rotation_from_euler({a(rng), a(rng), a(rng), false}),
                   Vec3(t(rng), t(rng), t(rng))};
    std::vector<Vec3> pts;
    for (const Vec3& p : rig.target.tm_points_in_body) pts.push_back(w * p);
    const auto got = solve_tm(rig.target, pts);
    ASSERT_TRUE(got);
    EXPECT_LT((got->translation - w.translation).norm(), 1e-9);
    EXPECT_LT((got->rotation - w.rotation).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_FALSE(solve_tm(rig.target, std::vector<Vec3>(3, Vec3::Zero())));
}

}  // namespace
}  // namespace planepose
