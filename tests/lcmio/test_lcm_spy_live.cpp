// lcm-spy really opens with our types (issue 17), under a virtual X display (Xvfb), while the
// publisher's poses, spots, health and rig flow over multicast in the test namespace:
//   - scripts/lcm-spy, the command a user runs, opens its window and stays up;
//   - SpyCheck (tests/lcm) opens lcm-spy's own window class in another JVM and asks it, after a
//     few seconds, what it made of each channel: every one decoded with our classes, messages
//     received, no decode error. It saves a screenshot of the display, with both windows, to
//     build/<preset>/test-artifacts/lcm-spy.png.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <string>
#include <thread>

#include "lcmio/lcmio_test_util.hpp"
#include "planepose/lcmio.hpp"
#include "support/child_process.hpp"
#include "support/live_test.hpp"

namespace planepose {
namespace {

using testing::Child;
using testing::slurp;
using testing::spawn_program;

TEST(LcmSpy, OpensAndDecodesEveryChannelUnderXvfb) {
  REQUIRE_NETNS();
  ASSERT_FALSE(std::string(PLANEPOSE_XVFB).empty())
      << "Xvfb not found: scripts/setup installs the Debian package xvfb";
  // -displayfd 1: Xvfb picks a free display and writes its number to stdout.
  Child x = spawn_program(PLANEPOSE_XVFB, "xvfb",
                          {"-displayfd", "1", "-screen", "0", "1280x800x24", "-nolisten", "tcp"});
  std::string number;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < until && !x.exited()) {
    number = slurp(x.out);
    if (number.find('\n') != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_NE(number.find('\n'), std::string::npos) << "Xvfb gave no display:\n" << slurp(x.err);
  const std::string display = "DISPLAY=:" + number.substr(0, number.find('\n'));

  const LcmOptions lcm;
  const std::string url = "--lcm-url=" + lcm.url;
  Child spy = spawn_program(PLANEPOSE_SOURCE_DIR "/scripts/lcm-spy", "spy",
                            {PLANEPOSE_BUILD_DIR, url}, {display});
  const std::string png = PLANEPOSE_BUILD_DIR "/test-artifacts/lcm-spy.png";
  Child check = spawn_program(
      PLANEPOSE_JAVA, "spycheck",
      {"-cp", PLANEPOSE_SPY_CLASSPATH, "SpyCheck", lcm.url, "6", png, "PLANEPOSE_POSE=pose_t",
       "PLANEPOSE_SPOTS=spots_t", "PLANEPOSE_HEALTH=health_t", "PLANEPOSE_RIG=rig_t"},
      {display});

  // The daemon's stream at 100 Hz, health (after the rig) once a second, until SpyCheck is done
  // (its JVM starts, then listens 6 s) or 40 s have passed.
  const Rig rig = testing::make_rig();
  const rig_t description = rig_message(rig, lcm, "planepose test", "lcm-spy test\n");
  LcmPublisher pub(lcm, rig, &description);
  const auto t0 = std::chrono::steady_clock::now();
  for (int64_t k = 0; k < 4000 && !check.exited(); ++k) {
    std::this_thread::sleep_until(t0 + std::chrono::milliseconds(10 * k));
    pub.on_pose(testing::make_pose(k, k, testing::now_realtime_ns()));
    if (k % 100 == 99) pub.on_health(testing::make_health(2, 3, testing::now_realtime_ns()));
  }
  const int check_exit = check.wait_exit(30);
  const std::string report = slurp(check.out);
  std::printf("[lcm-spy] %s", report.c_str());
  EXPECT_EQ(check_exit, 0) << report << slurp(check.err);
  EXPECT_NE(report.find("PLANEPOSE_POSE: decoded as planepose.pose_t"), std::string::npos);
  // The user's command was up all along, its window open on the same display.
  EXPECT_FALSE(spy.exited()) << "scripts/lcm-spy stopped:\n" << slurp(spy.out) << slurp(spy.err);
  EXPECT_NE(slurp(spy.out).find("LCM types"), std::string::npos) << slurp(spy.out);
  kill(spy.pid, SIGTERM);
  spy.wait_exit(10);
  kill(x.pid, SIGTERM);
  x.wait_exit(10);
  EXPECT_EQ(pub.counters().failures, 0);
}

}  // namespace
}  // namespace planepose

int main(int argc, char** argv) {
  return planepose::testing::run_tests_in_private_netns(argc, argv);
}
