// The detect stage of one camera (stages.hpp).
#include <chrono>
#include <span>
#include <thread>

#include "stages.hpp"

namespace planepose::stages {

void DetectStage::run(RunState& run, const Pairer& pairer) {
  for (;;) {
    const uint32_t ticket = ch_.frames_waker.ticket();
    FrameHandle* f = ch_.frames.front();
    if (!f) {
      if (run.stop_detection.load(std::memory_order_acquire)) return;
      ch_.frames_waker.wait(ticket, -1);
      continue;
    }
    ch_.detecting_ns.store(f->info().timestamp_ns, std::memory_order_release);
    FrameHandle frame = std::move(*f);
    ch_.frames.release();
    const int64_t recorded_windows = frame.info().replay_windows_instant_ns;
    const bool recorded = frame.info().replay_instant_cameras >= 0 && !run.realtime;
    if (recorded && frame.info().replay_instant_cameras == 0) {
      // The live run had solved this frame's instant without it: dropped alike.
      ch_.late_drops.fetch_add(1, std::memory_order_relaxed);
      frame.release();
      ch_.detecting_ns.store(kIdle, std::memory_order_release);
      run.solve_waker.wake();
      continue;
    }
    DetectedFrame* d = ch_.detected.claim();
    // A replay is never dropped for speed: it waits for the solve stage.
    while (!d && !run.realtime && !run.stop_detection.load(std::memory_order_acquire)) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      d = ch_.detected.claim();
    }
    if (!d) {
      ch_.detect_drops.fetch_add(1, std::memory_order_relaxed);
      ch_.detecting_ns.store(kIdle, std::memory_order_release);
      continue;  // the frame goes back to its source here
    }
    d->info = frame.info();
    ch_.prediction.update();
    if (run.realtime &&
        pairer.solved(frame.info().timestamp_ns, ch_.prediction.front().solved_ns)) {
      // Its instant has been solved without it: the solve stage drops it as late whatever it
      // holds, so it is not detected. A camera that fell behind (a hiccup, a busy core) thus
      // catches up within a ring's length instead of spending full-frame detections, which
      // it gets with no windows for its instant, on frames that can no longer count.
      d->detections.clear();
      d->full_frame = false;
      if (run.recorder) run.recorder->on_frame(frame, -1);
      frame.release();
      ch_.detected.publish();
      ch_.detecting_ns.store(kIdle, std::memory_order_release);
      run.solve_waker.wake();
      continue;
    }
    bool try_windows = false;
    if (recorded) {
      // The windows the live run tried; they come with the solve of the instant before.
      if (recorded_windows >= 0) try_windows = await_prediction(run, pairer, recorded_windows);
    } else if (run.realtime) {
      const Prediction& p = ch_.prediction.front();
      try_windows = pairer.same_instant(p.instant_ns, frame.info().timestamp_ns);
    }  // else a replay without a record: the full frame, whatever the solve stage's pace
    const Prediction& p = ch_.prediction.front();
    bool full = true;
    if (tracking_ && p.count > 0 && try_windows) {
      detector_.detect_windows(frame.image(), std::span(p.windows.data(), p.count), &d->detections);
      // Every predicted spot found near its window's centre: tracking holds; else the
      // full frame decides (a spot gone, or the prediction off).
      full = false;
      for (int w = 0; w < p.count && !full; ++w) {
        bool found = false;
        for (const Spot& s : d->detections.spots)
          if ((s.pixel - p.windows[w].center).squaredNorm() <= gate2_) {
            found = true;
            break;
          }
        full = !found;
      }
    }
    if (full) detector_.detect(frame.image(), &d->detections);
    d->full_frame = full;
    if (run.recorder)
      run.recorder->on_frame(frame, tracking_ && p.count > 0 && try_windows ? p.instant_ns : -1);
    (full ? ch_.full_frames : ch_.tracked_frames).fetch_add(1, std::memory_order_relaxed);
    frame.release();  // the buffer goes back to the camera as soon as its spots are out
    ch_.detected.publish();
    ch_.detecting_ns.store(kIdle, std::memory_order_release);
    run.solve_waker.wake();
  }
}

// A replay's wait for the prediction of `instant_ns` (published by the solve of the instant
// before); false when it does not come (a recording with a gap), which makes a full frame.
bool DetectStage::await_prediction(const RunState& run, const Pairer& pairer, int64_t instant_ns) {
  for (int i = 0; i < 20000 && !run.stop_detection.load(std::memory_order_acquire); ++i) {
    // The solve stage waiting at this instant or later has solved every instant before it:
    // a prediction for this one that is not there now never comes.
    const bool passed =
        pairer.not_before(run.replay_waiting_ns.load(std::memory_order_acquire), instant_ns);
    ch_.prediction.update();
    if (ch_.prediction.front().instant_ns == instant_ns) return true;
    if (ch_.prediction.front().instant_ns > instant_ns || passed) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  return false;
}

}  // namespace planepose::stages
