// A camera's clock mapped to the host's (issue 16). A GigE Vision camera stamps its frames with
// its own tick counter, counting from its power-up at its own rate (a quartz: tens of ppm off),
// so two cameras' timestamps neither agree with each other nor with UTC. The acquisition latches
// each camera's counter now and then (GigE Vision's timestamp control register), brackets every
// latch with two reads of the host clock, and ClockMap fits host time against camera time over
// a window of such latches: an offset and a rate, with the uncertainty of a mapped instant.
//
// Pure: no clock is read here, no thread, no I/O; the caller supplies the latches (tests feed
// synthetic ones, tests/timebase).
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

namespace planepose {

// The GigE Vision bootstrap registers of a camera's timestamp counter, as the daemon latches
// them and the simulated cameras answer: the tick frequency (high, low word), the control
// register (bit 1 latches the counter, bit 0 resets it; write-only on some cameras) and the
// latched value (high, low word).
namespace gev_timestamp {
constexpr uint32_t kTickFrequencyHigh = 0x093c;
constexpr uint32_t kTickFrequencyLow = 0x0940;
constexpr uint32_t kControl = 0x0944;
constexpr uint32_t kValueHigh = 0x0948;
constexpr uint32_t kValueLow = 0x094c;
constexpr uint32_t kLatch = 0x2;  // the control register's latch bit
}  // namespace gev_timestamp

// GigE Vision timestamps in ticks of `tick_hz` to nanoseconds, exactly as Aravis converts a
// frame's GVSP timestamp (arv_buffer_get_timestamp), so that latched and streamed camera times
// are on one scale. 0 for tick_hz < 1.
int64_t camera_ticks_to_ns(uint64_t ticks, uint64_t tick_hz);

// One latch: the camera's counter (in ns of its clock, camera_ticks_to_ns) taken at some instant
// between two host clock reads, the one before the latch command was sent and the one after the
// camera acknowledged it.
struct LatchSample {
  int64_t host_before_ns = 0;
  int64_t host_after_ns = 0;
  int64_t camera_ns = 0;

  int64_t round_trip_ns() const { return host_after_ns - host_before_ns; }
  int64_t host_mid_ns() const { return host_before_ns + round_trip_ns() / 2; }
};

struct ClockMapOptions {
  int window = 100;  // accepted latches the fit keeps (the newest): 25 s at 4 a second
  // Latches slower than this are rejected: their instant is known only to half of it.
  int64_t max_round_trip_ns = 2'000'000;
  // ... and so are latches slower than this many times the median of the last slow_window
  // attempts, accepted or not (a latch that waited in a queue), once the window holds
  // min_samples. The median of the recent attempts, not the fastest of the window: a camera
  // that answered fast while idle and slower once it streams must not see all its later
  // latches rejected (and the fit left to extrapolate from its first burst).
  double slow_factor = 3.0;
  int slow_window = 16;
  int min_samples = 4;
  // A latch this far from the fit's prediction is not a noisy latch but a clock that jumped (a
  // camera power-cycled, its counter reset); jumps_to_reset in a row restart the fit from them.
  int64_t jump_ns = 1'000'000;
  int jumps_to_reset = 3;
  // Inside jump_ns, a latch further than this many sigmas (its own and the fit's) is an outlier.
  double outlier_sigmas = 6.0;
  // Prior on the rate: a camera's quartz is within this of nominal (the fit's rate before it has
  // a baseline long enough to measure one).
  double rate_prior_ppm = 100.0;

  // Empty when fine, else what is wrong, naming the field.
  std::string check() const;
};

// The fit: host = host_ref + rate * (camera - camera_ref), camera_ref the weighted mean of the
// window's camera times (where offset and rate are uncorrelated).
struct ClockFit {
  bool valid = false;
  int64_t camera_ref_ns = 0;
  int64_t host_ref_ns = 0;
  double rate = 1.0;           // host ns per camera ns
  double offset_sigma_ns = 0;  // of host_ref (statistical, scaled by the residuals)
  double rate_sigma = 0;       // of rate
  // Where inside their round trips the latches fell: unknown, and not averaged away (a camera
  // may latch early in every one): the weighted mean half round trip over sqrt(3).
  double systematic_ns = 0;
  int samples = 0;  // latches in the fit
  int64_t fastest_round_trip_ns = 0;
  double residual_rms_ns = 0;
  int64_t last_latch_host_ns = 0;  // host_mid of the newest accepted latch

  // The camera clock's rate error: camera seconds per host second, minus 1, in ppm.
  double drift_ppm() const { return (1.0 / rate - 1.0) * 1e6; }
  // Host minus camera time at the reference, in seconds.
  double offset_s() const { return 1e-9 * static_cast<double>(host_ref_ns - camera_ref_ns); }
  int64_t to_host_ns(int64_t camera_ns) const;
  // 1-sigma uncertainty of to_host_ns(camera_ns), ns: offset, rate times the distance from the
  // reference, and the systematic part.
  double sigma_ns(int64_t camera_ns) const;
};

enum class LatchVerdict : int8_t {
  kAccepted,  // in the fit
  kSlow,      // round trip too long: left out
  kOutlier,   // off the fit by more than outlier_sigmas: left out
  kJump,      // off by more than jump_ns: left out, counted towards a reset
  kReset,     // jumps_to_reset in a row: the fit restarted from the jumped latches
};
const char* to_string(LatchVerdict v);

class ClockMap {
 public:
  // Throws std::invalid_argument when options.check() fails (start-up).
  explicit ClockMap(const ClockMapOptions& options = {});

  LatchVerdict add(const LatchSample& s);
  const ClockFit& fit() const { return fit_; }
  // Latches the fit disputes: the newest ones off it by more than jump_ns, not yet enough to
  // restart it (the camera's clock jumped, or they are wrong); the mapping is in doubt.
  bool in_doubt() const { return !jumped_.empty(); }
  // 1-sigma uncertainty of fit().to_host_ns(camera_ns), ns: the fit's, and while in doubt at
  // least the largest disagreement of the disputed latches (either side may be the right one).
  double uncertainty_ns(int64_t camera_ns) const;
  void reset();  // forgets every latch (a reconnected camera may have restarted its clock)

  struct Counts {
    int64_t accepted = 0, slow = 0, outliers = 0, jumps = 0, resets = 0;
  };
  const Counts& counts() const { return counts_; }

 private:
  void refit();

  ClockMapOptions opt_;
  std::deque<LatchSample> window_;
  std::deque<LatchSample> jumped_;   // consecutive jumped latches, newest last
  std::deque<int64_t> recent_rtt_;   // round trips of the last slow_window attempts
  std::vector<int64_t> sorted_rtt_;  // scratch for their median
  ClockFit fit_;
  Counts counts_;
};

}  // namespace planepose
