// The solve stage's pairing policy (pairer.hpp), step by step in the order the solve thread
// applies it: the stop boundary, the stop, the live start, late frames, partners, waits.
#include "planepose/pairer.hpp"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace planepose {

const char* to_string(PairAction a) {
  switch (a) {
    case PairAction::kIdle:
      return "idle";
    case PairAction::kWait:
      return "wait";
    case PairAction::kSolve:
      return "solve";
    case PairAction::kDropAfterStop:
      return "drop-after-stop";
    case PairAction::kDropBeforeStart:
      return "drop-before-start";
    case PairAction::kDropLate:
      return "drop-late";
  }
  return "?";
}

Pairer::Pairer(const Options& options) : opt_(options) {
  if (opt_.cameras < 0 || opt_.cameras > kMaxCameras)
    throw std::invalid_argument("pipeline: the rig has " + std::to_string(opt_.cameras) +
                                " cameras; the pairing takes at most " +
                                std::to_string(kMaxCameras) +
                                " (a recording's instant_cameras is a 31-bit camera mask)");
}

bool Pairer::same_instant(int64_t a_ns, int64_t b_ns) const {
  return std::llabs(a_ns - b_ns) <= opt_.tolerance_ns;
}

bool Pairer::solved(int64_t timestamp_ns, int64_t solved_ns) const {
  return timestamp_ns <= solved_ns + opt_.tolerance_ns;
}

bool Pairer::not_before(int64_t timestamp_ns, int64_t instant_ns) const {
  return timestamp_ns >= instant_ns - opt_.tolerance_ns;
}

template <class Drop>
uint32_t Pairer::heads(const View& v, const Drop& drop) const {
  uint32_t mask = 0;
  for (int c = 0; c < opt_.cameras; ++c)
    if (const Camera& k = v.cameras[c]; k.has_head && drop(k.head_ns)) mask |= 1u << c;
  return mask;
}

PairDecision Pairer::decide(const View& v) {
  const int n = opt_.cameras;
  PairDecision d;
  // The oldest frame at the head of any camera's ring sets the instant.
  int64_t t_min = INT64_MAX, host_min = 0;
  int32_t recorded = -1;  // the live run's pairing of this instant (a replay)
  for (int c = 0; c < n; ++c)
    if (const Camera& k = v.cameras[c]; k.has_head && k.head_ns < t_min) {
      t_min = k.head_ns;
      host_min = k.head_host_ns;
      recorded = opt_.realtime ? -1 : k.head_recorded;
    }
  // A stop is asked for: the instant at the head, and every later one, is left out whole, so
  // that no pose is published incomplete because the cameras stop; what came before has been
  // solved while the cameras were still running.
  if (v.stop_requested && stop_boundary_ns_ == INT64_MAX)
    stop_boundary_ns_ = t_min != INT64_MAX     ? t_min
                        : last_solved_ns_ >= 0 ? last_solved_ns_ + 2 * opt_.tolerance_ns + 1
                                               : INT64_MIN + opt_.tolerance_ns;
  if (t_min == INT64_MAX) return d;  // kIdle
  d.instant_ns = t_min;
  if (not_before(t_min, stop_boundary_ns_)) {
    d.action = PairAction::kDropAfterStop;
    d.cameras = heads(v, [&](int64_t t) { return not_before(t, stop_boundary_ns_); });
    return d;
  }
  if (opt_.realtime) {
    // A live start: cameras start one after another, and one can start streaming an instant
    // later than another. The first instant published is the one at which the last camera
    // started streaming; those before it are left out, not published without a camera that had
    // not started yet.
    if (start_ns_ == INT64_MIN) {
      int64_t latest_first = INT64_MIN;
      bool all = true;
      for (int c = 0; c < n && all; ++c) {
        all = v.cameras[c].first_ns != INT64_MIN;
        latest_first = std::max(latest_first, v.cameras[c].first_ns);
      }
      if (all) start_ns_ = latest_first;
    }
    // A camera that does not stream yet may still send a frame for this instant: waited for as
    // a partner is, then the instant counts as before its start.
    if (start_ns_ == INT64_MIN && !v.draining)
      if (const int64_t left = host_min + opt_.max_wait_ns - v.now_ns; left > 0) {
        d.action = PairAction::kWait;
        d.wait_ns = left;
        return d;
      }
    if (start_ns_ == INT64_MIN || t_min < start_ns_ - opt_.tolerance_ns) {
      d.action = PairAction::kDropBeforeStart;
      d.cameras = heads(v, [&](int64_t t) { return t <= t_min + opt_.tolerance_ns; });
      return d;
    }
  }
  // A frame of an instant already solved without it came too late: it is dropped (and
  // counted), never solved as an instant of its own.
  if (last_solved_ns_ >= 0 && solved(t_min, last_solved_ns_)) {
    d.action = PairAction::kDropLate;
    d.cameras = heads(v, [&](int64_t t) { return solved(t, last_solved_ns_); });
    return d;
  }
  // Partners within the tolerance; a camera whose head is newer has no frame for this instant;
  // one with nothing queued may still deliver until the deadline, unless lost (or, in a replay,
  // the live run solved the instant without it).
  uint32_t take = 0;
  bool waiting = false;
  for (int c = 0; c < n; ++c) {
    const Camera& k = v.cameras[c];
    if (k.has_head && same_instant(k.head_ns, t_min)) {
      take |= 1u << c;
      continue;
    }
    if (!k.has_head && !k.lost && !v.draining && (recorded < 0 || (recorded >> c & 1)))
      waiting = true;
  }
  const bool complete = take == (1u << n) - 1;
  if (!opt_.realtime && !complete) {
    // A replay solves its instants in order. A camera with nothing at its head may still hold,
    // in its detection stage, a frame that the source delivered before the head frames: one of
    // an earlier instant, which would come too late once this one is solved (the live run had
    // solved that instant; the replay would lose its pose).
    bool earlier = false;
    for (int c = 0; c < n && !earlier; ++c) {
      const Camera& k = v.cameras[c];
      if (k.has_head) continue;
      if (k.detecting_ns != kIdle)
        earlier = k.detecting_ns < t_min - opt_.tolerance_ns;  // those queued behind are newer
      else
        earlier = k.queued || k.head_after;
    }
    if (earlier) {
      d.action = PairAction::kWait;
      d.wait_ns = 1'000'000;
      return d;
    }
  }
  if (!complete && waiting) {
    if (!opt_.realtime) {
      // A replay: its partner frames come unless the source has finished (or has delivered
      // every frame of this instant) and nothing is still on its way through a detection stage.
      bool pending = !v.source_finished && v.delivered_before_ns <= t_min + opt_.tolerance_ns;
      for (int c = 0; c < n && !pending; ++c) {
        const Camera& k = v.cameras[c];
        pending = !k.has_head && (k.queued || k.detecting_ns != kIdle || k.head_after);
      }
      if (pending) {
        d.action = PairAction::kWait;
        d.wait_ns = 1'000'000;
        d.replay_waiting_ns = t_min;
        return d;
      }
    } else if (const int64_t left = host_min + opt_.max_wait_ns - v.now_ns; left > 0) {
      d.action = PairAction::kWait;
      d.wait_ns = left;
      return d;
    }
  }
  d.action = PairAction::kSolve;
  d.cameras = take;
  last_solved_ns_ = t_min;
  return d;
}

}  // namespace planepose
