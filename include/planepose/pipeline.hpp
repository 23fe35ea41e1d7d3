// The live measurement pipeline (issue 5): frame sources, bounded lock-free SPSC rings between
// stages, per-camera detection, timestamp pairing, association + solve, and the outputs. This is
// the one layer with threads (docs/architecture.md). Sources (Aravis cameras, replay, image
// folders) and sinks (LCM, CSV, tests) plug in through the interfaces below; nothing downstream of
// a source can tell which kind it is, and nothing here links LCM.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "planepose/associate.hpp"
#include "planepose/core.hpp"
#include "planepose/image.hpp"
#include "planepose/rates.hpp"
#include "planepose/rig.hpp"
#include "planepose/ring.hpp"
#include "planepose/solver.hpp"

namespace planepose {

// --- frames ---

// How a frame's timestamp was put on the host's clock (pose_t's TIME_* codes, docs/frames.md).
enum class FrameTime : int8_t {
  kUnknown = 0,    // a replayed frame of a recording made before frames carried it
  kLatch = 1,      // the camera's clock, mapped by latching it (time_source latch)
  kHost = 2,       // its arrival on the host, less its transfer and exposure (time_source host)
  kSimulated = 3,  // an in-process simulation's: exact
  kPtp = 4,        // the camera's PTP time, in the master's timescale (time_source ptp)
};
const char* to_string(FrameTime t);  // "unknown", "latch", "host", "simulated", "ptp"

struct FrameInfo {
  int camera = -1;               // index into Rig::cameras
  int64_t timestamp_ns = 0;      // camera timestamp: the trigger instant (exposure start)
  int64_t exposure_ns = 0;       // the pose refers to timestamp + exposure / 2 (docs/frames.md)
  int64_t host_complete_ns = 0;  // CLOCK_REALTIME when the frame was complete on the host
  uint64_t frame_id = 0;         // the camera's counter; never used for pairing
  // Set by the replay of a recording: what the live pipeline decided for this frame where
  // timing decided it (FrameRecorder), so that the replay decides the same way. The instant
  // whose tracking windows detection tried (-1: full frame), and the cameras solved together in
  // the frame's instant (bit c = camera c; 0: it came late and was dropped); -1: no record, and
  // a replay that is not real-time then detects the full frame (deterministic).
  int64_t replay_windows_instant_ns = -1;
  int32_t replay_instant_cameras = -1;
  FrameTime time = FrameTime::kUnknown;
  double time_sigma_ns = 0.0;  // 1-sigma of timestamp_ns on the host clock (0: exact, unknown)
};

// A frame lent by a source. The pixels stay valid until release() (or destruction), which gives
// the buffer back to where it came from (the Aravis stream's pool, a replay pool). Move-only.
class FrameHandle {
 public:
  using Releaser = void (*)(void* context, void* token);
  FrameHandle() = default;
  FrameHandle(const ImageView& image, const FrameInfo& info, Releaser releaser, void* context,
              void* token)
      : image_(image), info_(info), releaser_(releaser), context_(context), token_(token) {}
  FrameHandle(FrameHandle&& o) noexcept { *this = std::move(o); }
  FrameHandle& operator=(FrameHandle&& o) noexcept {
    if (this != &o) {
      release();
      image_ = o.image_;
      info_ = o.info_;
      releaser_ = o.releaser_;
      context_ = o.context_;
      token_ = o.token_;
      o.releaser_ = nullptr;
      o.image_ = {};
    }
    return *this;
  }
  FrameHandle(const FrameHandle&) = delete;
  FrameHandle& operator=(const FrameHandle&) = delete;
  ~FrameHandle() { release(); }
  void release() {
    if (releaser_) releaser_(context_, token_);
    releaser_ = nullptr;
    image_ = {};
  }
  explicit operator bool() const { return image_.data != nullptr; }
  const ImageView& image() const { return image_; }
  const FrameInfo& info() const { return info_; }

 private:
  ImageView image_;
  FrameInfo info_;
  Releaser releaser_ = nullptr;
  void* context_ = nullptr;
  void* token_ = nullptr;
};

// A camera's clock as health reports it (health_t's CLOCK_* codes).
enum class ClockState : int8_t {
  kHost = 0,      // time_source host: no camera clock, frames timed by their arrival
  kUnsynced = 1,  // no mapping of its clock (yet): its frames are left out
  kSynced = 2,
  kInDoubt = 3,   // its newest latches disagree with the mapping (its clock jumped?)
  kExact = 4,     // a simulation's camera: exact times
  kRecorded = 5,  // a replay: the times the recording holds
};
// "host", "unsynced", "synced", "in doubt", "exact", "recorded"
const char* to_string(ClockState s);

// Per-camera acquisition figures, for health (cumulative since start).
struct CameraHealth {
  std::string id;
  bool connected = false;
  int64_t frames = 0;          // complete frames delivered
  int64_t incomplete = 0;      // buffers with missing packets (ARV_BUFFER_STATUS_MISSING_PACKETS)
  int64_t timeouts = 0;        // ARV_BUFFER_STATUS_TIMEOUT
  int64_t other_failures = 0;  // every other non-SUCCESS status
  int64_t underruns = 0;       // no free buffer when a frame arrived
  int64_t queue_drops = 0;     // complete frames the pipeline could not take (it fell behind)
  // Instants the camera never exposed: software-trigger instants not triggered, or pulses of
  // its trigger line it missed (a gap in time without one in its frame counter).
  int64_t missed_triggers = 0;
  int64_t missing_packets = 0;  // stream statistics
  int64_t resend_requests = 0;
  int32_t reconnects = 0;
  int64_t last_frame_ns = 0;  // host time of the last complete frame
  // Its clock on the host's (docs/frames.md, "Camera clocks"): the mapping now, as a frame
  // stamped now would get it.
  ClockState clock = ClockState::kHost;
  double clock_offset_s = 0.0;        // host - camera at the mapping's reference
  double clock_drift_ppm = 0.0;       // the camera clock's rate error
  double clock_uncertainty_us = 0.0;  // 1-sigma of a frame's time mapped now
  int64_t clock_sync_ns = 0;          // host time of the newest latch in the mapping (0: none)
  int64_t drops() const {
    return incomplete + timeouts + other_failures + underruns + queue_drops + missed_triggers;
  }
};

enum class CameraEvent : int8_t { kLost = 0, kReconnected = 1 };
const char* to_string(CameraEvent e);

// Receives a source's frames and events, on the source's threads. on_frame must not block; it
// returns false when it could not take the frame (its queue is full) and then leaves the handle
// untouched: a live source drops it (releases it and counts a queue drop), a replay that is not
// real-time offers it again a little later.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual bool on_frame(FrameHandle&& frame) = 0;
  virtual void on_camera_event(int camera, CameraEvent event) = 0;
  // A source of detections instead of frames (a spots-only log, record.hpp): one camera
  // frame's spots go to pairing and solve directly, as if detection had found them. Same
  // contract as on_frame; a source uses one or the other. This default takes nothing.
  virtual bool on_spots(const FrameInfo& /*info*/, const std::vector<Spot>& /*spots*/,
                        bool /*full_frame*/) {
    return false;
  }
};

// Aravis cameras, a recording, an image folder: the pipeline cannot tell them apart.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int camera_count() const = 0;
  // Starts delivering. Throws at start-up only (a device that cannot be opened or configured,
  // with a message that names it and what it refused).
  virtual void start(FrameSink* sink) = 0;
  // Stops delivering and joins the source's threads; frames lent out stay valid until released.
  virtual void stop() = 0;
  // Cumulative figures, one per camera (any thread).
  virtual void health(std::vector<CameraHealth>* out) const = 0;
  // A finite source (replay) that has delivered everything.
  virtual bool finished() const { return false; }
  // A replay that offers its frames in timestamp order: every frame it has with a timestamp
  // before this one has been taken by the sink (INT64_MIN: no such promise). Read before the
  // stages' queues, it tells the pairing that a camera with nothing queued has no frame for an
  // earlier instant: without it, a partner that never comes is waited for while the source
  // waits for room in the other camera's full queue.
  virtual int64_t delivered_before_ns() const { return INT64_MIN; }
  // Frames come at the pace of the cameras (live): the pairing waits for a missing partner
  // until a deadline on the host clock. A source that is not real-time (a replay at full
  // speed) is waited for instead, so that its pairing does not depend on the machine's load.
  virtual bool realtime() const { return true; }
};

// Keeps what the pipeline accepted, for a recording (record.hpp). Never blocks: a recorder
// that cannot keep up leaves the frame out and counts it.
struct RecordingHealth {
  bool active = false;         // recording now
  bool failed = false;         // stopped by an error, the disk budget or a full disk (see message)
  int64_t bytes = 0;           // written so far, all files
  int64_t dropped_frames = 0;  // left out of the recording (writer queue full), all cameras
  std::string message;
};

class FrameRecorder {
 public:
  virtual ~FrameRecorder() = default;
  // On the frame's detection thread, after detection and before its buffer goes back;
  // windows_instant_ns: the instant whose tracking windows were tried (-1: full frame).
  virtual void on_frame(const FrameHandle& frame, int64_t windows_instant_ns) = 0;
  // On the solve thread, for every frame given to on_frame, in order per camera: solved in an
  // instant with the cameras of `instant_cameras` (bit c = camera c), or 0: dropped as late.
  virtual void on_paired(int camera, int64_t timestamp_ns, uint32_t instant_cameras) = 0;
  // Any thread.
  virtual void health(RecordingHealth* out) const = 0;
};

// --- outputs ---

// One camera's detections of a frame instant, labelled by the association.
struct CameraSpots {
  FrameInfo info;
  bool present = false;  // false: no frame of this camera for the instant
  std::vector<Spot> spots;
  std::vector<SpotLabel> labels;  // per spot; disk = -1 when unassigned
  int rejected = 0;               // blobs the detector rejected
  bool full_frame = false;        // full-frame detection (else tracking windows)
};

// Reason codes of a pose as pose_t carries them (SolveReason plus the pipeline's own).
enum class PoseReason : int8_t {
  kNone = 0,
  kTooFewSpots = 1,
  kDegeneratePlane = 2,
  kNoCenter = 3,
  kParallelNormals = 4,
  kBadLabel = 5,
  kSingleCenter = 6,
  kNoOrientation = 7,
  kCameraMissing = 8,  // a camera's frame is missing for the instant
  kNotVerified = 9,    // no assignment of the spots verified (tracking lost, re-acquiring)
  kInconsistent = 10,  // DEGRADED: the verified spots fail ML's chi-square test even after a
                       // re-acquisition (a spot or the noise model is wrong): PM's pose, PM
  kClockInDoubt = 11,  // DEGRADED: the instant's time uncertainty is above
                       // PipelineOptions::max_time_uncertainty_us (a clock lost or disputed)
};
const char* to_string(PoseReason r);
PoseReason pose_reason(SolveReason r);

struct PoseOutput {
  int64_t seq = 0;   // frame-instant sequence number
  int64_t t_ns = 0;  // mid-exposure instant (docs/frames.md)
  PoseStatus status = PoseStatus::kInvalid;
  PoseReason reason = PoseReason::kNone;
  Rigid3 ground_from_body;
  std::array<double, 36> covariance{};  // row-major 6x6 (rotation rad, translation mm); 0: none
  double rms_px = 0.0;
  int spots_used = 0;
  int spots_expected = 0;
  SolverMethod solver = SolverMethod::kPm;
  AssociationStatus association = AssociationStatus::kLost;
  // How t_ns was known: the worst of the instant's frames (FrameInfo::time, time_sigma_ns).
  FrameTime time = FrameTime::kUnknown;
  double time_sigma_ns = 0.0;
  int64_t host_received_ns = 0;      // the last frame of the instant complete on the host
  int64_t solved_ns = 0;             // CLOCK_REALTIME when the pose was ready for the sinks
  std::vector<CameraSpots> cameras;  // per camera of the rig
  RateEstimate rates;                // the output stage's rates (invalid for an INVALID pose)
};

// kStarting: a live start, until every camera has sent a frame (no pose is published before).
enum class HealthState : int8_t { kOk = 0, kDegraded = 1, kError = 2, kStarting = 3 };
const char* to_string(HealthState s);

struct StageHealth {
  std::string name;
  int queue_depth = 0;
  int64_t drops = 0;
};

struct HealthSnapshot {
  int64_t t_ns = 0;  // CLOCK_REALTIME
  std::vector<CameraHealth> cameras;
  std::vector<StageHealth> stages;
  int64_t poses = 0, ok = 0, degraded = 0, invalid = 0;
  // Instants of the frame grid between two solved ones for which no camera's frame reached
  // the solve stage (lost, dropped, or never sent: a missed trigger, a stalled camera): they
  // have no pose. poses + output drops + this = the instants from the first pose to the last.
  int64_t instants_without_frames = 0;
  double latency_p50_ms = 0, latency_p99_ms = 0, latency_max_ms = 0;  // frame complete -> ready
  double cpu_percent = 0;  // process CPU use, percent of one core, since the last snapshot
  HealthState state = HealthState::kOk;
  std::string message;
  bool final = false;  // the last snapshot, at stop
  RecordingHealth recording;
};

// Where poses and health go (LCM publisher, CSV writer, a test). Called on the pipeline's output
// thread only; must not block for long.
class PoseSink {
 public:
  virtual ~PoseSink() = default;
  virtual void on_pose(const PoseOutput& pose) = 0;
  virtual void on_health(const HealthSnapshot& health) = 0;
};

// --- the pipeline ---

struct PipelineOptions {
  int queue_capacity = 16;  // per ring between stages
  double tolerance_us =
      500;  // frames of one instant differ by less than this (pairing.tolerance_us)
  // How long after a frame completes the pairing waits for the other cameras' frames of its
  // instant before it solves without them, in frame periods.
  double max_wait_periods = 2.5;  // a late partner (a scheduling hiccup) still pairs
  // An instant whose time is less certain than this (1-sigma, its frames' worst) gives a
  // DEGRADED pose (kClockInDoubt): a camera's clock mapping has lost its latches or disputes
  // them. 0 switches the check off.
  double max_time_uncertainty_us = 100.0;
  int64_t frame_period_ns = 10'000'000;  // from the cameras' rate (not a config key)
  bool tracking = true;                  // tracking-window detection around the predicted spots
  double health_period_s = 1.0;
  // SCHED_RR priority of the stage threads (detection, pairing and solve, output) when the
  // source is live: above every ordinary process, so that a busy machine delays no pose, and
  // below the acquisition threads (acquisition.thread_priority), whose packets come first.
  // Where SCHED_RR is not permitted, nice -10, else as they are. 0 leaves them alone. A replay
  // never raises them: it would hold the cores for as long as it runs.
  int thread_priority = 5;
  RateOptions rates;  // the output stage's rate filter (config section `rates`)
  std::string check() const;
};

// The config sections of these options (options.hpp): `pairing` holds tolerance_us, `pipeline`
// the rest (frame_period_ns follows the cameras and is no key).
const OptionSection<PipelineOptions>& pairing_options_section();
const OptionSection<PipelineOptions>& pipeline_options_section();

// Raises the calling thread to SCHED_RR `priority` (not inherited across fork), else to nice
// -10; 0 leaves it alone. Says what it got, for the log; *raised: it got one of the two.
// Directly, not through arv_make_thread_realtime(), whose rtkit fallback opens a D-Bus
// connection (and its thread) and lowers the process' RLIMIT_RTTIME.
std::string raise_thread_priority(int priority, bool* raised);

class Pipeline {
 public:
  // Throws std::invalid_argument when an option is inconsistent (start-up only).
  Pipeline(const Rig& rig, const DetectorOptions& detector, const SolverOptions& solver,
           const AssociationOptions& association, const PipelineOptions& options, PoseSink* sink);
  ~Pipeline();  // stop()
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // A recorder to hand every accepted frame and its pairing to (before start; may be null).
  void set_recorder(FrameRecorder* recorder);
  // Starts the stage threads, then the source.
  void start(FrameSource* source);
  // Stops the source, drains what is queued, publishes a final health snapshot, joins.
  void stop();
  // For a finite source: true once everything it delivered has been published.
  bool drained() const;
  HealthSnapshot health() const;
  // What the stage threads got of PipelineOptions::thread_priority (after start), for the log:
  // e.g. "SCHED_RR 5", or why not; empty when they were left alone.
  std::string thread_priority() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace planepose
