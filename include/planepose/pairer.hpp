// The pairing policy of the pipeline's solve stage, as a pure decision: which frames form one
// instant, when to wait for a partner, when to solve without a camera, and which head frames to
// let go (after the stop, before the start, late). It holds no threads, rings or I/O and reads
// no clock: the solve thread fills a Pairer::View of its rings and cameras, asks decide(), and
// does what the decision says. Tested without threads (tests/pipeline/test_pairer.cpp).
#pragma once

#include <cstdint>
#include <span>

namespace planepose {

enum class PairAction : int8_t {
  kIdle,             // nothing queued: sleep until woken (the stage ends if draining)
  kWait,             // a partner may still come: sleep at most wait_ns (< 0: until woken)
  kSolve,            // solve instant_ns with the heads of `cameras` (the others are missing)
  kDropAfterStop,    // let go of the heads of `cameras`: the stop's instant or later
  kDropBeforeStart,  // let go of the heads of `cameras`: before every camera streamed
  kDropLate,         // let go of the heads of `cameras`: their instant was solved without them
};
const char* to_string(PairAction a);

struct PairDecision {
  PairAction action = PairAction::kIdle;
  int64_t instant_ns = 0;  // the oldest head's timestamp (not kIdle)
  uint32_t cameras = 0;    // bit c = camera c: the heads to solve or to drop
  int64_t wait_ns = -1;    // kWait: the longest sleep (< 0: until woken)
  // A replay that waits for a partner of instant_ns (the detection threads' await_prediction
  // reads it); INT64_MIN: no such wait.
  int64_t replay_waiting_ns = INT64_MIN;
};

class Pairer {
 public:
  // The camera masks are 32-bit and a recording's int32 instant_cameras keeps -1 for "no record"
  // (frame_t.lcm): bits 0..30.
  static constexpr int kMaxCameras = 31;
  // detecting_ns of a detection stage that holds no frame.
  static constexpr int64_t kIdle = INT64_MAX;

  struct Options {
    int cameras = 0;
    int64_t tolerance_ns = 0;  // frames of one instant differ by at most this
    int64_t max_wait_ns = 0;   // live: a missing partner is waited for this long after host_ns
    bool realtime = true;      // false: a replay, waited for instead of a deadline
  };

  // One camera as the solve thread sees it, read in this order: the head, then (a replay) the
  // source's finished flag before `queued`, `detecting_ns` and `head_after`, so that a frame on
  // its way is seen in one of those places.
  struct Camera {
    bool has_head = false;         // a detected frame at the head of its ring
    int64_t head_ns = 0;           // its timestamp
    int64_t head_host_ns = 0;      // when it was complete on the host
    int32_t head_recorded = -1;    // its replay_instant_cameras (a replay; -1: no record)
    bool lost = false;             // the source reported it lost
    int64_t first_ns = INT64_MIN;  // live: its first frame's timestamp (INT64_MIN: none yet)
    // A replay, read only where has_head is false: frames in its detection input, the
    // timestamp of the frame its detection holds (kIdle: none), a head published after the look.
    bool queued = false;
    int64_t detecting_ns = kIdle;
    bool head_after = false;
  };

  struct View {
    std::span<const Camera> cameras;  // Options::cameras of them
    int64_t now_ns = 0;               // live: CLOCK_REALTIME, the clock of head_host_ns
    bool draining = false;            // stop(): nothing more comes, solve what is queued
    bool stop_requested = false;      // stop(): choose the stop's boundary now
    bool source_finished = false;     // a replay that delivered everything
    // A replay: its source has delivered every frame stamped before this (INT64_MIN: unknown;
    // FrameSource::delivered_before_ns), read with source_finished.
    int64_t delivered_before_ns = INT64_MIN;
  };

  // Throws std::invalid_argument for more than kMaxCameras cameras (start-up).
  explicit Pairer(const Options& options);

  // The next step; its state (start, stop boundary, last instant solved) moves as decided: the
  // caller does what a decision says before it asks again.
  PairDecision decide(const View& view);

  // Frames of one instant (pairing.tolerance_us).
  bool same_instant(int64_t a_ns, int64_t b_ns) const;
  // A frame whose instant is `solved_ns` or earlier: it would be dropped as late. A live
  // detection stage that fell behind skips such frames (Prediction::solved_ns).
  bool solved(int64_t timestamp_ns, int64_t solved_ns) const;
  // A frame of `instant_ns` or later: at the stop's boundary, one no longer taken (the source's
  // threads read the pipeline's copy of stop_boundary_ns()).
  bool not_before(int64_t timestamp_ns, int64_t instant_ns) const;

  // The stop's instant (INT64_MAX: no stop yet), the first instant published live (INT64_MIN:
  // not known yet), the newest instant solved (-1: none).
  int64_t stop_boundary_ns() const { return stop_boundary_ns_; }
  int64_t start_ns() const { return start_ns_; }
  int64_t last_solved_ns() const { return last_solved_ns_; }
  const Options& options() const { return opt_; }

 private:
  // The heads whose timestamps `drop` selects.
  template <class Drop>
  uint32_t heads(const View& v, const Drop& drop) const;

  Options opt_;
  int64_t stop_boundary_ns_ = INT64_MAX;
  int64_t start_ns_ = INT64_MIN;
  int64_t last_solved_ns_ = -1;
};

}  // namespace planepose
