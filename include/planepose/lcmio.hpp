// The LCM edge of planepose (docs/lcm.md, docs/architecture.md): conversions between the pipeline's
// outputs and the planepose LCM types, the publisher the daemon hands its poses and health to, and
// the listener behind `planepose listen` (rates, gaps, latency, and errors against the simulator's
// truth). Only this layer and the apps link LCM and the generated types.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "planepose/client.hpp"
#include "planepose/health_t.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/pose_t.hpp"
#include "planepose/rig.hpp"
#include "planepose/rig_t.hpp"
#include "planepose/spots_t.hpp"
#include "planepose/study.hpp"
#include "planepose/truth_t.hpp"

namespace planepose {

// The config's lcm section: where and on which channels planepose talks LCM.
struct LcmOptions {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::string pose_channel = "PLANEPOSE_POSE";
  std::string spots_channel = "PLANEPOSE_SPOTS";
  std::string health_channel = "PLANEPOSE_HEALTH";
  std::string truth_channel = "PLANEPOSE_TRUTH";
  std::string rig_channel = "PLANEPOSE_RIG";
  // Names this daemon in its pose_t and health_t, so that several (several vehicles) can share
  // a network and its channels; "" when there is one. At most kLcmMaxSourceIdLength of
  // A-Z a-z 0-9 . _ -.
  std::string source_id;
  std::string check() const;
};

// The `lcm` section of the config (options.hpp).
const OptionSection<LcmOptions>& lcm_options_section();

// --- conversions (pure) ---

// Longest strings the messages carry (lcm_types/*.lcm): ids and stage names, health message.
constexpr size_t kLcmMaxIdLength = 64;
constexpr size_t kLcmMaxMessageLength = 1024;
constexpr size_t kLcmMaxSourceIdLength = 32;

// The pose as pose_t: utime = t_ns / 1000 (mid-exposure), Euler angles in degrees by the
// convention of docs/frames.md (euler_from_rotation), euler_singular when |beta| is within
// kEulerSingularTolerance rad of 90 deg, latency_us = published_utime - utime. spots_expected
// falls back to the rig's count when the pose has none. The reason code is PoseReason's value
// (pose_t.lcm has the same constants). source_id is left as it is (the publisher sets it once).
void to_lcm(const PoseOutput& pose, const Rig& rig, int64_t published_ns, pose_t* out);

// One camera's spots of the instant (seq, mid-exposure t_ns) as spots_t: at most
// spots_t::MAX_SPOTS (the rest are dropped; entries beyond num_spots are zero), labels where the
// association gave one (disk >= 0: disk, beam, end = +1 / -1), else all three UNASSIGNED. The
// camera id is cut to kLcmMaxIdLength bytes.
void to_lcm(const CameraSpots& spots, int64_t seq, int64_t t_ns, const std::string& camera_id,
            spots_t* out);

// The health snapshot as health_t: at most MAX_CAMERAS cameras and MAX_STAGES stages, strings
// cut to their limits at a UTF-8 character boundary; the recording state from
// HealthSnapshot::recording (its failure is in state and message). source_id is left as it is.
void to_lcm(const HealthSnapshot& health, health_t* out);

// The inverse, as far as a subscriber needs it: seq, t_ns (utime * 1000), status, reason,
// ground_from_body (from the normalised quaternion), covariance, residual, spot counts, solver,
// host_received_ns and solved_ns (published_utime * 1000). cameras stays empty.
void from_lcm(const pose_t& msg, PoseOutput* out);
// pose_t's (and frame_t's) TIME_* code as the pipeline's FrameTime; an unknown code: kUnknown.
FrameTime frame_time_from_lcm(int8_t time_source);

// Decodes `size` bytes into *msg as Msg::decode does, returning the bytes taken or -1, and never
// throwing: LCM 1.3.1's generated decoders throw std::length_error for a string whose length
// field is 0 or negative (found by fuzz_lcm_messages), which from inside LCM's C dispatch would
// end the process on one malformed datagram.
template <class Msg>
int decode_lcm(Msg* msg, const void* data, int size) noexcept {
  try {
    return msg->decode(data, 0, size);
  } catch (...) {
    return -1;
  }
}
// The truth's ground_from_body (normalised quaternion).
Rigid3 ground_from_body(const truth_t& msg);
// The truth message of frame instant `seq` at mid-exposure (what `planepose sim` publishes):
// position, orientation and Euler angles as pose_t carries them.
truth_t truth_message(int64_t seq, int64_t mid_exposure_ns, const Rigid3& ground_from_body,
                      const Vec3& angular_velocity_in_body, const Vec3& velocity_in_ground);

// The rig message (rig_t) of a daemon that measures with `rig`: its walls, cameras, targets and
// frames, lcm.source_id, the software `version` and the XXH3-64 of `effective_config` (16 hex
// digits). utime is left 0 (the publisher sets it at each publication). Ids are cut to
// kLcmMaxIdLength bytes; at most rig_t::MAX_WALLS walls, MAX_CAMERAS cameras and MAX_TARGETS
// disks (the config allows no more cameras than health_t carries).
rig_t rig_message(const Rig& rig, const LcmOptions& lcm, const std::string& version,
                  const std::string& effective_config);

// Names of the codes as the listener prints them ("OK", "TOO_FEW_SPOTS", "PM"; "?" unknown).
const char* lcm_status_name(int8_t status);
const char* lcm_reason_name(int8_t reason);
const char* lcm_solver_name(int8_t solver);
const char* lcm_health_state_name(int8_t state);

// --- publisher ---

// The daemon's LCM sink: one pose_t per pose on lcm.pose_channel, one spots_t per present
// camera of the pose on lcm.spots_channel, one health_t per snapshot on lcm.health_channel, and
// (given a rig description) the rig_t on lcm.rig_channel at start-up and with every health_t.
// Messages are encoded into buffers kept between calls and sent as raw bytes: after the first
// poses (warm-up) on_pose allocates nothing. A failed publish is counted, never thrown.
class LcmPublisher : public PoseSink {
 public:
  struct Counters {
    int64_t poses = 0;     // pose_t sent
    int64_t spots = 0;     // spots_t sent
    int64_t health = 0;    // health_t sent
    int64_t rigs = 0;      // rig_t sent
    int64_t failures = 0;  // lcm_publish or encode failures, all channels
  };

  // Throws std::runtime_error when LCM cannot be created for options.url (the message names the
  // URL and how to give udpm its multicast route). The options are taken as checked
  // (load_config does).
  // rig_description (rig_message), when given, goes out on lcm.rig_channel now and before every
  // health message, and its version into every health_t.
  LcmPublisher(const LcmOptions& options, const Rig& rig, const rig_t* rig_description = nullptr);
  ~LcmPublisher() override;
  LcmPublisher(const LcmPublisher&) = delete;
  LcmPublisher& operator=(const LcmPublisher&) = delete;

  void on_pose(const PoseOutput& pose) override;
  void on_health(const HealthSnapshot& health) override;

  Counters counters() const;  // any thread

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// --- listener ---

// Latency histogram with exact maximum: 1 us bins below 10 ms, 10 us below 100 ms, 100 us below
// 1 s, 1 ms below 10 s (values above count in the last bin; negative ones, from a publisher
// whose clock runs behind, in the first). Percentiles are the lower edge of their bin.
class LatencyHistogram {
 public:
  LatencyHistogram();
  void add(int64_t latency_us);
  void clear();
  int64_t count() const { return count_; }
  double percentile_us(double p) const;  // p in [0, 1]; 0 when empty
  int64_t max_us() const { return count_ > 0 ? max_ : 0; }

 private:
  std::vector<int64_t> bins_;
  int64_t count_ = 0;
  int64_t max_ = 0;
};

// Estimated minus true, from the messages: Euler angle differences wrapped to (-180, 180] deg
// and position differences in mm (the keys of kErrorKeyNames; the same as pose_error() on the
// messages' poses, away from the Euler singularity).
ErrorVector pose_error(const pose_t& pose, const truth_t& truth);

struct ListenOptions {
  double gap_factor = 1.5;  // a utime step above this many median periods is a gap
  // Poses and truths wait this long (in utime) for their partner before they are dropped.
  int64_t match_window_us = 5'000'000;
  // A pose and a truth pair when their utimes differ by at most this (the nearest one): the
  // pose's time is the cameras' mapped clock, the truth's the simulator's, so they differ by
  // the mapping's error (time_error_us).
  int64_t truth_tolerance_us = 2'000;
  bool pair_truth = true;  // pair poses with truths (PoseListener: when it subscribes to truth)
  // Only the poses and health of this source_id count (several daemons on one network); the
  // others are counted as other_source_messages. All of them when by_source is false.
  bool by_source = false;
  std::string source;
  // The horizon of ExtrapolationErrors (with truth pairing), microseconds past each OK pose.
  int64_t extrapolation_horizon_us = 10'000;
};

// The last pose seen, for the per-second line.
struct LastPose {
  bool valid = false;
  int64_t seq = 0, utime = 0;
  int8_t status = pose_t::INVALID, reason = pose_t::NONE;
  std::array<double, 3> position_mm{}, euler_deg{};
  bool euler_singular = false;
};

// Rates estimated minus true (pose_t against truth_t) over the matched OK poses that carry
// rates: per body axis for the angular velocity, per ground axis for the linear one, and the
// mean NEES of each against the pose's rates_covariance blocks (3 when the covariance is honest;
// over the poses with a positive-definite block).
struct RateErrors {
  int64_t samples = 0;
  std::array<double, 3> angular_rms_deg_s{}, angular_mean_deg_s{};
  std::array<double, 3> linear_rms_mm_s{}, linear_mean_mm_s{};
  double angular_nees = 0, linear_nees = 0;
  int64_t angular_nees_samples = 0, linear_nees_samples = 0;
};

// What a consumer's client::PoseBuffer (client.hpp) makes of the stream: after each OK pose,
// the attitude `horizon_ms` past it (extrapolated with the pose's rates), against the truth at
// that instant; beside it the error of holding the pose instead, and the poses' own error.
// Errors are rotation angles; p99s are the lower edges of their bins: 1e-6 deg below 0.01 deg,
// 1e-5 below 0.1, 1e-4 below 1, 1e-3 below 10 (LatencyHistogram's, in 1e-6 deg).
struct ExtrapolationErrors {
  double horizon_ms = 0;
  int64_t samples = 0;     // extrapolations that met their truth
  int64_t ok_answers = 0;  // of them, answers with status OK
  double pose_p99_deg = 0, extrapolated_p99_deg = 0, held_p99_deg = 0;
};

struct ListenSummary {
  int64_t poses = 0, ok = 0, degraded = 0, invalid = 0;  // invalid includes unknown codes
  double rate_hz = 0.0;  // (poses - 1) over the utime span of the poses
  int64_t gaps = 0;      // seq jumps or utime steps > gap_factor x median period
  int64_t missing = 0;   // poses missing by seq inside forward jumps
  int64_t first_utime = 0, last_utime = 0;
  double latency_p50_ms = 0, latency_p99_ms = 0, latency_max_ms = 0;  // of latency_us
  int64_t truths = 0;                                                 // truth_t received
  int64_t truth_matched = 0;  // poses paired with the truth nearest in utime (any status)
  // |pose utime - truth utime| of the pairs, us.
  double time_error_p50_us = 0, time_error_p99_us = 0, time_error_max_us = 0;
  // Whether the poses' own time_uncertainty_us covers that error: over the pairs whose pose
  // states one (> 0), the median stated, and the share with |error| <= 3 sigma + 1 us (the
  // microsecond steps of both utimes); 0 samples when none states one.
  int64_t time_sigma_samples = 0;
  double time_sigma_p50_us = 0, time_within_3_sigma = 0;
  int64_t truth_unmatched = 0;  // poses dropped without a truth within the window
  // Poses of instants before the first truth heard (all poses while none came): their truth
  // went out before the listener subscribed, so they cannot be matched.
  int64_t poses_before_truth = 0;
  ErrorStats errors;  // over the matched OK poses; samples = their number
  RateErrors rate_errors;
  // The mean NEES of the matched OK poses' errors (rotation as a ground-frame small angle, then
  // position) against their covariance (6 when it is honest), over those with a
  // positive-definite one; 0 when none.
  double pose_nees = 0;
  int64_t pose_nees_samples = 0;
  ExtrapolationErrors extrapolation;
  int64_t health_messages = 0;
  int64_t decode_errors = 0;  // messages on our channels that are not of the channel's type
  int8_t health_state = -1;   // of the last health_t; -1 before the first
  std::string health_message;
  int64_t rig_messages = 0;  // rig_t received (of the sources taken)
  rig_t rig{};               // the last of them (num_cameras etc. 0 before the first)
  LastPose last;
  // The source_ids of the poses, health and rig messages heard, in the order first heard (at
  // most kMaxSources; the number of further distinct ones in sources_beyond, counted up to
  // kMaxSourcesCounted), and the messages of sources left out (ListenOptions::by_source).
  static constexpr size_t kMaxSources = 16;
  static constexpr size_t kMaxSourcesCounted = 4096;
  std::vector<std::string> sources;
  int64_t sources_beyond = 0;
  int64_t other_source_messages = 0;
};

// What changed since the previous take_interval() (the per-second line).
struct ListenInterval {
  int64_t poses = 0, ok = 0, degraded = 0, invalid = 0, gaps = 0;
  double rate_hz = 0.0;  // from the utimes of the interval's poses (0 below two)
  double latency_p50_ms = 0, latency_p99_ms = 0;
};

// The figures of `planepose listen`, from the decoded messages (pure, single-threaded).
class ListenStats {
 public:
  explicit ListenStats(const ListenOptions& options = {});
  void add_pose(const pose_t& msg);
  void add_truth(const truth_t& msg);
  void add_health(const health_t& msg);
  void add_rig(const rig_t& msg);
  void add_decode_error();
  // Whether a message of this source_id counts (ListenOptions::by_source).
  bool takes(const std::string& source_id) const {
    return !options_.by_source || source_id == options_.source;
  }
  ListenSummary summary() const;
  ListenInterval take_interval();

 private:
  struct Sample {  // what the pairing keeps of a pose or a truth
    int8_t status = pose_t::INVALID;
    std::array<double, 3> position_mm{}, euler_deg{};
    std::array<double, 4> orientation{};  // w, x, y, z
    std::array<double, 36> covariance{};  // a pose's
    bool has_rates = false;
    std::array<double, 3> angular_velocity{}, velocity_mm_s{};
    std::array<double, 36> rates_covariance{};  // a pose's
    float time_uncertainty_us = 0;              // a pose's
  };
  struct RateSums {
    int64_t n = 0;
    std::array<double, 3> w_sum{}, w_sq{}, v_sum{}, v_sq{};
    double w_nees = 0, v_nees = 0;
    int64_t w_nees_n = 0, v_nees_n = 0;
    double pose_nees = 0;
    int64_t pose_nees_n = 0;
  };
  void match(const Sample& pose, const Sample& truth, int64_t time_error_us);
  void add_rate_error(const Sample& pose, const Sample& truth);
  void add_pose_nees(const Sample& pose, const Sample& truth);
  struct Prediction {  // an extrapolation waiting for the truth of its instant
    std::array<double, 4> extrapolated{}, held{};
    bool ok = false;
  };
  void predict(const pose_t& m);
  void judge(const Prediction& p, const std::array<double, 4>& truth);
  // The partner in `pending` nearest to `utime` within truth_tolerance_us, taken out of it
  // (false: none).
  bool take_nearest(std::map<int64_t, Sample>* pending, int64_t utime, Sample* out,
                    int64_t* time_error_us);
  void expire(int64_t now_utime);
  double median_period_us() const;
  // Notes the source; false when its messages do not count (counted as other_source_messages).
  bool heard_from(const std::string& source_id);

  ListenOptions options_;
  ListenSummary s_;
  LatencyHistogram latency_;
  LatencyHistogram time_error_;
  LatencyHistogram time_sigma_;  // of the pairs whose pose states its time's uncertainty
  int64_t time_within_3_sigma_ = 0;
  ErrorAccumulator errors_;
  RateSums rate_sums_;
  // Median of the recent utime steps: a small ring of the last positive steps.
  std::array<int64_t, 63> steps_{};
  size_t n_steps_ = 0, next_step_ = 0;
  std::set<std::string> beyond_;  // the sources past ListenSummary::kMaxSources
  bool have_last_ = false;
  int64_t last_seq_ = 0, last_utime_ = 0;
  // Partners waiting for each other, by utime.
  std::map<int64_t, Sample> pending_poses_, pending_truths_;
  // The extrapolation: the consumer's buffer, the predictions waiting for their truth (by the
  // utime they are for) and the recent truths' attitudes for predictions that come after them.
  client::PoseBuffer buffer_;
  std::map<int64_t, Prediction> pending_predictions_;
  std::map<int64_t, std::array<double, 4>> recent_truths_;
  LatencyHistogram pose_angle_, extrapolated_angle_, held_angle_;  // in 1e-6 deg
  int64_t extrapolation_ok_ = 0;
  // poses_before_truth: the utime of the first truth (INT64_MAX: none yet), and the utimes of
  // the poses that came before it (up to a bound; beyond it they are counted as before it).
  int64_t first_truth_utime_ = INT64_MAX;
  std::vector<int64_t> poses_before_any_truth_;
  int64_t poses_before_any_truth_overflow_ = 0;
  // Interval figures.
  ListenInterval interval_;
  int64_t interval_first_utime_ = 0, interval_last_utime_ = 0, interval_utime_poses_ = 0;
  bool interval_anchored_ = false;  // interval_first_utime_ is the previous interval's last pose
  std::vector<int64_t> interval_latency_;
};

// Sees every decoded pose and truth on the listener's thread, in arrival order (the CSV
// writers of `listen --poses-csv / --truth-csv`). Must not block for long.
class ListenTap {
 public:
  virtual ~ListenTap() = default;
  virtual void on_pose(const pose_t& msg) = 0;
  virtual void on_truth(const truth_t& msg) = 0;
};

// Subscribes to the pose channel (and the truth and health channels) and feeds a ListenStats,
// on its own thread between start() and stop(), or on the caller's with handle().
class PoseListener {
 public:
  // Channels: pose_channel as given (empty: lcm.pose_channel); truth only when `truth`.
  // Throws std::runtime_error when LCM cannot be created for lcm.url (as LcmPublisher).
  PoseListener(const LcmOptions& lcm, const std::string& pose_channel, bool truth,
               const ListenOptions& options = {});
  ~PoseListener();  // stop()
  PoseListener(const PoseListener&) = delete;
  PoseListener& operator=(const PoseListener&) = delete;

  // Messages go to `tap` too (nullptr: none); set it before start(). The tap outlives stop().
  void set_tap(ListenTap* tap);
  void start();
  void stop();
  // Handles the messages that arrive within timeout_ms (not while started): 1 when one or more
  // were handled, 0 on timeout, -1 on an LCM error.
  int handle(int timeout_ms);

  ListenSummary summary() const;  // any thread
  ListenInterval take_interval();
  const std::string& pose_channel() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace planepose
