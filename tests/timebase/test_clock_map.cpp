// ClockMap on synthetic latches of a camera clock whose truth is known: its offset and drift,
// round trips of a loaded network, latch instants anywhere inside them, slow and failed
// answers, and a power cycle that resets the counter.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include "planepose/timebase.hpp"

namespace planepose {
namespace {

// A camera clock: camera = offset + (host - host0) * (1 + drift), in ns.
struct TrueClock {
  int64_t host0_ns = 1'760'000'000'000'000'000;  // a Unix time in 2025
  int64_t offset_ns = 0;                         // camera time at host0
  double drift_ppm = 0;

  int64_t camera_at(int64_t host_ns) const {
    const double dt = static_cast<double>(host_ns - host0_ns);
    return offset_ns + std::llround(dt * (1.0 + drift_ppm * 1e-6));
  }
  int64_t host_at(int64_t camera_ns) const {
    const double dc = static_cast<double>(camera_ns - offset_ns);
    return host0_ns + std::llround(dc / (1.0 + drift_ppm * 1e-6));
  }
};

// A latch sent at host time `send`, answered after `rtt`, taken at a uniform point inside.
LatchSample latch(const TrueClock& clock, int64_t send_ns, int64_t rtt_ns, std::mt19937& rng) {
  std::uniform_real_distribution<double> where(0.0, 1.0);
  const int64_t at = send_ns + std::llround(where(rng) * static_cast<double>(rtt_ns));
  return {send_ns, send_ns + rtt_ns, clock.camera_at(at)};
}

TEST(CameraTicks, ConvertAsAravisDoes) {
  EXPECT_EQ(camera_ticks_to_ns(125'000'000, 125'000'000), 1'000'000'000);
  EXPECT_EQ(camera_ticks_to_ns(1, 125'000'000), 8);
  // Ten days of a 1 GHz counter: no overflow, exact.
  EXPECT_EQ(camera_ticks_to_ns(864'000'000'000'000ull, 1'000'000'000), 864'000'000'000'000);
  // 125 MHz counter after 300 days: whole seconds plus the rest.
  const uint64_t ticks = 125'000'000ull * 25'920'000ull + 3;
  EXPECT_EQ(camera_ticks_to_ns(ticks, 125'000'000), 25'920'000'000'000'000 + 24);
  EXPECT_EQ(camera_ticks_to_ns(5, 0), 0);
}

TEST(ClockMapOptions, CheckNamesTheField) {
  ClockMapOptions o;
  EXPECT_EQ(o.check(), "");
  o.window = 1;
  EXPECT_NE(o.check().find("window"), std::string::npos);
  o = {};
  o.slow_factor = 0.5;
  EXPECT_NE(o.check().find("slow_factor"), std::string::npos);
  o = {};
  o.min_samples = 1000;
  EXPECT_NE(o.check().find("min_samples"), std::string::npos);
  EXPECT_THROW(ClockMap{o}, std::invalid_argument);
}

// Statistics of a run: the mapped frame times against the truth, and error over sigma.
struct MappedRun {
  double max_error_us = 0;
  double max_z = 0;  // |error| / sigma
  int covered = 0;   // |error| <= 3 sigma
  int frames = 0;
};

// Round trips of a latch: a camera on its own link, and one behind a loaded switch.
struct Network {
  int64_t min_rtt_ns = 80'000, max_rtt_ns = 400'000;
};
constexpr Network kOwnLink{50'000, 150'000};
constexpr Network kLoaded{80'000, 400'000};

// Latch bursts of three every 250 ms, frames at 100 Hz between them; frames are checked from
// `settle_s` on.
MappedRun run_clock(const TrueClock& clock, int64_t t0, double seconds, double settle_s,
                    ClockMap& map, uint32_t seed, Network net = kLoaded) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int64_t> rtt(net.min_rtt_ns, net.max_rtt_ns);
  MappedRun run;
  int64_t next_latch = t0;
  for (int64_t t = t0; t < t0 + static_cast<int64_t>(seconds * 1e9); t += 10'000'000) {
    while (next_latch <= t) {
      for (int k = 0; k < 3; ++k) map.add(latch(clock, next_latch + k * 2'000'000, rtt(rng), rng));
      next_latch += 250'000'000;
    }
    if (static_cast<double>(t - t0) < settle_s * 1e9) continue;
    const int64_t cam = clock.camera_at(t);
    const ClockFit& f = map.fit();
    EXPECT_TRUE(f.valid);
    const double err = static_cast<double>(f.to_host_ns(cam) - t);
    const double sigma = f.sigma_ns(cam);
    run.max_error_us = std::max(run.max_error_us, std::abs(err) * 1e-3);
    run.max_z = std::max(run.max_z, std::abs(err) / sigma);
    run.covered += std::abs(err) <= 3 * sigma;
    ++run.frames;
  }
  return run;
}

TEST(ClockMap, ACameraHundredsOfSecondsOffAndFiftyPpmOffMapsToTheHost) {
  for (const auto& [net, bound_us] : {std::pair{kOwnLink, 25.0}, std::pair{kLoaded, 60.0}})
    for (const double drift : {-50.0, 0.0, 45.0}) {
      TrueClock clock;
      clock.offset_ns = 512'345'678'901;  // 512 s since its power-up
      clock.drift_ppm = drift;
      ClockMap map;
      const MappedRun run = run_clock(clock, clock.host0_ns, 60.0, 2.0, map, 7, net);
      ASSERT_GT(run.frames, 5000);
      std::printf(
          "[clock] rtt %lld-%lld us, drift %+.0f ppm: max error %.1f us, max |error|/sigma %.2f, "
          "sigma now %.1f us, fitted drift %+.3f ppm\n",
          static_cast<long long>(net.min_rtt_ns / 1000),
          static_cast<long long>(net.max_rtt_ns / 1000), drift, run.max_error_us, run.max_z,
          1e-3 * map.fit().sigma_ns(map.fit().camera_ref_ns), map.fit().drift_ppm());
      EXPECT_LT(run.max_error_us, bound_us) << "drift " << drift;
      // The reported uncertainty covers the error: 3 sigma holds 99 % of the frames.
      EXPECT_GE(run.covered, run.frames * 99 / 100) << "drift " << drift << ", max z " << run.max_z;
      // The drift within the fit's own 3 sigma of the rate.
      EXPECT_NEAR(map.fit().drift_ppm(), drift, 3e6 * map.fit().rate_sigma);
      EXPECT_LT(map.fit().rate_sigma * 1e6, 10.0);
      EXPECT_NEAR(map.fit().offset_s(),
                  1e-9 * static_cast<double>(clock.host_at(map.fit().camera_ref_ns) -
                                             map.fit().camera_ref_ns),
                  20e-6);
      EXPECT_EQ(map.counts().resets, 0);
      EXPECT_EQ(map.counts().jumps, 0);
    }
}

TEST(ClockMap, BeforeItHasABaselineTheRateIsNominalAndTheUncertaintySaysSo) {
  TrueClock clock;
  clock.offset_ns = 1'000'000'000;
  clock.drift_ppm = 40;
  ClockMap map;
  std::mt19937 rng(3);
  EXPECT_EQ(map.add(latch(clock, clock.host0_ns, 200'000, rng)), LatchVerdict::kAccepted);
  const ClockFit& f = map.fit();
  ASSERT_TRUE(f.valid);
  EXPECT_DOUBLE_EQ(f.rate, 1.0);
  // One second on, the unknown drift (up to the 100 ppm prior) shows in sigma: 100 us.
  const int64_t later = clock.camera_at(clock.host0_ns + 1'000'000'000);
  const double err =
      std::abs(static_cast<double>(f.to_host_ns(later) - (clock.host0_ns + 1'000'000'000)));
  EXPECT_GT(err, 30'000.0);  // 40 us of drift
  EXPECT_LE(err, 3 * f.sigma_ns(later));
  // 100 us of possible drift, with the one latch's own 58 us and the systematic 58 us.
  EXPECT_NEAR(f.sigma_ns(later), std::sqrt(100.0 * 100 + 2 * 57.7 * 57.7) * 1e3, 1'000.0);
}

TEST(ClockMap, SlowAnswersAreLeftOutAndDoNotBiasTheFit) {
  TrueClock clock;
  clock.offset_ns = 77'000'000'000;
  clock.drift_ppm = -30;
  ClockMap map;
  std::mt19937 rng(11);
  std::uniform_int_distribution<int64_t> rtt(80'000, 300'000);
  int64_t t = clock.host0_ns;
  for (int i = 0; i < 40; ++i, t += 250'000'000) map.add(latch(clock, t, rtt(rng), rng));
  const int64_t slow_before = map.counts().slow;
  // Answers that waited 1.5-4 ms, the camera having latched at once (the worst case for a
  // midpoint: 2 ms late if they counted): every one is left out.
  for (int i = 0; i < 20; ++i, t += 250'000'000) {
    const int64_t slow = 1'500'000 + 125'000 * i;
    const LatchSample s{t, t + slow, clock.camera_at(t + 20'000)};
    EXPECT_EQ(map.add(s), LatchVerdict::kSlow) << slow;
  }
  EXPECT_EQ(map.counts().slow - slow_before, 20);
  const int64_t cam = clock.camera_at(t);
  EXPECT_LE(std::abs(static_cast<double>(map.fit().to_host_ns(cam) - t)),
            3 * map.fit().sigma_ns(cam));
  // A failed answer comes back without a time order (after < before): never in the fit.
  EXPECT_EQ(map.add({t, t - 1, cam}), LatchVerdict::kSlow);
}

// A camera answers its first latches fast (idle, before it streams) and every later one three
// to eight times slower (streaming): the slow threshold follows the recent latches, so the fit
// keeps taking them and follows the clock's drift, instead of extrapolating from the first
// burst for ever.
TEST(ClockMap, LatchesSlowerThanTheFirstBurstsAreStillTakenOnceTheyAreTheRule) {
  TrueClock clock;
  clock.offset_ns = 123'000'000'000;
  clock.drift_ppm = 45;
  ClockMap map;
  std::mt19937 rng(21);
  int64_t t = clock.host0_ns;
  for (int i = 0; i < 8; ++i, t += 1'000'000) map.add(latch(clock, t, 40'000, rng));
  const MappedRun run = run_clock(clock, t, 30.0, 2.0, map, 23, Network{120'000, 320'000});
  EXPECT_GT(map.counts().accepted, 8 + 30 * 12 / 2);  // most of the 3 x 4 a second
  EXPECT_LT(run.max_error_us, 100.0);
  EXPECT_EQ(run.covered, run.frames);
  EXPECT_NEAR(map.fit().drift_ppm(), 45.0, 8.0);  // 3 sigma of 100 latches over 8 s
}

TEST(ClockMap, AnOutlierIsLeftOutAndTheFitKept) {
  TrueClock clock;
  clock.offset_ns = 5'000'000'000;
  ClockMap map;
  std::mt19937 rng(5);
  int64_t t = clock.host0_ns;
  for (int i = 0; i < 20; ++i, t += 250'000'000) map.add(latch(clock, t, 150'000, rng));
  const ClockFit before = map.fit();
  // 400 us off: far beyond its own 150 us round trip, short of a jump.
  EXPECT_EQ(map.add({t, t + 150'000, clock.camera_at(t + 75'000) + 400'000}),
            LatchVerdict::kOutlier);
  EXPECT_EQ(map.fit().host_ref_ns, before.host_ref_ns);
  EXPECT_EQ(map.counts().outliers, 1);
  EXPECT_EQ(map.add(latch(clock, t + 250'000'000, 150'000, rng)), LatchVerdict::kAccepted);
}

TEST(ClockMap, APowerCycledCameraIsFollowedAfterThreeLatches) {
  TrueClock clock;
  clock.offset_ns = 300'000'000'000;
  clock.drift_ppm = 25;
  ClockMap map;
  run_clock(clock, clock.host0_ns, 20.0, 20.0, map, 9);
  // Power cycle: the counter starts again from 0 at host0 + 20.1 s.
  TrueClock after = clock;
  after.host0_ns = clock.host0_ns + 20'100'000'000;
  after.offset_ns = 0;
  std::mt19937 rng(13);
  const int64_t t = after.host0_ns + 400'000'000;
  const int64_t cam_t = clock.camera_at(t);
  EXPECT_FALSE(map.in_doubt());
  EXPECT_DOUBLE_EQ(map.uncertainty_ns(cam_t), map.fit().sigma_ns(cam_t));
  EXPECT_LT(map.uncertainty_ns(cam_t), 100e3);
  EXPECT_EQ(map.add(latch(after, t, 150'000, rng)), LatchVerdict::kJump);
  // Disputed: the mapping is in doubt by as much as the latch disagrees (20 s and more here),
  // until the jump is confirmed.
  EXPECT_TRUE(map.in_doubt());
  EXPECT_GT(map.uncertainty_ns(cam_t), 1e9);
  EXPECT_EQ(map.add(latch(after, t + 2'000'000, 150'000, rng)), LatchVerdict::kJump);
  EXPECT_TRUE(map.in_doubt());
  EXPECT_EQ(map.add(latch(after, t + 4'000'000, 150'000, rng)), LatchVerdict::kReset);
  EXPECT_EQ(map.counts().resets, 1);
  EXPECT_FALSE(map.in_doubt());
  EXPECT_LT(map.uncertainty_ns(after.camera_at(t + 4'000'000)), 100e3);
  // Mapped anew: within the first second's uncertainty at once, and within 60 us (the loaded
  // network's bound) over the minute after.
  const int64_t soon = after.camera_at(t + 100'000'000);
  EXPECT_LE(std::abs(static_cast<double>(map.fit().to_host_ns(soon) - (t + 100'000'000))),
            3 * map.fit().sigma_ns(soon));
  const MappedRun run = run_clock(after, t + 10'000'000, 60.0, 5.0, map, 17);
  EXPECT_LT(run.max_error_us, 60.0);
  EXPECT_EQ(map.counts().resets, 1);
}

TEST(ClockMap, ResetForgetsEverything) {
  TrueClock clock;
  ClockMap map;
  std::mt19937 rng(1);
  map.add(latch(clock, clock.host0_ns, 100'000, rng));
  ASSERT_TRUE(map.fit().valid);
  map.reset();
  EXPECT_FALSE(map.fit().valid);
  EXPECT_EQ(map.add(latch(clock, clock.host0_ns + 1'000'000'000, 100'000, rng)),
            LatchVerdict::kAccepted);
}

}  // namespace
}  // namespace planepose
