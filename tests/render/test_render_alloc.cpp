// The render of a frame allocates nothing once the renderer and the truth have warmed up: the
// simulated cameras render from Aravis' fill callback at 100 Hz next to the daemon.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "planepose/render.hpp"
#include "render_test_util.hpp"
#include "support/rigs.hpp"

#include "support/count_allocations.hpp"

using planepose::testing::g_allocations;

namespace planepose {
namespace {

TEST(RenderAllocation, NoAllocationPerFrameAfterWarmUp) {
  const Rig rig = testing::make_rig();
  const RenderOptions o = testing::all_distractors_options(0.1);
  Renderer r(rig, o, 5);
  testing::Frame f(rig.cameras[0]);
  const Trajectory traj(TrajectoryKind::kPaper52);
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(rig, traj.ground_from_body(t * 1e-9));
  };
  FrameTruth truth;
  const ImageView view = f.view();
  ASSERT_EQ(r.render(0, 0, pose, view, &truth), RenderStatus::kOk);  // warm-up
  ASSERT_EQ(r.render(1, 0, pose, testing::Frame(rig.cameras[1]).view(), &truth), RenderStatus::kOk);
  const long before = g_allocations.load();
  for (int k = 1; k <= 50; ++k)
    ASSERT_EQ(r.render(0, k * 10'000'000LL, pose, view, &truth), RenderStatus::kOk);
  EXPECT_EQ(g_allocations.load() - before, 0);
}

}  // namespace
}  // namespace planepose
