// The per-frame loop: predict the pose from the motion so far, detect in windows around the
// spots it predicts (the full frame where an expected spot is missing), track, and re-acquire
// from the full frames when tracking is lost. Storage is sized by the first frames and reused.
#include <algorithm>

#include "planepose/associate.hpp"

namespace planepose {

struct FrameTracker::Impl {
  Impl(const Rig& r, const DetectorOptions& d, const SolverOptions& s, const AssociationOptions& o)
      : rig(r), associator(rig, s, o), motion(rig.world_from_ground) {
    for (size_t c = 0; c < rig.cameras.size(); ++c) detectors.emplace_back(d);
    result.detections.resize(rig.cameras.size());
    // A frame's results fill these up to the detector's capacity: sized once, not by the
    // first busy frame in the middle of a run.
    for (DetectionResult& r : result.detections) {
      r.spots.reserve(static_cast<size_t>(d.max_spots));
      r.rejected.reserve(static_cast<size_t>(d.max_spots));
    }
    result.full_frame.assign(rig.cameras.size(), 0);
    const size_t spots = static_cast<size_t>(rig.spots_expected()) * rig.cameras.size();
    predicted.reserve(spots);
    windows.reserve(spots);
    result.association.assigned.reserve(spots);
  }

  void full_frame(std::span<const ImageView> images, size_t c) {
    result.detections[c].clear();
    if (c >= images.size() || !images[c].valid()) return;
    detectors[c].detect(images[c], &result.detections[c]);
    result.full_frame[c] = 1;
  }

  const TrackResult& process(std::span<const ImageView> images, int64_t t_ns) {
    const AssociationOptions& opt = associator.options();
    result.t_ns = t_ns;
    std::fill(result.full_frame.begin(), result.full_frame.end(), 0);
    const Rigid3 predicted_pose = motion.predict(t_ns);  // the zero pose without motion
    result.predicted_world_from_body = predicted_pose;

    predict_pixels(rig, predicted_pose, &predicted);
    const double gate2 = opt.gate_px * opt.gate_px;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      DetectionResult& det = result.detections[c];
      det.clear();
      if (c >= images.size() || !images[c].valid()) continue;  // a missing frame
      windows.clear();
      for (const PredictedPixel& p : predicted)
        if (p.camera == static_cast<int>(c)) windows.push_back({p.pixel, 0});
      if (windows.empty()) {
        full_frame(images, c);
        continue;
      }
      detectors[c].detect_windows(images[c], windows, &det);
      // A spot the prediction expects and the windows did not find: the prediction may be
      // off, or the spot gone; the full frame tells.
      bool all_found = true;
      for (const TrackingWindow& w : windows) {
        bool found = false;
        for (const Spot& s : det.spots)
          if ((s.pixel - w.center).squaredNorm() <= gate2) {
            found = true;
            break;
          }
        if (!found) {
          all_found = false;
          break;
        }
      }
      if (!all_found) full_frame(images, c);
    }

    AssociationResult& out = result.association;
    if (associator.track(result.detections, predicted_pose, &out) == AssociationStatus::kLost) {
      for (size_t c = 0; c < rig.cameras.size(); ++c)
        if (!result.full_frame[c]) full_frame(images, c);
      associator.reacquire(result.detections, have_good ? last_good : rig.world_from_ground, &out);
    }

    if (out.status != AssociationStatus::kLost) {
      motion.update(out.pose.world_from_body, t_ns);
      last_good = out.pose.world_from_body;
      have_good = true;
      lost_streak = 0;
    } else if (++lost_streak >= opt.lost_frames_before_reacquire) {
      motion.reset();  // the motion is forgotten: predict the zero pose
    }
    return result;
  }

  Rig rig;
  std::vector<SpotDetector> detectors;
  Associator associator;
  TrackResult result;
  std::vector<PredictedPixel> predicted;
  std::vector<TrackingWindow> windows;
  MotionPredictor motion;
  // The last verified pose, kept past a loss: the prior that settles a symmetric pattern.
  Rigid3 last_good;
  bool have_good = false;
  int lost_streak = 0;
};

FrameTracker::FrameTracker(const Rig& rig, const DetectorOptions& detector,
                           const SolverOptions& solver, const AssociationOptions& options)
    : impl_(std::make_unique<Impl>(rig, detector, solver, options)) {}
FrameTracker::~FrameTracker() = default;
FrameTracker::FrameTracker(FrameTracker&&) noexcept = default;
FrameTracker& FrameTracker::operator=(FrameTracker&&) noexcept = default;

const TrackResult& FrameTracker::process(std::span<const ImageView> images, int64_t t_ns) {
  return impl_->process(images, t_ns);
}

void FrameTracker::reset() {
  impl_->motion.reset();
  impl_->have_good = false;
  impl_->lost_streak = 0;
}

}  // namespace planepose
