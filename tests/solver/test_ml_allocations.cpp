// What the ML solve allocates per frame: its own buffers are sized at construction, so the
// allocations that remain are Ceres' (the Problem and the program Solve builds, freed before
// solve() returns). They must stay the same for every frame of the same spot count (bounded,
// no growth), and PM's solve beside it allocates nothing.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "planepose/solver.hpp"
#include "support/count_allocations.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

TEST(MlAllocations, BoundedAndConstantPerFrame) {
  const Rig rig = testing::make_rig();
  MlSolver solver(rig, SolverOptions{});
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 0.1);
  std::vector<std::vector<Observation>> frames(200);
  std::vector<Rigid3> truths;
  for (size_t f = 0; f < frames.size(); ++f) {
    const Rigid3 truth = world_from_body(
        rig, {rotation_from_euler({0.01 * f, -0.002 * f, 0.001 * f, false}), Vec3(0.1 * f, 0, 0)});
    truths.push_back(truth);
    for (const PredictedPixel& p : predict_pixels(rig, truth)) {
      frames[f].push_back({p.spot.label, p.spot.wall, p.camera, ObservationSpace::kImage,
                           p.pixel + Vec2(g(rng), g(rng)), 0.01 * Mat2::Identity()});
    }
  }
  long first = -1, most = 0, least = 1L << 40;
  for (size_t f = 0; f < frames.size(); ++f) {
    const long before = testing::allocations();
    const MlSolution& s = solver.solve(frames[f], truths[f]);
    const long n = testing::allocations() - before;
    ASSERT_EQ(s.status, MlStatus::kOk);
    if (f == 0) {
      first = n;
      continue;
    }
    most = std::max(most, n);
    least = std::min(least, n);
  }
  std::printf("[ml-allocations] first solve %ld, then %ld to %ld per solve (Ceres)\n", first, least,
              most);
  // One Ceres solve per frame, two where a spot falls in Huber's linear part or is flagged (the
  // least-squares refit): never more than two solves' worth, and no growth with the frames.
  EXPECT_LE(least, first);
  EXPECT_LE(most, 2 * first + 100);
  EXPECT_LE(most, 1000);
}

}  // namespace
}  // namespace planepose
