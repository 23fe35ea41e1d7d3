// The render of a frame allocates nothing once the renderer and the truth have warmed up: the
// simulated cameras render from Aravis' fill callback at 100 Hz next to the daemon.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "planepose/render.hpp"
#include "render_test_util.hpp"
#include "support/rigs.hpp"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// Counting replacements of the global allocation functions, for this test binary only. GCC
// pairs the inlined free() with the new-expression and warns; the pairing is the one intended.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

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
