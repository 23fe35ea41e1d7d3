// Shared by the tests that run real sockets in a private network namespace (simulated cameras,
// acquisition, LCM multicast, the end-to-end chain): the skip when the namespace cannot be made,
// the sanitized-build rate, the default rig at that rate, and main().
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>

#include "planepose/core.hpp"  // PLANEPOSE_ASAN, PLANEPOSE_TSAN

#include "support/netns.hpp"
#include "support/scratch.hpp"

// Skips the test, with the reason, where this machine refuses a private network namespace.
#define REQUIRE_NETNS()                                                               \
  do {                                                                                \
    if (!::planepose::testing::netns_problem().empty())                               \
      GTEST_SKIP() << "cannot create the private network namespace these tests need " \
                      "(docs/network.md): "                                           \
                   << ::planepose::testing::netns_problem();                          \
  } while (0)

namespace planepose::testing {

#if PLANEPOSE_ASAN || PLANEPOSE_TSAN
// Sanitized binaries cost several times the CPU: at the rig's 100 Hz the 2-core machine, not the
// code, would be measured. They run the same scenarios at kSanitizedRateHz and leave out the
// real-time completeness figures.
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
// Both sanitizers (a simulated camera renders a 1280 x 1024 frame in ~8 ms under TSan, whose
// build leaves the renderer's flat-field pass uninstrumented; see renderer.cpp).
constexpr int kSanitizedRateHz = 20;
constexpr int kLiveRateHz = kSanitized ? kSanitizedRateHz : 100;
constexpr int64_t kLivePeriodNs = 1'000'000'000 / kLiveRateHz;

// A frame timestamp from AravisSource is the camera's own clock mapped to host time (time_source
// latch): within tens of microseconds of its instant on the simulator's grid, not on it. The
// instant of a frame is the nearest one when within this (a twentieth of the 100 Hz period).
constexpr int64_t kMappedClockToleranceNs = 500'000;

// The grid instant k (origin + k * period) of a mapped timestamp; false when it is further than
// kMappedClockToleranceNs from every instant.
inline bool grid_instant(int64_t timestamp_ns, int64_t origin_ns, int64_t period_ns, int64_t* k) {
  const int64_t rel = timestamp_ns - origin_ns;
  const int64_t q = (rel >= 0 ? rel + period_ns / 2 : rel - period_ns / 2) / period_ns;
  *k = q;
  const int64_t off = rel - q * period_ns;
  return off <= kMappedClockToleranceNs && off >= -kMappedClockToleranceNs;
}

#ifdef PLANEPOSE_SOURCE_DIR
// config/paper-rig.yaml, or (sanitized builds) a copy of it at kSanitizedRateHz named after
// `tag` and this process.
inline std::string live_rig_config(const std::string& tag) {
  const std::string rig = std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-rig.yaml";
  if (!kSanitized) return rig;
  std::ifstream in(rig);
  std::ostringstream text;
  text << in.rdbuf();
  std::string slowed = text.str();
  // Every "rate_hz: 100" (the cameras' and the simulation's common grid).
  const std::string from = "rate_hz: 100", to = "rate_hz: " + std::to_string(kSanitizedRateHz);
  for (size_t at = slowed.find(from); at != std::string::npos; at = slowed.find(from, at))
    slowed.replace(at, from.size(), to);
  const std::string path = scratch_path("paper-rig-" + tag + "-slow.yaml");
  std::ofstream(path) << slowed;
  return path;
}
#endif

// main() of such a test binary: enters the namespace while the process is still single-threaded
// (an unprivileged user namespace requires it), then runs the tests.
inline int run_tests_in_private_netns(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (!GTEST_FLAG_GET(list_tests)) set_netns_problem(enter_private_netns());
  return RUN_ALL_TESTS();
}

}  // namespace planepose::testing
