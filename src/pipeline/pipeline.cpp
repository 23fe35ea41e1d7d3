// The pipeline's stages and threads:
//   source threads --(SpscRing<FrameHandle> per camera)--> detection thread per camera
//   --(SpscRing<DetectedFrame> per camera)--> solve thread (pairing by timestamp, association,
//   verified pose, prediction of the next instant's spots) --(SpscRing<PoseOutput>)--> output
//   thread (sinks, latency, health).
// Every ring is bounded; a stage that finds the next ring full drops the item and counts it,
// so acquisition never blocks. Threads sleep on a futex word per consumer and are woken by their
// producer; the solve thread's waits are bounded by the pairing deadline, the output thread's by
// the health period. The solve thread hands each camera's detection thread the tracking windows
// of the next instant through a triple buffer (latest value, wait-free both sides).
#include <linux/futex.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "planepose/pairer.hpp"
#include "planepose/pipeline.hpp"

namespace planepose {

const char* to_string(CameraEvent e) {
  return e == CameraEvent::kLost ? "lost" : "reconnected";
}

const char* to_string(PoseReason r) {
  switch (r) {
    case PoseReason::kNone:
      return "none";
    case PoseReason::kTooFewSpots:
      return "too-few-spots";
    case PoseReason::kDegeneratePlane:
      return "degenerate-plane";
    case PoseReason::kNoCenter:
      return "no-center";
    case PoseReason::kParallelNormals:
      return "parallel-normals";
    case PoseReason::kBadLabel:
      return "bad-label";
    case PoseReason::kSingleCenter:
      return "single-center";
    case PoseReason::kNoOrientation:
      return "no-orientation";
    case PoseReason::kCameraMissing:
      return "camera-missing";
    case PoseReason::kNotVerified:
      return "not-verified";
    case PoseReason::kInconsistent:
      return "inconsistent";
  }
  return "?";
}

PoseReason pose_reason(SolveReason r) {
  // The solver's codes are pose_t's first ones, value for value.
  return static_cast<PoseReason>(static_cast<int8_t>(r));
}

const char* to_string(HealthState s) {
  switch (s) {
    case HealthState::kOk:
      return "OK";
    case HealthState::kDegraded:
      return "DEGRADED";
    case HealthState::kError:
      return "ERROR";
    case HealthState::kStarting:
      return "STARTING";
  }
  return "?";
}

const OptionSection<PipelineOptions>& pairing_options_section() {
  using O = PipelineOptions;
  static const OptionSection<O> section{
      "pairing",
      {option<O>("tolerance_us", &O::tolerance_us, positive(),
                 "frames of different cameras further apart than this never pair; must be less "
                 "than half the frame period of the fastest camera")}};
  return section;
}

const OptionSection<PipelineOptions>& pipeline_options_section() {
  using O = PipelineOptions;
  static const OptionSection<O> section{
      "pipeline",
      {
          option<O>("queue_capacity", &O::queue_capacity, at_least(2),
                    "items per ring between two stages; a stage that finds the next ring full "
                    "drops the item and counts it (acquisition never blocks)"),
          option<O>("max_wait_periods", &O::max_wait_periods, positive(),
                    "how long after a camera's frame the pairing waits for the other cameras' "
                    "frames of its instant before it solves without them, in frame periods"),
          option<O>("tracking", &O::tracking, any_value(),
                    "detect in windows around the spots predicted from the motion (full frame "
                    "when a predicted spot is missing)"),
          option<O>("health_period_s", &O::health_period_s, positive(),
                    "period of `PLANEPOSE_HEALTH` (a camera loss publishes one at once)"),
          option<O>("thread_priority", &O::thread_priority, in_range(0, 98),
                    "SCHED_RR priority of the stage threads (detection, solve, output) with live "
                    "cameras: above ordinary processes, below `acquisition.thread_priority`; "
                    "nice -10 where not permitted; 0 leaves them alone; a replay never raises "
                    "them"),
      }};
  return section;
}

std::string PipelineOptions::check() const {
  if (std::string e = check_options(pairing_options_section(), *this); !e.empty()) return e;
  if (std::string e = check_options(pipeline_options_section(), *this); !e.empty()) return e;
  std::ostringstream e;
  if (frame_period_ns <= 0)
    e << "cameras[].rate_hz: expected a frame period > 0, found " << frame_period_ns << " ns";
  else if (tolerance_us * 1e3 >= 0.5 * static_cast<double>(frame_period_ns))
    e << "pairing.tolerance_us: expected less than half the frame period ("
      << frame_period_ns / 2000.0 << " us), found " << tolerance_us;
  return e.str();
}

std::string raise_thread_priority(int priority, bool* raised) {
  *raised = false;
  if (priority <= 0) return "left as is (thread_priority 0)";
  const pid_t tid = static_cast<pid_t>(syscall(SYS_gettid));
  sched_param p{};
  p.sched_priority = priority;
  if (sched_setscheduler(tid, SCHED_RR | SCHED_RESET_ON_FORK, &p) == 0) {
    *raised = true;
    return "SCHED_RR " + std::to_string(priority);
  }
  const std::string rr_error = std::strerror(errno);
  if (setpriority(PRIO_PROCESS, static_cast<id_t>(tid), -10) == 0) {
    *raised = true;
    return "nice -10 (SCHED_RR " + std::to_string(priority) + " not permitted: " + rr_error + ")";
  }
  return "normal priority (SCHED_RR " + std::to_string(priority) + ": " + rr_error +
         "; nice -10: " + std::strerror(errno) + "; needs CAP_SYS_NICE or an rtprio limit)";
}

namespace {

// A consumer's sleep: the producer bumps the word and wakes; the consumer reads the word before
// it looks at its rings, so a wake between the look and the sleep is not lost.
class Waker {
 public:
  uint32_t ticket() const { return word_.load(std::memory_order_acquire); }
  void wake() {
    word_.fetch_add(1, std::memory_order_acq_rel);
    syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word_), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr,
            0);
  }
  // Sleeps until woken after `ticket` was read, or for at most timeout_ns (< 0: no limit).
  void wait(uint32_t ticket, int64_t timeout_ns) {
    if (word_.load(std::memory_order_acquire) != ticket) return;
    timespec ts{};
    timespec* tp = nullptr;
    if (timeout_ns >= 0) {
      ts.tv_sec = timeout_ns / 1'000'000'000;
      ts.tv_nsec = timeout_ns % 1'000'000'000;
      tp = &ts;
    }
    syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word_), FUTEX_WAIT_PRIVATE, ticket, tp, nullptr,
            0);
  }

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
constexpr int64_t kIdle = Pairer::kIdle;  // Camera::detecting_ns of a detection thread holding none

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

double percentile(std::vector<float>& v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace

struct Pipeline::Impl final : FrameSink {
  struct Camera {
    explicit Camera(size_t capacity, const DetectorOptions& d)
        : in(capacity), out(capacity), detector(d) {}
    SpscRing<FrameHandle> in;
    SpscRing<DetectedFrame> out;
    SpotDetector detector;
    Latest<Prediction> prediction;
    Waker waker;
    std::thread thread;
    std::atomic<int64_t> queue_drops{0};   // the detection stage's input was full
    std::atomic<int64_t> detect_drops{0};  // the solve stage's input was full
    std::atomic<int64_t> late_drops{0};    // came after its instant was solved without it
    std::atomic<int64_t> full_frames{0}, tracked_frames{0};
    std::atomic<bool> lost{false};
    // The timestamp of the frame its detection thread holds (taken from `in`, not yet
    // published to `out`), or kIdle.
    std::atomic<int64_t> detecting_ns{kIdle};
    // The start gate: the timestamp of its first frame since start (INT64_MIN: none yet).
    std::atomic<int64_t> first_timestamp_ns{INT64_MIN};
  };

  Impl(const Rig& r, const DetectorOptions& d, const SolverOptions& s, const AssociationOptions& a,
       const PipelineOptions& o, PoseSink* k)
      : rig(r),
        opt(o),
        sink(k),
        associator(rig, s, a),
        use_ml(s.method == SolverMethod::kMl),
        ml(rig, s),
        motion(rig.world_from_ground),
        outq(static_cast<size_t>(o.queue_capacity)),
        pairer(pairer_options(r, o, true)) {
    if (const std::string e = o.check(); !e.empty()) throw std::invalid_argument(e);
    if (!sink) throw std::invalid_argument("pipeline: no pose sink");
    for (size_t c = 0; c < rig.cameras.size(); ++c)
      cams.push_back(std::make_unique<Camera>(static_cast<size_t>(o.queue_capacity), d));
    const size_t n = rig.cameras.size();
    views.resize(n);
    take.resize(n);
    results.resize(n);
    infos_.resize(n);
    full_.resize(n);
    pair_view.resize(n);
    predicted.reserve(static_cast<size_t>(rig.spots_expected()) * n);
    ml_obs.reserve(static_cast<size_t>(rig.spots_expected()) * n);
    latencies.reserve(65536);
    scratch.reserve(65536);
  }

  // Checks the camera count (start-up): the pairing's camera masks have kMaxCameras bits.
  static Pairer::Options pairer_options(const Rig& rig, const PipelineOptions& o, bool realtime) {
    return {static_cast<int>(rig.cameras.size()), static_cast<int64_t>(o.tolerance_us * 1e3),
            static_cast<int64_t>(o.max_wait_periods * static_cast<double>(o.frame_period_ns)),
            realtime};
  }

  // --- FrameSink, on the source's threads ---

  bool on_frame(FrameHandle&& frame) override {
    const int c = frame.info().camera;
    if (c < 0 || c >= static_cast<int>(cams.size())) return false;
    Camera& cam = *cams[c];
    if (after_stop(frame.info().timestamp_ns)) {
      FrameHandle discarded = std::move(frame);  // after the stop's instant: not part of the run
      return true;
    }
    note_first_frame(cam, frame.info().timestamp_ns);
    FrameHandle* slot = cam.in.claim();
    if (!slot) {
      cam.queue_drops.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    *slot = std::move(frame);
    cam.in.publish();
    cam.waker.wake();
    return true;
  }

  bool on_spots(const FrameInfo& info, const std::vector<Spot>& spots, bool full_frame) override {
    const int c = info.camera;
    if (c < 0 || c >= static_cast<int>(cams.size())) return false;
    Camera& cam = *cams[c];
    if (after_stop(info.timestamp_ns)) return true;
    note_first_frame(cam, info.timestamp_ns);
    DetectedFrame* d = cam.out.claim();  // the source stands in for the detection thread
    if (!d) return false;
    d->info = info;
    d->detections.clear();
    d->detections.spots.assign(spots.begin(), spots.end());
    d->full_frame = full_frame;
    cam.out.publish();
    solve_waker.wake();
    return true;
  }

  // A camera streams from its first frame on. On the source's thread of the camera (one
  // producer).
  static void note_first_frame(Camera& cam, int64_t timestamp_ns) {
    if (cam.first_timestamp_ns.load(std::memory_order_relaxed) == INT64_MIN)
      cam.first_timestamp_ns.store(timestamp_ns, std::memory_order_release);
  }

  // A frame of the stop's instant or later (stop() below): the pipeline no longer takes it.
  bool after_stop(int64_t timestamp_ns) const {
    return pairer.not_before(timestamp_ns, stop_boundary_ns.load(std::memory_order_acquire));
  }

  void on_camera_event(int camera, CameraEvent event) override {
    if (camera < 0 || camera >= static_cast<int>(cams.size())) return;
    cams[camera]->lost.store(event == CameraEvent::kLost, std::memory_order_release);
    // Health at once (DEGRADED on a loss), and no waiting for the lost camera's frames.
    urgent_health.store(true, std::memory_order_release);
    output_waker.wake();
    solve_waker.wake();
  }

  // --- detection, one thread per camera ---

  // A live source's stage threads, at their start (PipelineOptions::thread_priority).
  void raise_stage_thread() {
    if (source_realtime && opt.thread_priority > 0) {
      bool raised = false;
      std::string text = raise_thread_priority(opt.thread_priority, &raised);
      std::lock_guard<std::mutex> lock(stats_mutex);
      if (priority_text.empty() || !raised) priority_text = std::move(text);  // the worst one
    }
    threads_ready.fetch_add(1, std::memory_order_release);
  }

  void detection_loop(int c) {
    raise_stage_thread();
    Camera& cam = *cams[c];
    const double gate2 = associator.options().gate_px * associator.options().gate_px;
    for (;;) {
      const uint32_t ticket = cam.waker.ticket();
      FrameHandle* f = cam.in.front();
      if (!f) {
        if (stop_detection.load(std::memory_order_acquire)) return;
        cam.waker.wait(ticket, -1);
        continue;
      }
      cam.detecting_ns.store(f->info().timestamp_ns, std::memory_order_release);
      FrameHandle frame = std::move(*f);
      cam.in.release();
      const int64_t recorded_windows = frame.info().replay_windows_instant_ns;
      const bool recorded = frame.info().replay_instant_cameras >= 0 && !source_realtime;
      if (recorded && frame.info().replay_instant_cameras == 0) {
        // The live run had solved this frame's instant without it: dropped alike.
        cam.late_drops.fetch_add(1, std::memory_order_relaxed);
        frame.release();
        cam.detecting_ns.store(kIdle, std::memory_order_release);
        solve_waker.wake();
        continue;
      }
      DetectedFrame* d = cam.out.claim();
      // A replay is never dropped for speed: it waits for the solve stage.
      while (!d && !source_realtime && !stop_detection.load(std::memory_order_acquire)) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        d = cam.out.claim();
      }
      if (!d) {
        cam.detect_drops.fetch_add(1, std::memory_order_relaxed);
        cam.detecting_ns.store(kIdle, std::memory_order_release);
        continue;  // the frame goes back to its source here
      }
      d->info = frame.info();
      cam.prediction.update();
      if (source_realtime &&
          pairer.solved(frame.info().timestamp_ns, cam.prediction.front().solved_ns)) {
        // Its instant has been solved without it: the solve stage drops it as late whatever it
        // holds, so it is not detected. A camera that fell behind (a hiccup, a busy core) thus
        // catches up within a ring's length instead of spending full-frame detections, which
        // it gets with no windows for its instant, on frames that can no longer count.
        d->detections.clear();
        d->full_frame = false;
        if (recorder) recorder->on_frame(frame, -1);
        frame.release();
        cam.out.publish();
        cam.detecting_ns.store(kIdle, std::memory_order_release);
        solve_waker.wake();
        continue;
      }
      bool try_windows = false;
      if (recorded) {
        // The windows the live run tried; they come with the solve of the instant before.
        if (recorded_windows >= 0) try_windows = await_prediction(cam, recorded_windows);
      } else if (source_realtime) {
        const Prediction& p = cam.prediction.front();
        try_windows = pairer.same_instant(p.instant_ns, frame.info().timestamp_ns);
      }  // else a replay without a record: the full frame, whatever the solve stage's pace
      const Prediction& p = cam.prediction.front();
      bool full = true;
      if (opt.tracking && p.count > 0 && try_windows) {
        cam.detector.detect_windows(frame.image(), std::span(p.windows.data(), p.count),
                                    &d->detections);
        // Every predicted spot found near its window's centre: tracking holds; else the
        // full frame decides (a spot gone, or the prediction off).
        full = false;
        for (int w = 0; w < p.count && !full; ++w) {
          bool found = false;
          for (const Spot& s : d->detections.spots)
            if ((s.pixel - p.windows[w].center).squaredNorm() <= gate2) {
              found = true;
              break;
            }
          full = !found;
        }
      }
      if (full) cam.detector.detect(frame.image(), &d->detections);
      d->full_frame = full;
      if (recorder)
        recorder->on_frame(frame, opt.tracking && p.count > 0 && try_windows ? p.instant_ns : -1);
      (full ? cam.full_frames : cam.tracked_frames).fetch_add(1, std::memory_order_relaxed);
      frame.release();  // the buffer goes back to the camera as soon as its spots are out
      cam.out.publish();
      cam.detecting_ns.store(kIdle, std::memory_order_release);
      solve_waker.wake();
    }
  }

  // A replay's wait for the prediction of `instant_ns` (published by the solve of the instant
  // before); false when it does not come (a recording with a gap), which makes a full frame.
  bool await_prediction(Camera& cam, int64_t instant_ns) {
    for (int i = 0; i < 20000 && !stop_detection.load(std::memory_order_acquire); ++i) {
      // The solve stage waiting at this instant or later has solved every instant before it:
      // a prediction for this one that is not there now never comes.
      const bool passed =
          pairer.not_before(replay_waiting_ns.load(std::memory_order_acquire), instant_ns);
      cam.prediction.update();
      if (cam.prediction.front().instant_ns == instant_ns) return true;
      if (cam.prediction.front().instant_ns > instant_ns || passed) return false;
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    return false;
  }

  // --- pairing, association and solve ---

  // Grid instants between the last solved instant and this one: none of their frames came.
  void count_skipped_instants(int64_t instant_ns) {
    if (previous_solved_ns >= 0 && instant_ns > previous_solved_ns) {
      const int64_t periods = std::llround(static_cast<double>(instant_ns - previous_solved_ns) /
                                           static_cast<double>(opt.frame_period_ns));
      if (periods > 1) instants_without_frames.fetch_add(periods - 1, std::memory_order_relaxed);
    }
    previous_solved_ns = instant_ns;
  }

  void solve_loop() {
    raise_stage_thread();
    const int n = static_cast<int>(cams.size());
    for (;;) {
      const uint32_t ticket = solve_waker.ticket();
      const bool draining = stop_solve.load(std::memory_order_acquire);
      // The rings and cameras as the pairing sees them, in the order pairer.hpp asks for.
      for (int c = 0; c < n; ++c) {
        Pairer::Camera& k = pair_view[c];
        const DetectedFrame* d = cams[c]->out.front();
        k.has_head = d != nullptr;
        if (d) {
          k.head_ns = d->info.timestamp_ns;
          k.head_host_ns = d->info.host_complete_ns;
          k.head_recorded = d->info.replay_instant_cameras;
        }
        k.lost = cams[c]->lost.load(std::memory_order_acquire);
        k.first_ns = cams[c]->first_timestamp_ns.load(std::memory_order_acquire);
      }
      Pairer::View view{pair_view, 0, draining, stop_requested.load(std::memory_order_acquire),
                        false};
      if (source_realtime) {
        view.now_ns = realtime_ns();
      } else {
        view.source_finished = source->finished();
        view.delivered_before_ns = source->delivered_before_ns();
        for (int c = 0; c < n; ++c)
          if (Pairer::Camera& k = pair_view[c]; !k.has_head) {
            k.queued = cams[c]->in.size() > 0;
            k.detecting_ns = cams[c]->detecting_ns.load(std::memory_order_acquire);
            k.head_after = cams[c]->out.front() != nullptr;  // published after the look
          }
      }
      const PairDecision d = pairer.decide(view);
      if (stop_boundary_ns.load(std::memory_order_relaxed) != pairer.stop_boundary_ns())
        stop_boundary_ns.store(pairer.stop_boundary_ns(), std::memory_order_release);
      switch (d.action) {
        case PairAction::kIdle:
          if (draining) return;
          solve_waker.wait(ticket, -1);
          break;
        case PairAction::kWait:
          if (d.replay_waiting_ns != INT64_MIN)
            replay_waiting_ns.store(d.replay_waiting_ns, std::memory_order_release);
          solve_waker.wait(ticket, d.wait_ns);
          break;
        case PairAction::kDropAfterStop:
        case PairAction::kDropBeforeStart:
        case PairAction::kDropLate:
          drop_heads(d.cameras, d.action == PairAction::kDropLate);
          break;
        case PairAction::kSolve:
          count_skipped_instants(d.instant_ns);
          solve_instant(d.instant_ns, d.cameras);
          break;
      }
    }
  }

  // Lets go of the frames at the heads of the rings of `cameras` (bit c = camera c): in no pose
  // (the recorder is told so); `late`: counted as late drops.
  void drop_heads(uint32_t cameras, bool late) {
    for (size_t c = 0; c < cams.size(); ++c)
      if (const DetectedFrame* d = cams[c]->out.front(); d && (cameras >> c & 1)) {
        if (recorder) recorder->on_paired(static_cast<int>(c), d->info.timestamp_ns, 0);
        if (late) cams[c]->late_drops.fetch_add(1, std::memory_order_relaxed);
        cams[c]->out.release();
      }
  }

  void solve_instant(int64_t t_trigger, uint32_t cameras) {
    const int n = static_cast<int>(cams.size());
    int64_t exposure_ns = 0, host_last = 0;
    int missing = 0;
    for (int c = 0; c < n; ++c) {
      take[c] = cameras >> c & 1;
      if (!take[c]) {
        results[c].clear();
        ++missing;
        continue;
      }
      DetectedFrame* d = cams[c]->out.front();
      std::swap(results[c], d->detections);  // both keep their capacity
      infos_[c] = d->info;
      full_[c] = d->full_frame;
      exposure_ns = d->info.exposure_ns;
      host_last = std::max(host_last, d->info.host_complete_ns);
      cams[c]->out.release();
    }
    if (recorder)
      for (int c = 0; c < n; ++c)
        if (take[c]) recorder->on_paired(c, infos_[c].timestamp_ns, cameras);
    if (first_trigger < 0) first_trigger = t_trigger;
    const int64_t seq = static_cast<int64_t>(
        std::llround(static_cast<double>(t_trigger - first_trigger) / opt.frame_period_ns));
    const int64_t t_mid = t_trigger + exposure_ns / 2;

    const Rigid3 predicted_pose = motion.predict(t_mid);
    AssociationStatus st = associator.track(results, predicted_pose, &assoc);
    if (st == AssociationStatus::kLost) st = associator.reacquire(results, motion.last(), &assoc);
    // ML from the verified PM pose. Spots that do not fit it (the chi-square test fails) mean a
    // wrong assignment: a tracked one is rejected and re-acquired once from the spot pattern;
    // where ML still fails or finds them inconsistent, the PM pose stands (no covariance).
    const MlSolution* ml_sol = nullptr;
    MlStatus ml_status = MlStatus::kFailed;
    const auto refine = [&]() -> MlStatus {
      ml_obs.clear();
      for (const AssignedSpot& a : assoc.assigned)
        if (a.camera >= 0 && a.camera < n && a.index >= 0 &&
            a.index < static_cast<int>(results[a.camera].spots.size()))
          ml_obs.push_back(
              image_observation(results[a.camera].spots[a.index], a.label, a.camera, a.wall));
      if (ml_obs.size() != assoc.assigned.size()) return MlStatus::kFailed;
      const MlSolution& sol = ml.solve(ml_obs, assoc.pose.world_from_body);
      ml_sol = sol.status == MlStatus::kOk || sol.status == MlStatus::kOutliers ? &sol : nullptr;
      ml_status = sol.status;
      return sol.status;
    };
    if (st != AssociationStatus::kLost && use_ml && refine() == MlStatus::kInconsistent &&
        st == AssociationStatus::kTracked) {
      st = associator.reacquire(results, motion.last(), &assoc);
      if (st != AssociationStatus::kLost) refine();
    }
    const bool verified = st != AssociationStatus::kLost;
    const bool ml_inconsistent = verified && use_ml && ml_status == MlStatus::kInconsistent;
    const Rigid3& solved_pose = ml_sol ? ml_sol->world_from_body : assoc.pose.world_from_body;
    if (verified) {
      motion.update(solved_pose, t_mid);
    } else if (++lost_streak >= associator.options().lost_frames_before_reacquire) {
      motion.reset();
    }
    if (verified) lost_streak = 0;

    // The next instant's windows for each camera's detection thread.
    const int64_t next_trigger = t_trigger + opt.frame_period_ns;
    if (verified) predict_pixels(rig, motion.predict(next_trigger + exposure_ns / 2), &predicted);
    for (int c = 0; c < n; ++c) {
      Prediction& p = cams[c]->prediction.back();
      p.solved_ns = t_trigger;
      p.instant_ns = next_trigger;
      p.count = 0;
      if (verified)
        for (const PredictedPixel& px : predicted)
          if (px.camera == c && p.count < kMaxWindows) p.windows[p.count++] = {px.pixel, 0};
      cams[c]->prediction.publish();
    }

    PoseOutput* out = outq.claim();
    // A replay is never dropped for speed: it waits for the output stage.
    while (!out && !source_realtime && !stop_output.load(std::memory_order_acquire)) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      out = outq.claim();
    }
    if (!out) {
      output_drops.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    out->seq = seq;
    out->t_ns = t_mid;
    out->host_received_ns = host_last;
    out->solver = ml_sol ? SolverMethod::kMl : SolverMethod::kPm;
    out->association = st;
    out->covariance.fill(0.0);
    out->rms_px = ml_sol ? ml_sol->rms : assoc.rms_px;
    out->spots_used = !verified ? 0
                      : ml_sol  ? ml_sol->used
                                : static_cast<int>(assoc.assigned.size());
    if (ml_sol) {
      // Row-major, in the ground frame of ground_from_body (solver.hpp's convention).
      const Mat6 cov = covariance_in_ground(rig, ml_sol->covariance_world);
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) out->covariance[static_cast<size_t>(6 * i + j)] = cov(i, j);
    }
    if (verified) {
      out->ground_from_body = ground_from_body(rig, solved_pose);
      out->status = assoc.pose.status;
      out->reason = pose_reason(assoc.pose.reason);
      if (missing > 0 && out->status == PoseStatus::kOk) {
        out->status = PoseStatus::kDegraded;
        out->reason = PoseReason::kCameraMissing;
      } else if (ml_inconsistent && out->status == PoseStatus::kOk) {
        // Not silently OK: the spots that gave this pose do not fit one rigid pose.
        out->status = PoseStatus::kDegraded;
        out->reason = PoseReason::kInconsistent;
      }
      out->spots_expected = static_cast<int>(predicted.size());
    } else {
      out->ground_from_body = Rigid3();
      out->status = PoseStatus::kInvalid;
      out->reason = missing > 0 ? PoseReason::kCameraMissing : PoseReason::kNotVerified;
      out->spots_expected = rig.spots_expected();
    }
    out->cameras.resize(static_cast<size_t>(n));
    for (int c = 0; c < n; ++c) {
      CameraSpots& cs = out->cameras[c];
      cs.present = take[c];
      cs.info = take[c] ? infos_[c] : FrameInfo{c, t_trigger, exposure_ns, 0, 0};
      cs.full_frame = take[c] && full_[c];
      cs.spots.assign(results[c].spots.begin(), results[c].spots.end());
      cs.labels.assign(cs.spots.size(), SpotLabel{-1, -1, -1});
      cs.rejected = static_cast<int>(results[c].rejected.size());
    }
    if (verified)
      for (size_t k = 0; k < assoc.assigned.size(); ++k) {
        const AssignedSpot& a = assoc.assigned[k];
        // ML's outliers leave the solution: they go out unlabelled. (ml_obs follows assigned
        // one for one: every assigned spot indexes its camera's detections.)
        if (ml_sol && k < ml_sol->outlier.size() && ml_sol->outlier[k]) continue;
        if (a.camera >= 0 && a.camera < n && a.index >= 0 &&
            a.index < static_cast<int>(out->cameras[a.camera].labels.size()))
          out->cameras[a.camera].labels[a.index] = a.label;
      }
    out->solved_ns = realtime_ns();
    outq.publish();
    output_waker.wake();
  }

  // --- outputs and health ---

  void output_loop() {
    raise_stage_thread();
    const auto period_ns = static_cast<int64_t>(opt.health_period_s * 1e9);
    int64_t next_health = realtime_ns() + period_ns;
    for (;;) {
      const uint32_t ticket = output_waker.ticket();
      bool did = false;
      while (PoseOutput* p = outq.front()) {
        sink->on_pose(*p);
        const int64_t now = realtime_ns();
        if (latencies.size() < latencies.capacity())
          latencies.push_back(static_cast<float>((now - p->host_received_ns) * 1e-6));
        {
          std::lock_guard<std::mutex> lock(stats_mutex);
          ++counts.poses;
          if (p->status == PoseStatus::kOk)
            ++counts.ok;
          else if (p->status == PoseStatus::kDegraded)
            ++counts.degraded;
          else
            ++counts.invalid;
        }
        outq.release();
        did = true;
      }
      const int64_t now = realtime_ns();
      if (urgent_health.exchange(false, std::memory_order_acq_rel) || now >= next_health) {
        emit_health(false);
        next_health = now + period_ns;
      }
      if (did) continue;
      if (stop_output.load(std::memory_order_acquire) && !outq.front()) {
        emit_health(true);
        return;
      }
      output_waker.wait(ticket, std::max<int64_t>(next_health - realtime_ns(), 0));
    }
  }

  void fill_health(HealthSnapshot* h) {
    h->t_ns = realtime_ns();
    if (source) source->health(&h->cameras);
    if (source_stopped.load(std::memory_order_acquire))
      for (size_t c = 0; c < h->cameras.size() && c < connected_at_stop.size(); ++c)
        h->cameras[c].connected = connected_at_stop[c];
    h->stages.clear();
    for (size_t c = 0; c < cams.size(); ++c) {
      const Camera& cam = *cams[c];
      const std::string& id = rig.cameras[c].id;
      h->stages.push_back({"detect:" + id, static_cast<int>(cam.in.size()),
                           cam.queue_drops.load(std::memory_order_relaxed)});
      if (c < h->cameras.size())
        h->cameras[c].queue_drops = cam.queue_drops.load(std::memory_order_relaxed);
    }
    int64_t detect_drops = 0;
    int queued = 0;
    for (const auto& cam : cams) {
      detect_drops += cam->detect_drops.load(std::memory_order_relaxed) +
                      cam->late_drops.load(std::memory_order_relaxed);
      queued += static_cast<int>(cam->out.size());
    }
    h->stages.push_back({"solve", queued, detect_drops});
    h->stages.push_back(
        {"output", static_cast<int>(outq.size()), output_drops.load(std::memory_order_relaxed)});
    if (recorder) recorder->health(&h->recording);
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      h->poses = counts.poses;
      h->ok = counts.ok;
      h->degraded = counts.degraded;
      h->invalid = counts.invalid;
    }
    h->instants_without_frames = instants_without_frames.load(std::memory_order_relaxed);
    scratch.assign(latencies.begin(), latencies.end());
    h->latency_p50_ms = percentile(scratch, 0.5);
    h->latency_p99_ms = percentile(scratch, 0.99);
    h->latency_max_ms = scratch.empty() ? 0.0 : *std::max_element(scratch.begin(), scratch.end());
    const double cpu = process_cpu_s(), wall = h->t_ns * 1e-9;
    h->cpu_percent =
        last_wall > 0 ? 100.0 * (cpu - last_cpu) / std::max(wall - last_wall, 1e-9) : 0;
    h->state = HealthState::kOk;
    h->message.clear();
    if (source_realtime) {
      std::string waiting;
      for (size_t c = 0; c < cams.size(); ++c)
        if (cams[c]->first_timestamp_ns.load(std::memory_order_acquire) == INT64_MIN)
          waiting += (waiting.empty() ? "" : ", ") + rig.cameras[c].id;
      if (!waiting.empty()) {
        h->state = HealthState::kStarting;
        h->message = "starting: no pose until every camera streams; not streaming yet: " + waiting;
      }
    }
    if (h->recording.failed) {
      h->state = HealthState::kDegraded;
      h->message = "recording stopped: " + h->recording.message;
    }
    for (const CameraHealth& c : h->cameras)
      if (!c.connected) {
        if (h->state != HealthState::kStarting) h->state = HealthState::kDegraded;
        h->message += (h->message.empty() ? "" : "; ") + ("camera " + c.id + " lost");
      }
    const int64_t bad = (h->degraded + h->invalid) - (last_counts.degraded + last_counts.invalid);
    if (bad > 0 && h->state == HealthState::kOk) {
      h->state = HealthState::kDegraded;
      h->message = std::to_string(bad) + " poses not OK since the last report";
    }
  }

  void emit_health(bool final) {
    fill_health(&health_out);
    health_out.final = final;
    // Consumers that see only health_t (no flag for it) read the last report from its text.
    if (final)
      health_out.message +=
          (health_out.message.empty() ? "" : "; ") + std::string("final report: stopping");
    sink->on_health(health_out);
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      last_health = health_out;
      last_counts = counts;
    }
    last_cpu = process_cpu_s();
    last_wall = health_out.t_ns * 1e-9;
    latencies.clear();  // percentiles per reporting period
  }

  // --- life cycle ---

  void start(FrameSource* s) {
    source = s;
    source_realtime = s->realtime();
    pairer = Pairer(pairer_options(rig, opt, source_realtime));  // before the threads read it
    // Before the threads: the output thread's health reads them.
    last_cpu = process_cpu_s();
    last_wall = realtime_ns() * 1e-9;
    for (size_t c = 0; c < cams.size(); ++c)
      cams[c]->thread = std::thread([this, c] { detection_loop(static_cast<int>(c)); });
    solve_thread = std::thread([this] { solve_loop(); });
    output_thread = std::thread([this] { output_loop(); });
    // Every stage thread at its priority before the first frame comes.
    while (threads_ready.load(std::memory_order_acquire) < static_cast<int>(cams.size()) + 2)
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    started = true;
    source->start(this);
  }

  void stop() {
    if (!started || stopped) return;
    stopped = true;
    // The stop's instant boundary, chosen by the solve stage while the cameras still run (see
    // solve_loop); from then on the source's frames are let go at once. Bounded, in case the
    // solve stage waits on a full output ring of a replay that is not read.
    stop_requested.store(true, std::memory_order_release);
    solve_waker.wake();
    for (int i = 0; i < 2000 && stop_boundary_ns.load(std::memory_order_acquire) == INT64_MAX; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (source) {
      // The cameras as they were until the stop: stopping the source disconnects them, which
      // the final report must not call a loss.
      std::vector<CameraHealth> at_stop;
      source->health(&at_stop);
      for (const CameraHealth& c : at_stop) connected_at_stop.push_back(c.connected);
      source_stopped.store(true, std::memory_order_release);
      source->stop();
    }
    // Drain stage by stage: each stage finishes what is queued for it, then stops.
    stop_detection.store(true, std::memory_order_release);
    for (auto& cam : cams) {
      cam->waker.wake();
      if (cam->thread.joinable()) cam->thread.join();
    }
    stop_solve.store(true, std::memory_order_release);
    solve_waker.wake();
    if (solve_thread.joinable()) solve_thread.join();
    stop_output.store(true, std::memory_order_release);
    output_waker.wake();
    if (output_thread.joinable()) output_thread.join();
  }

  bool drained() const {
    if (!source || !source->finished()) return false;
    for (const auto& cam : cams)
      if (cam->in.size() > 0 || cam->out.size() > 0 ||
          cam->detecting_ns.load(std::memory_order_acquire) != kIdle)
        return false;
    return outq.size() == 0;
  }

  const Rig rig;
  const PipelineOptions opt;
  PoseSink* sink;
  FrameRecorder* recorder = nullptr;
  FrameSource* source = nullptr;
  bool source_realtime = true;
  std::vector<bool> connected_at_stop;  // written by stop() before source_stopped
  std::atomic<bool> source_stopped{false};
  std::vector<std::unique_ptr<Camera>> cams;
  Associator associator;
  // solver.method ml: the verified assignment's PM pose refined by ML from the centroids.
  bool use_ml = false;
  MlSolver ml;
  std::vector<Observation> ml_obs;  // sized at start-up: one per beam end
  MotionPredictor motion;
  SpscRing<PoseOutput> outq;
  Pairer pairer;  // the solve thread's; its const checks are read by every thread
  std::thread solve_thread, output_thread;
  std::string priority_text;  // what the stage threads got (stats_mutex)
  std::atomic<int> threads_ready{0};
  int64_t previous_solved_ns = -1;  // solve thread
  std::atomic<int64_t> instants_without_frames{0};
  Waker solve_waker, output_waker;
  std::atomic<bool> stop_detection{false}, stop_solve{false}, stop_output{false};
  std::atomic<bool> urgent_health{false};
  std::atomic<bool> stop_requested{false};
  // The first instant the pipeline leaves out at a stop (INT64_MAX: none yet); set by the solve
  // stage, read by the source's threads.
  std::atomic<int64_t> stop_boundary_ns{INT64_MAX};
  std::atomic<int64_t> output_drops{0};
  std::atomic<int64_t> replay_waiting_ns{INT64_MIN};  // the instant a replay's pairing waits at
  bool started = false, stopped = false;
  // Solve thread state.
  std::vector<ImageView> views;
  std::vector<char> take;
  std::vector<DetectionResult> results;
  std::vector<FrameInfo> infos_;
  std::vector<char> full_;
  std::vector<Pairer::Camera> pair_view;
  AssociationResult assoc;
  std::vector<PredictedPixel> predicted;
  int64_t first_trigger = -1;
  int lost_streak = 0;
  // Output thread state.
  std::vector<float> latencies, scratch;
  HealthSnapshot health_out;
  double last_cpu = 0, last_wall = 0;
  struct Counts {
    int64_t poses = 0, ok = 0, degraded = 0, invalid = 0;
  } counts, last_counts;
  mutable std::mutex stats_mutex;  // counts and last_health, read by health() from any thread
  HealthSnapshot last_health;
};

Pipeline::Pipeline(const Rig& rig, const DetectorOptions& detector, const SolverOptions& solver,
                   const AssociationOptions& association, const PipelineOptions& options,
                   PoseSink* sink) {
  impl_ = std::make_unique<Impl>(rig, detector, solver, association, options, sink);
}
Pipeline::~Pipeline() {
  stop();
}
void Pipeline::set_recorder(FrameRecorder* recorder) {
  impl_->recorder = recorder;
}
void Pipeline::start(FrameSource* source) {
  impl_->start(source);
}
void Pipeline::stop() {
  if (impl_) impl_->stop();
}
bool Pipeline::drained() const {
  return impl_->drained();
}
HealthSnapshot Pipeline::health() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->last_health;
}

std::string Pipeline::thread_priority() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->priority_text;
}

}  // namespace planepose
