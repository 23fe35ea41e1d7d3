// The solve stage (stages.hpp): pairing, association, verified pose, the next instant's windows.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "stages.hpp"

namespace planepose::stages {

namespace {

// How much a frame's time is to be trusted, least first: exact, PTP, mapped, arrival, not known.
int time_rank(FrameTime t) {
  switch (t) {
    case FrameTime::kSimulated:
      return 0;
    case FrameTime::kPtp:
      return 1;
    case FrameTime::kLatch:
      return 2;
    case FrameTime::kHost:
      return 3;
    case FrameTime::kUnknown:
      return 4;
  }
  return 4;
}

}  // namespace

SolveStage::SolveStage(const Rig& rig, const SolverOptions& solver,
                       const AssociationOptions& association, const PipelineOptions& options,
                       std::vector<CameraChannel*> cameras, SpscRing<PoseOutput>& poses)
    : rig_(rig),
      opt_(options),
      cams_(std::move(cameras)),
      poses_(poses),
      associator_(rig, solver, association),
      use_ml_(solver.method == SolverMethod::kMl),
      ml_(rig, solver),
      motion_(rig.world_from_ground),
      pairer_(pairer_options(rig, options, true)) {
  const size_t n = cams_.size();
  take_.resize(n);
  results_.resize(n);
  infos_.resize(n);
  full_.resize(n);
  pair_view_.resize(n);
  predicted_.reserve(static_cast<size_t>(rig.spots_expected()) * n);
  ml_obs_.reserve(static_cast<size_t>(rig.spots_expected()) * n);
}

// Checks the camera count (start-up): the pairing's camera masks have kMaxCameras bits.
Pairer::Options SolveStage::pairer_options(const Rig& rig, const PipelineOptions& o,
                                           bool realtime) {
  return {static_cast<int>(rig.cameras.size()), static_cast<int64_t>(o.tolerance_us * 1e3),
          static_cast<int64_t>(o.max_wait_periods * static_cast<double>(o.frame_period_ns)),
          realtime};
}

void SolveStage::reset(bool realtime) {
  pairer_ = Pairer(pairer_options(rig_, opt_, realtime));
}

// Grid instants between the last solved instant and this one: none of their frames came.
void SolveStage::count_skipped_instants(RunState& run, int64_t instant_ns) {
  if (previous_solved_ns_ >= 0 && instant_ns > previous_solved_ns_) {
    const int64_t periods = std::llround(static_cast<double>(instant_ns - previous_solved_ns_) /
                                         static_cast<double>(opt_.frame_period_ns));
    if (periods > 1) run.instants_without_frames.fetch_add(periods - 1, std::memory_order_relaxed);
  }
  previous_solved_ns_ = instant_ns;
}

void SolveStage::run(RunState& run) {
  const int n = static_cast<int>(cams_.size());
  for (;;) {
    const uint32_t ticket = run.solve_waker.ticket();
    const bool draining = run.stop_solve.load(std::memory_order_acquire);
    // The rings and cameras as the pairing sees them, in the order pairer.hpp asks for.
    for (int c = 0; c < n; ++c) {
      Pairer::Camera& k = pair_view_[c];
      const DetectedFrame* d = cams_[c]->detected.front();
      k.has_head = d != nullptr;
      if (d) {
        k.head_ns = d->info.timestamp_ns;
        k.head_host_ns = d->info.host_complete_ns;
        k.head_recorded = d->info.replay_instant_cameras;
      }
      k.lost = cams_[c]->lost.load(std::memory_order_acquire);
      k.first_ns = cams_[c]->first_timestamp_ns.load(std::memory_order_acquire);
    }
    Pairer::View view{pair_view_, 0, draining, run.stop_requested.load(std::memory_order_acquire),
                      false};
    if (run.realtime) {
      view.now_ns = realtime_ns();
    } else {
      view.source_finished = run.source->finished();
      view.delivered_before_ns = run.source->delivered_before_ns();
      for (int c = 0; c < n; ++c)
        if (Pairer::Camera& k = pair_view_[c]; !k.has_head) {
          k.queued = cams_[c]->frames.size() > 0;
          k.detecting_ns = cams_[c]->detecting_ns.load(std::memory_order_acquire);
          k.head_after = cams_[c]->detected.front() != nullptr;  // published after the look
        }
    }
    const PairDecision d = pairer_.decide(view);
    if (run.stop_boundary_ns.load(std::memory_order_relaxed) != pairer_.stop_boundary_ns())
      run.stop_boundary_ns.store(pairer_.stop_boundary_ns(), std::memory_order_release);
    switch (d.action) {
      case PairAction::kIdle:
        if (draining) return;
        run.solve_waker.wait(ticket, -1);
        break;
      case PairAction::kWait:
        if (d.replay_waiting_ns != INT64_MIN)
          run.replay_waiting_ns.store(d.replay_waiting_ns, std::memory_order_release);
        run.solve_waker.wait(ticket, d.wait_ns);
        break;
      case PairAction::kDropAfterStop:
      case PairAction::kDropBeforeStart:
      case PairAction::kDropLate:
        drop_heads(run, d.cameras, d.action == PairAction::kDropLate);
        break;
      case PairAction::kSolve:
        count_skipped_instants(run, d.instant_ns);
        solve_instant(run, d.instant_ns, d.cameras);
        break;
    }
  }
}

// Lets go of the frames at the heads of the rings of `cameras` (bit c = camera c): in no pose
// (the recorder is told so); `late`: counted as late drops.
void SolveStage::drop_heads(const RunState& run, uint32_t cameras, bool late) {
  for (size_t c = 0; c < cams_.size(); ++c)
    if (const DetectedFrame* d = cams_[c]->detected.front(); d && (cameras >> c & 1)) {
      if (run.recorder) run.recorder->on_paired(static_cast<int>(c), d->info.timestamp_ns, 0);
      if (late) cams_[c]->late_drops.fetch_add(1, std::memory_order_relaxed);
      cams_[c]->detected.release();
    }
}

void SolveStage::solve_instant(RunState& run, int64_t t_trigger, uint32_t cameras) {
  const int n = static_cast<int>(cams_.size());
  int64_t exposure_ns = 0, host_last = 0;
  int missing = 0;
  for (int c = 0; c < n; ++c) {
    take_[c] = cameras >> c & 1;
    if (!take_[c]) {
      results_[c].clear();
      ++missing;
      continue;
    }
    DetectedFrame* d = cams_[c]->detected.front();
    std::swap(results_[c], d->detections);  // both keep their capacity
    infos_[c] = d->info;
    full_[c] = d->full_frame;
    exposure_ns = d->info.exposure_ns;
    host_last = std::max(host_last, d->info.host_complete_ns);
    cams_[c]->detected.release();
  }
  if (run.recorder)
    for (int c = 0; c < n; ++c)
      if (take_[c]) run.recorder->on_paired(c, infos_[c].timestamp_ns, cameras);
  if (first_trigger_ < 0) first_trigger_ = t_trigger;
  const int64_t seq = static_cast<int64_t>(
      std::llround(static_cast<double>(t_trigger - first_trigger_) / opt_.frame_period_ns));
  const int64_t t_mid = t_trigger + exposure_ns / 2;

  const Rigid3 predicted_pose = motion_.predict(t_mid);
  AssociationStatus st = associator_.track(results_, predicted_pose, &assoc_);
  if (st == AssociationStatus::kLost) st = associator_.reacquire(results_, motion_.last(), &assoc_);
  // ML from the verified PM pose. Spots that do not fit it (the chi-square test fails) mean a
  // wrong assignment: a tracked one is rejected and re-acquired once from the spot pattern;
  // where ML still fails or finds them inconsistent, the PM pose stands (no covariance).
  const MlSolution* ml_sol = nullptr;
  MlStatus ml_status = MlStatus::kFailed;
  const auto refine = [&]() -> MlStatus {
    ml_obs_.clear();
    for (const AssignedSpot& a : assoc_.assigned)
      if (a.camera >= 0 && a.camera < n && a.index >= 0 &&
          a.index < static_cast<int>(results_[a.camera].spots.size()))
        ml_obs_.push_back(
            image_observation(results_[a.camera].spots[a.index], a.label, a.camera, a.wall));
    if (ml_obs_.size() != assoc_.assigned.size()) return MlStatus::kFailed;
    const MlSolution& sol = ml_.solve(ml_obs_, assoc_.pose.world_from_body);
    ml_sol = sol.status == MlStatus::kOk || sol.status == MlStatus::kOutliers ? &sol : nullptr;
    ml_status = sol.status;
    return sol.status;
  };
  if (st != AssociationStatus::kLost && use_ml_ && refine() == MlStatus::kInconsistent &&
      st == AssociationStatus::kTracked) {
    st = associator_.reacquire(results_, motion_.last(), &assoc_);
    if (st != AssociationStatus::kLost) refine();
  }
  const bool verified = st != AssociationStatus::kLost;
  const bool ml_inconsistent = verified && use_ml_ && ml_status == MlStatus::kInconsistent;
  const Rigid3& solved_pose = ml_sol ? ml_sol->world_from_body : assoc_.pose.world_from_body;
  if (verified) {
    motion_.update(solved_pose, t_mid);
  } else if (++lost_streak_ >= associator_.options().lost_frames_before_reacquire) {
    motion_.reset();
  }
  if (verified) lost_streak_ = 0;

  // The next instant's windows for each camera's detect stage.
  const int64_t next_trigger = t_trigger + opt_.frame_period_ns;
  if (verified) predict_pixels(rig_, motion_.predict(next_trigger + exposure_ns / 2), &predicted_);
  for (int c = 0; c < n; ++c) {
    Prediction& p = cams_[c]->prediction.back();
    p.solved_ns = t_trigger;
    p.instant_ns = next_trigger;
    p.count = 0;
    if (verified)
      for (const PredictedPixel& px : predicted_)
        if (px.camera == c && p.count < kMaxWindows) p.windows[p.count++] = {px.pixel, 0};
    cams_[c]->prediction.publish();
  }

  PoseOutput* out = poses_.claim();
  // A replay is never dropped for speed: it waits for the output stage.
  while (!out && !run.realtime && !run.stop_output.load(std::memory_order_acquire)) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    out = poses_.claim();
  }
  if (!out) {
    run.output_drops.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  out->seq = seq;
  out->t_ns = t_mid;
  // The instant's time is as good as its worst frame's (the pairing takes the earliest frame's
  // timestamp; any of them could be that one).
  out->time = FrameTime::kSimulated;
  out->time_sigma_ns = 0.0;
  for (int c = 0; c < n; ++c)
    if (take_[c]) {
      if (time_rank(infos_[c].time) > time_rank(out->time)) out->time = infos_[c].time;
      out->time_sigma_ns = std::max(out->time_sigma_ns, infos_[c].time_sigma_ns);
    }
  const bool time_in_doubt =
      opt_.max_time_uncertainty_us > 0.0 && out->time_sigma_ns > opt_.max_time_uncertainty_us * 1e3;
  out->host_received_ns = host_last;
  out->solver = ml_sol ? SolverMethod::kMl : SolverMethod::kPm;
  out->association = st;
  out->covariance.fill(0.0);
  out->rms_px = ml_sol ? ml_sol->rms : assoc_.rms_px;
  out->spots_used = !verified ? 0
                    : ml_sol  ? ml_sol->used
                              : static_cast<int>(assoc_.assigned.size());
  if (ml_sol) {
    // Row-major, in the ground frame of ground_from_body (solver.hpp's convention).
    const Mat6 cov = covariance_in_ground(rig_, ml_sol->covariance_world);
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) out->covariance[static_cast<size_t>(6 * i + j)] = cov(i, j);
  }
  if (verified) {
    out->ground_from_body = ground_from_body(rig_, solved_pose);
    out->status = assoc_.pose.status;
    out->reason = pose_reason(assoc_.pose.reason);
    if (missing > 0 && out->status == PoseStatus::kOk) {
      out->status = PoseStatus::kDegraded;
      out->reason = PoseReason::kCameraMissing;
    } else if (ml_inconsistent && out->status == PoseStatus::kOk) {
      // Not silently OK: the spots that gave this pose do not fit one rigid pose.
      out->status = PoseStatus::kDegraded;
      out->reason = PoseReason::kInconsistent;
    } else if (time_in_doubt && out->status == PoseStatus::kOk) {
      // Right where, but not when: the consumer must not take the time at its word.
      out->status = PoseStatus::kDegraded;
      out->reason = PoseReason::kClockInDoubt;
    }
    out->spots_expected = static_cast<int>(predicted_.size());
  } else {
    out->ground_from_body = Rigid3();
    out->status = PoseStatus::kInvalid;
    out->reason = missing > 0 ? PoseReason::kCameraMissing : PoseReason::kNotVerified;
    out->spots_expected = rig_.spots_expected();
  }
  out->cameras.resize(static_cast<size_t>(n));
  for (int c = 0; c < n; ++c) {
    CameraSpots& cs = out->cameras[c];
    cs.present = take_[c];
    cs.info = take_[c] ? infos_[c] : FrameInfo{c, t_trigger, exposure_ns, 0, 0};
    cs.full_frame = take_[c] && full_[c];
    cs.spots.assign(results_[c].spots.begin(), results_[c].spots.end());
    cs.labels.assign(cs.spots.size(), SpotLabel{-1, -1, -1});
    cs.rejected = static_cast<int>(results_[c].rejected.size());
  }
  if (verified)
    for (size_t k = 0; k < assoc_.assigned.size(); ++k) {
      const AssignedSpot& a = assoc_.assigned[k];
      // ML's outliers leave the solution: they go out unlabelled. (ml_obs follows assigned
      // one for one: every assigned spot indexes its camera's detections.)
      if (ml_sol && k < ml_sol->outlier.size() && ml_sol->outlier[k]) continue;
      if (a.camera >= 0 && a.camera < n && a.index >= 0 &&
          a.index < static_cast<int>(out->cameras[a.camera].labels.size()))
        out->cameras[a.camera].labels[a.index] = a.label;
    }
  out->solved_ns = realtime_ns();
  poses_.publish();
  run.output_waker.wake();
}

}  // namespace planepose::stages
