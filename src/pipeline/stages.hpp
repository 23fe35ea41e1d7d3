// The pipeline's stages, wired by Pipeline (pipeline.cpp):
//
//   source threads --CameraChannel::frames--> DetectStage (one per camera, its own thread)
//   --CameraChannel::detected--> SolveStage (pairing, association, verified pose, the next
//   instant's windows back through CameraChannel::prediction) --poses--> OutputStage (sinks,
//   latency, health).
//
// The Pipeline owns the rings (a CameraChannel per camera and the pose ring), the threads and
// the shared run state; a stage holds only its own working state and runs its loop on the thread
// the Pipeline gives it. Every ring is bounded; a stage that finds the next ring full drops the
// item and counts it, so acquisition never blocks (a replay waits instead: it is never dropped
// for speed). Threads sleep on a futex word per consumer and are woken by their producer.
// Internal to the pipeline library: not installed, not part of the public API.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "planepose/associate.hpp"
#include "planepose/pairer.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/ring.hpp"
#include "planepose/solver.hpp"

namespace planepose::stages {

// A consumer's sleep: the producer bumps the word and wakes; the consumer reads the word before
// it looks at its rings, so a wake between the look and the sleep is not lost.
class Waker {
 public:
  uint32_t ticket() const { return word_.load(std::memory_order_acquire); }
  void wake();
  // Sleeps until woken after `ticket` was read, or for at most timeout_ns (< 0: no limit).
  void wait(uint32_t ticket, int64_t timeout_ns);

 private:
  static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t));
  std::atomic<uint32_t> word_{0};
};

// Triple buffer: the latest value from one producer to one consumer, wait-free on both sides.
template <class T>
class Latest {
 public:
  T& back() { return slots_[back_]; }
  void publish() { back_ = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel) & kIndex; }
  // Takes the newest published value if there is one; front() is the consumer's copy.
  void update() {
    if (middle_.load(std::memory_order_acquire) & kFresh)
      front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndex;
  }
  const T& front() const { return slots_[front_]; }

 private:
  static constexpr int kFresh = 4, kIndex = 3;
  T slots_[3];
  std::atomic<int> middle_{1};
  int back_ = 0, front_ = 2;
};

constexpr int kMaxWindows = 128;
constexpr int64_t kIdle = Pairer::kIdle;  // CameraChannel::detecting_ns of a stage holding none

// The solve stage's tracking windows for one camera's next instant.
struct Prediction {
  int64_t solved_ns = INT64_MIN;  // the newest instant solved (INT64_MIN: none yet)
  int64_t instant_ns = 0;         // the trigger instant the windows are for
  int count = 0;                  // 0: no prediction (full frame)
  std::array<TrackingWindow, kMaxWindows> windows{};
};

struct DetectedFrame {
  FrameInfo info;
  DetectionResult detections;
  bool full_frame = false;
};

// One camera's wiring between the source, its detect stage and the solve stage: the two rings
// and what the stages tell each other about the camera.
struct CameraChannel {
  explicit CameraChannel(size_t capacity) : frames(capacity), detected(capacity) {}
  SpscRing<FrameHandle> frames;      // source -> detect stage
  SpscRing<DetectedFrame> detected;  // detect stage (or a spot source) -> solve stage
  Waker frames_waker;                // the detect stage sleeps on it
  Latest<Prediction> prediction;     // solve stage -> detect stage
  // The timestamp of the frame the detect stage holds (taken from `frames`, not yet published
  // to `detected`), or kIdle.
  std::atomic<int64_t> detecting_ns{kIdle};
  // The start gate: the timestamp of its first frame since start (INT64_MIN: none yet) whose
  // time is known well enough (PipelineOptions::max_time_uncertainty_us); frames before it
  // came, their clock mapping not yet settled (clock_settling).
  std::atomic<int64_t> first_timestamp_ns{INT64_MIN};
  std::atomic<bool> clock_settling{false};
  std::atomic<bool> lost{false};
  std::atomic<int64_t> queue_drops{0};   // `frames` was full
  std::atomic<int64_t> detect_drops{0};  // `detected` was full
  std::atomic<int64_t> late_drops{0};    // came after its instant was solved without it
  std::atomic<int64_t> full_frames{0}, tracked_frames{0};
};

// What the stages share of one run: set up by the Pipeline before the threads start (the plain
// fields), then read and signalled by every thread (the atomics).
struct RunState {
  bool realtime = true;  // a live source (deadlines, drops) or a replay (waits, never drops)
  FrameSource* source = nullptr;
  FrameRecorder* recorder = nullptr;
  Waker solve_waker, output_waker;
  // Each stage finishes what is queued for it once its flag is set, then returns.
  std::atomic<bool> stop_detection{false}, stop_solve{false}, stop_output{false};
  std::atomic<bool> stop_requested{false};  // stop(): the solve stage chooses the boundary
  std::atomic<bool> urgent_health{false};   // a camera event: health at once
  // The first instant the pipeline leaves out at a stop (INT64_MAX: none yet); set by the solve
  // stage, read by the source's threads.
  std::atomic<int64_t> stop_boundary_ns{INT64_MAX};
  std::atomic<int64_t> replay_waiting_ns{INT64_MIN};  // the instant a replay's pairing waits at
  std::atomic<int64_t> instants_without_frames{0};
  std::atomic<int64_t> output_drops{0};  // the pose ring was full
};

// Detection of one camera's frames: the tracking windows the solve stage predicted for the
// frame's instant when they hold, else the full frame.
class DetectStage {
 public:
  DetectStage(CameraChannel& channel, const DetectorOptions& detector, bool tracking,
              double gate_px)
      : ch_(channel), detector_(detector), tracking_(tracking), gate2_(gate_px * gate_px) {}
  // The thread's loop, until RunState::stop_detection and `frames` is empty. `pairer`: the solve
  // stage's (its const checks only).
  void run(RunState& run, const Pairer& pairer);

 private:
  bool await_prediction(const RunState& run, const Pairer& pairer, int64_t instant_ns);

  CameraChannel& ch_;
  SpotDetector detector_;
  const bool tracking_;
  const double gate2_;
};

// Pairing of the cameras' detected frames into instants, association, the verified pose (PM,
// refined by ML where configured) and the next instant's windows.
class SolveStage {
 public:
  SolveStage(const Rig& rig, const SolverOptions& solver, const AssociationOptions& association,
             const PipelineOptions& options, std::vector<CameraChannel*> cameras,
             SpscRing<PoseOutput>& poses);
  // Before the threads start: the pairing for a live source or a replay.
  void reset(bool realtime);
  // The pairing, whose const checks every thread may read.
  const Pairer& pairer() const { return pairer_; }
  const AssociationOptions& association_options() const { return associator_.options(); }
  // The thread's loop, until RunState::stop_solve and nothing is left to pair.
  void run(RunState& run);

 private:
  static Pairer::Options pairer_options(const Rig& rig, const PipelineOptions& o, bool realtime);
  void count_skipped_instants(RunState& run, int64_t instant_ns);
  void drop_heads(const RunState& run, uint32_t cameras, bool late);
  void solve_instant(RunState& run, int64_t t_trigger, uint32_t cameras);

  const Rig& rig_;
  const PipelineOptions& opt_;
  std::vector<CameraChannel*> cams_;
  SpscRing<PoseOutput>& poses_;
  Associator associator_;
  // solver.method ml: the verified assignment's PM pose refined by ML from the centroids.
  const bool use_ml_;
  MlSolver ml_;
  MotionPredictor motion_;
  Pairer pairer_;
  std::vector<Observation> ml_obs_;  // sized at start-up: one per beam end
  std::vector<char> take_;
  std::vector<DetectionResult> results_;
  std::vector<FrameInfo> infos_;
  std::vector<char> full_;
  std::vector<Pairer::Camera> pair_view_;
  AssociationResult assoc_;
  std::vector<PredictedPixel> predicted_;
  int64_t first_trigger_ = -1;
  int64_t previous_solved_ns_ = -1;
  int lost_streak_ = 0;
};

// Delivery of the poses to the sink, their latency and counts, and the health reports.
class OutputStage {
 public:
  // What the rest of the pipeline adds to a health report: the cameras, the stages' queues and
  // drops, the recording, and the states that follow from them.
  class HealthParts {
   public:
    virtual void fill_health(HealthSnapshot* h) = 0;

   protected:
    ~HealthParts() = default;
  };

  OutputStage(const PipelineOptions& options, PoseSink* sink, SpscRing<PoseOutput>& poses);
  // Before the threads start: the CPU-time baseline of the first report.
  void reset();
  // The thread's loop, until RunState::stop_output and the ring is empty; the last report is
  // the final one.
  void run(RunState& run, HealthParts& parts);
  // The last health report sent (any thread).
  HealthSnapshot last_health() const;

 private:
  void emit_health(HealthParts& parts, bool final);

  const PipelineOptions& opt_;
  PoseSink* sink_;
  SpscRing<PoseOutput>& poses_;
  RateFilter rates_;
  std::vector<float> latencies_, scratch_;
  HealthSnapshot health_out_;
  double last_cpu_ = 0, last_wall_ = 0;
  struct Counts {
    int64_t poses = 0, ok = 0, degraded = 0, invalid = 0;
  } counts_, last_counts_;
  mutable std::mutex mutex_;  // last_health_, for last_health() from any thread
  HealthSnapshot last_health_;
};

}  // namespace planepose::stages
