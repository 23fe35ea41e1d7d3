// The pipeline's wiring (stages.hpp describes the stages and their rings): the options, the
// source's callbacks, the stage threads and their life cycle, and the health report's parts.
#include <linux/futex.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "planepose/pipeline.hpp"
#include "stages.hpp"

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
    case PoseReason::kClockInDoubt:
      return "clock-in-doubt";
  }
  return "?";
}

const char* to_string(FrameTime t) {
  switch (t) {
    case FrameTime::kUnknown:
      return "unknown";
    case FrameTime::kLatch:
      return "latch";
    case FrameTime::kHost:
      return "host";
    case FrameTime::kSimulated:
      return "simulated";
    case FrameTime::kPtp:
      return "ptp";
  }
  return "?";
}

const char* to_string(ClockState s) {
  switch (s) {
    case ClockState::kHost:
      return "host";
    case ClockState::kUnsynced:
      return "unsynced";
    case ClockState::kSynced:
      return "synced";
    case ClockState::kInDoubt:
      return "in doubt";
    case ClockState::kExact:
      return "exact";
    case ClockState::kRecorded:
      return "recorded";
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
                 "than half the frame period of the fastest camera"),
       option<O>("max_time_uncertainty_us", &O::max_time_uncertainty_us, at_least(0.0),
                 "an instant whose time is less certain than this (1-sigma, microseconds; its "
                 "cameras' clock mappings) gives a DEGRADED pose, reason CLOCK_IN_DOUBT; 0: no "
                 "limit")}};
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
  if (std::string e = rates.check(); !e.empty()) return e;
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

namespace stages {

void Waker::wake() {
  word_.fetch_add(1, std::memory_order_acq_rel);
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word_), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr,
          0);
}

void Waker::wait(uint32_t ticket, int64_t timeout_ns) {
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

}  // namespace stages

using stages::CameraChannel;
using stages::DetectedFrame;
using stages::DetectStage;
using stages::kIdle;
using stages::OutputStage;
using stages::SolveStage;

// The wiring: the rings, the stages, their threads and the run state they share; the source's
// callbacks (FrameSink) and the health report's parts that belong to no single stage.
struct Pipeline::Impl final : FrameSink, OutputStage::HealthParts {
  Impl(const Rig& r, const DetectorOptions& d, const SolverOptions& s, const AssociationOptions& a,
       const PipelineOptions& o, PoseSink* k)
      : rig(r),
        opt(checked(o)),
        sink(checked_sink(k)),
        poses(static_cast<size_t>(o.queue_capacity)) {
    std::vector<CameraChannel*> links;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      channels.push_back(std::make_unique<CameraChannel>(static_cast<size_t>(o.queue_capacity)));
      links.push_back(channels.back().get());
    }
    solve = std::make_unique<SolveStage>(rig, s, a, opt, links, poses);
    for (auto& ch : channels)
      detects.push_back(std::make_unique<DetectStage>(*ch, d, opt.tracking,
                                                      solve->association_options().gate_px));
    output = std::make_unique<OutputStage>(opt, sink, poses);
  }

  static const PipelineOptions& checked(const PipelineOptions& o) {
    if (const std::string e = o.check(); !e.empty()) throw std::invalid_argument(e);
    return o;
  }
  static PoseSink* checked_sink(PoseSink* k) {
    if (!k) throw std::invalid_argument("pipeline: no pose sink");
    return k;
  }

  // --- FrameSink, on the source's threads ---

  bool on_frame(FrameHandle&& frame) override {
    const int c = frame.info().camera;
    if (c < 0 || c >= static_cast<int>(channels.size())) return false;
    CameraChannel& ch = *channels[c];
    if (after_stop(frame.info().timestamp_ns)) {
      FrameHandle discarded = std::move(frame);  // after the stop's instant: not part of the run
      return true;
    }
    note_first_frame(ch, frame.info());
    FrameHandle* slot = ch.frames.claim();
    if (!slot) {
      ch.queue_drops.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    *slot = std::move(frame);
    ch.frames.publish();
    ch.frames_waker.wake();
    return true;
  }

  bool on_spots(const FrameInfo& info, const std::vector<Spot>& spots, bool full_frame) override {
    const int c = info.camera;
    if (c < 0 || c >= static_cast<int>(channels.size())) return false;
    CameraChannel& ch = *channels[c];
    if (after_stop(info.timestamp_ns)) return true;
    note_first_frame(ch, info);
    DetectedFrame* d = ch.detected.claim();  // the source stands in for the detect stage
    if (!d) return false;
    d->info = info;
    d->detections.clear();
    d->detections.spots.assign(spots.begin(), spots.end());
    d->full_frame = full_frame;
    ch.detected.publish();
    run.solve_waker.wake();
    return true;
  }

  // A camera streams from its first frame on whose time is known well enough (within half of
  // max_time_uncertainty_us): a live start publishes no pose before every camera's clock
  // mapping has settled (a fresh mapping knows the camera's rate only roughly), rather than
  // DEGRADED ones. On the source's thread of the camera (one producer).
  void note_first_frame(CameraChannel& ch, const FrameInfo& info) const {
    if (ch.first_timestamp_ns.load(std::memory_order_relaxed) != INT64_MIN) return;
    // Within half the limit: until its rate is measured a mapping's uncertainty still grows
    // between latches (by the rate prior times the gap), which the other half leaves room for.
    if (opt.max_time_uncertainty_us > 0 &&
        info.time_sigma_ns > 0.5 * opt.max_time_uncertainty_us * 1e3) {
      ch.clock_settling.store(true, std::memory_order_relaxed);
      return;
    }
    ch.first_timestamp_ns.store(info.timestamp_ns, std::memory_order_release);
  }

  // A frame of the stop's instant or later (stop() below): the pipeline no longer takes it.
  bool after_stop(int64_t timestamp_ns) const {
    return solve->pairer().not_before(timestamp_ns,
                                      run.stop_boundary_ns.load(std::memory_order_acquire));
  }

  void on_camera_event(int camera, CameraEvent event) override {
    if (camera < 0 || camera >= static_cast<int>(channels.size())) return;
    channels[camera]->lost.store(event == CameraEvent::kLost, std::memory_order_release);
    // Health at once (DEGRADED on a loss), and no waiting for the lost camera's frames.
    run.urgent_health.store(true, std::memory_order_release);
    run.output_waker.wake();
    run.solve_waker.wake();
  }

  // --- health: the parts that are no single stage's (on the output thread) ---

  void fill_health(HealthSnapshot* h) override {
    if (run.source) run.source->health(&h->cameras);
    if (source_stopped.load(std::memory_order_acquire))
      for (size_t c = 0; c < h->cameras.size() && c < connected_at_stop.size(); ++c)
        h->cameras[c].connected = connected_at_stop[c];
    h->stages.clear();
    for (size_t c = 0; c < channels.size(); ++c) {
      const CameraChannel& ch = *channels[c];
      const std::string& id = rig.cameras[c].id;
      h->stages.push_back({"detect:" + id, static_cast<int>(ch.frames.size()),
                           ch.queue_drops.load(std::memory_order_relaxed)});
      if (c < h->cameras.size())
        h->cameras[c].queue_drops = ch.queue_drops.load(std::memory_order_relaxed);
    }
    int64_t detect_drops = 0;
    int queued = 0;
    for (const auto& ch : channels) {
      detect_drops += ch->detect_drops.load(std::memory_order_relaxed) +
                      ch->late_drops.load(std::memory_order_relaxed);
      queued += static_cast<int>(ch->detected.size());
    }
    h->stages.push_back({"solve", queued, detect_drops});
    h->stages.push_back({"output", static_cast<int>(poses.size()),
                         run.output_drops.load(std::memory_order_relaxed)});
    if (run.recorder) run.recorder->health(&h->recording);
    h->instants_without_frames = run.instants_without_frames.load(std::memory_order_relaxed);
    h->state = HealthState::kOk;
    h->message.clear();
    if (run.realtime) {
      std::string waiting;
      for (size_t c = 0; c < channels.size(); ++c)
        if (channels[c]->first_timestamp_ns.load(std::memory_order_acquire) == INT64_MIN)
          waiting += (waiting.empty() ? "" : ", ") + rig.cameras[c].id +
                     (channels[c]->clock_settling.load(std::memory_order_relaxed)
                          ? " (streaming, its clock mapping not yet within "
                            "pairing.max_time_uncertainty_us)"
                          : "");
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
    // A camera whose time is not to be trusted (its frames are left out, or its latches dispute
    // the mapping), or no longer good enough for the poses' limit.
    const double limit_us = opt.max_time_uncertainty_us;
    for (const CameraHealth& c : h->cameras) {
      std::string why;
      if (!c.connected) continue;
      if (c.clock == ClockState::kUnsynced)
        why = "no mapping of its clock (its frames are left out)";
      else if (c.clock == ClockState::kInDoubt)
        why = "its clock's newest latches dispute the mapping (a jump?)";
      else if (c.clock == ClockState::kSynced && limit_us > 0 && c.clock_uncertainty_us > limit_us)
        why = "its clock mapping's uncertainty exceeds pairing.max_time_uncertainty_us";
      if (why.empty()) continue;
      if (h->state != HealthState::kStarting) h->state = HealthState::kDegraded;
      char figure[64];
      std::snprintf(figure, sizeof figure, " (+-%.0f us)", c.clock_uncertainty_us);
      h->message += (h->message.empty() ? "" : "; ") + ("camera " + c.id + ": " + why) +
                    (c.clock == ClockState::kUnsynced ? "" : figure);
    }
  }

  // --- life cycle ---

  // A live source's stage threads, at their start (PipelineOptions::thread_priority).
  void raise_stage_thread() {
    if (run.realtime && opt.thread_priority > 0) {
      bool raised = false;
      std::string text = raise_thread_priority(opt.thread_priority, &raised);
      std::lock_guard<std::mutex> lock(priority_mutex);
      if (priority_text.empty() || !raised) priority_text = std::move(text);  // the worst one
    }
    threads_ready.fetch_add(1, std::memory_order_release);
  }

  void start(FrameSource* s) {
    run.source = s;
    run.realtime = s->realtime();
    solve->reset(run.realtime);  // before the threads read it
    output->reset();             // before the threads: the output thread's health reads it
    for (size_t c = 0; c < detects.size(); ++c)
      detect_threads.emplace_back([this, c] {
        raise_stage_thread();
        detects[c]->run(run, solve->pairer());
      });
    solve_thread = std::thread([this] {
      raise_stage_thread();
      solve->run(run);
    });
    output_thread = std::thread([this] {
      raise_stage_thread();
      output->run(run, *this);
    });
    // Every stage thread at its priority before the first frame comes.
    while (threads_ready.load(std::memory_order_acquire) < static_cast<int>(detects.size()) + 2)
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    started = true;
    run.source->start(this);
  }

  void stop() {
    if (!started || stopped) return;
    stopped = true;
    // The stop's instant boundary, chosen by the solve stage while the cameras still run (see
    // SolveStage::run); from then on the source's frames are let go at once. Bounded, in case
    // the solve stage waits on a full output ring of a replay that is not read.
    run.stop_requested.store(true, std::memory_order_release);
    run.solve_waker.wake();
    for (int i = 0; i < 2000 && run.stop_boundary_ns.load(std::memory_order_acquire) == INT64_MAX;
         ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (run.source) {
      // The cameras as they were until the stop: stopping the source disconnects them, which
      // the final report must not call a loss.
      std::vector<CameraHealth> at_stop;
      run.source->health(&at_stop);
      for (const CameraHealth& c : at_stop) connected_at_stop.push_back(c.connected);
      source_stopped.store(true, std::memory_order_release);
      run.source->stop();
    }
    // Drain stage by stage: each stage finishes what is queued for it, then stops.
    run.stop_detection.store(true, std::memory_order_release);
    for (size_t c = 0; c < detect_threads.size(); ++c) {
      channels[c]->frames_waker.wake();
      if (detect_threads[c].joinable()) detect_threads[c].join();
    }
    run.stop_solve.store(true, std::memory_order_release);
    run.solve_waker.wake();
    if (solve_thread.joinable()) solve_thread.join();
    run.stop_output.store(true, std::memory_order_release);
    run.output_waker.wake();
    if (output_thread.joinable()) output_thread.join();
  }

  bool drained() const {
    if (!run.source || !run.source->finished()) return false;
    for (const auto& ch : channels)
      if (ch->frames.size() > 0 || ch->detected.size() > 0 ||
          ch->detecting_ns.load(std::memory_order_acquire) != kIdle)
        return false;
    return poses.size() == 0;
  }

  const Rig rig;
  const PipelineOptions opt;
  PoseSink* sink;
  // The rings: a channel per camera (source -> detect -> solve) and the poses (solve -> output).
  std::vector<std::unique_ptr<CameraChannel>> channels;
  SpscRing<PoseOutput> poses;
  std::vector<std::unique_ptr<DetectStage>> detects;
  std::unique_ptr<SolveStage> solve;
  std::unique_ptr<OutputStage> output;
  stages::RunState run;
  std::vector<std::thread> detect_threads;
  std::thread solve_thread, output_thread;
  std::vector<bool> connected_at_stop;  // written by stop() before source_stopped
  std::atomic<bool> source_stopped{false};
  std::atomic<int> threads_ready{0};
  bool started = false, stopped = false;
  mutable std::mutex priority_mutex;
  std::string priority_text;  // what the stage threads got (priority_mutex)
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
  impl_->run.recorder = recorder;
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
  return impl_->output->last_health();
}

std::string Pipeline::thread_priority() const {
  std::lock_guard<std::mutex> lock(impl_->priority_mutex);
  return impl_->priority_text;
}

}  // namespace planepose
