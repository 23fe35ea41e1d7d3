// LcmPublisher::on_pose allocates nothing once warmed up (nor does on_health): the daemon's
// output thread calls it at 100 Hz. Its own binary: it replaces the global allocation functions
// (operator new, and malloc / calloc / realloc where no sanitizer owns them, so that allocations
// inside LCM's C code count too) and publishes over real multicast in a private network
// namespace (docs/network.md).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "lcmio_test_util.hpp"
#include "planepose/lcmio.hpp"
#include "support/live_test.hpp"

#include "support/count_allocations.hpp"

using planepose::testing::g_allocations;
using planepose::testing::g_counting;

namespace planepose {
namespace {

// The counter itself: it sees C and C++ allocations (else a zero below would prove nothing).
TEST(LcmPublisherAllocation, TheCounterSeesAllocations) {
  g_allocations = 0;
  g_counting = true;
  void* volatile p = std::malloc(24);
  std::free(p);
  int* volatile q = new int(3);
  delete q;
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), PLANEPOSE_COUNT_MALLOC ? 2 : 1);
}

TEST(LcmPublisherAllocation, NoAllocationPerPoseAfterWarmUp) {
  if (!testing::netns_problem().empty())
    GTEST_SKIP() << "cannot create the private network namespace LCM multicast needs: "
                 << testing::netns_problem();
  const Rig rig = testing::make_rig();
  LcmPublisher pub(LcmOptions{}, rig);
  // Both cameras present, 40 labelled and unlabelled spots each; the camera id longer than the
  // message takes, so that the conversion cuts it.
  PoseOutput pose = testing::make_pose(0, 0, testing::now_realtime_ns(), 40);
  for (CameraSpots& c : pose.cameras) c.present = true;
  HealthSnapshot health = testing::make_health(3, 4, testing::now_realtime_ns());
  health.cameras[0].id = std::string(100, 'c');
  health.message = std::string(2000, 'm');

  for (int k = 0; k < 3; ++k) {  // warm-up
    pose.seq = k;
    pub.on_pose(pose);
    pub.on_health(health);
  }
  int64_t spots = 6;
  g_allocations = 0;
  g_counting = true;
  for (int k = 3; k < 203; ++k) {
    pose.seq = k;
    pose.t_ns += 10'000'000;
    pose.status = testing::status_of(k);
    pose.cameras[1].present = k % 3 != 0;
    pub.on_pose(pose);
    spots += pose.cameras[1].present ? 2 : 1;
    if (k % 50 == 0) pub.on_health(health);
  }
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0)
      << (PLANEPOSE_COUNT_MALLOC ? "malloc + operator new" : "operator new only");
  const LcmPublisher::Counters c = pub.counters();
  EXPECT_EQ(c.poses, 203);
  EXPECT_EQ(c.failures, 0);
  EXPECT_EQ(c.spots, spots);
  EXPECT_EQ(c.health, 7);
}

}  // namespace
}  // namespace planepose

int main(int argc, char** argv) {
  return planepose::testing::run_tests_in_private_netns(argc, argv);
}
