// The per-frame loop end to end on rendered frames of the default rig: the renderer's frames
// with flames, glints, reflections and laser flicker, through the spot detector, tracking and
// re-acquisition, checked spot by spot against the renderer's truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "planepose/associate.hpp"
#include "planepose/config.hpp"
#include "planepose/render.hpp"
#include "planepose/trajectory.hpp"

namespace planepose {
namespace {

#if PLANEPOSE_ASAN || PLANEPOSE_TSAN
// Sanitized detector, renderer and solver cost several times a release build: one shorter run
// keeps every code path covered within the suite's time.
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

const Config& paper_rig() {
  static const Config c = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  return c;
}

// The config's simulated scene plus the distractors of a hot test: two flame plumes (which
// cross spots at times), four glint sites lit half the time, reflections of 15% of the spots
// and 1% laser flicker: up to 6 distractor blobs per frame.
RenderOptions acceptance_options() {
  RenderOptions o = paper_rig().simulation.render_options();
  o.plumes.count = 2;
  o.glints.count = 4;
  o.glints.probability = 0.5;
  o.reflections.fraction = 0.15;
  o.drop_probability = 0.01;
  return o;
}

struct Image {
  std::vector<uint8_t> bytes;
  ImageView view;
  explicit Image(const Camera& c)
      : bytes(static_cast<size_t>(c.model.width) * c.model.height *
              bytes_per_pixel(c.pixel_format)) {
    view = {bytes.data(), c.model.width, c.model.height,
            static_cast<std::ptrdiff_t>(c.model.width) * bytes_per_pixel(c.pixel_format),
            c.pixel_format};
  }
};

// Renders the rig's cameras on the common 100 Hz grid along a trajectory (time 0 at t = 0).
class Scene {
 public:
  Scene(const RenderOptions& options, uint64_t seed, const Trajectory& trajectory)
      : rig_(paper_rig().rig), renderer_(rig_, options, seed), trajectory_(trajectory) {
    for (const Camera& c : rig_.cameras) images_.emplace_back(c);
    truth_.resize(rig_.cameras.size());
    views_.resize(rig_.cameras.size());
    pose_ = [this](int64_t t) {
      return world_from_body(rig_, trajectory_.ground_from_body(static_cast<double>(t) * 1e-9));
    };
  }
  // Frame k of the grid: fills the images and truth; returns the mid-exposure instant.
  int64_t render(int64_t k) {
    const int64_t trigger = k * frame_period_ns(rig_.cameras.front().rate_hz);
    for (size_t c = 0; c < rig_.cameras.size(); ++c) {
      EXPECT_EQ(renderer_.render(static_cast<int>(c), trigger, pose_, images_[c].view, &truth_[c]),
                RenderStatus::kOk);
      views_[c] = images_[c].view;
    }
    return trigger + static_cast<int64_t>(std::llround(rig_.cameras.front().exposure_us * 1e3)) / 2;
  }
  const Rig& rig() const { return rig_; }
  std::vector<ImageView>& views() { return views_; }
  const std::vector<FrameTruth>& truth() const { return truth_; }
  Rigid3 pose(int64_t t_ns) const { return pose_(t_ns); }

 private:
  Rig rig_;
  Renderer renderer_;
  Trajectory trajectory_;
  PoseFunction pose_;
  std::vector<Image> images_;
  std::vector<ImageView> views_;
  std::vector<FrameTruth> truth_;
};

struct Tally {
  long frames = 0, detections = 0, assigned = 0, wrong = 0, missed = 0, visible = 0;
  long missed_detected = 0;  // of the missed: a detection within 1 px was not assigned
  long tracked = 0, reacquired = 0, lost = 0, full_frames = 0, bad_poses = 0;
  double max_deg = 0.0, max_mm = 0.0;
  double rms_deg2 = 0.0, rms_mm2 = 0.0;
};

// Checks one frame's assignment against the truth: each assigned spot must be within 1 px of
// a visible true spot of its camera that carries its label. Returns the wrong ones.
int check_frame(const Rig& rig, const std::vector<FrameTruth>& truth, const TrackResult& r,
                const Rigid3& true_pose, Tally* t) {
  const AssociationResult& a = r.association;
  ++t->frames;
  for (const DetectionResult& d : r.detections) t->detections += static_cast<long>(d.spots.size());
  for (char f : r.full_frame) t->full_frames += f;
  int wrong = 0;
  for (const AssignedSpot& s : a.assigned) {
    const SpotTruth* nearest = nullptr;
    double best = 1.0;
    for (const SpotTruth& st : truth[static_cast<size_t>(s.camera)].spots) {
      if (st.state != SpotState::kVisible) continue;
      const double d = (st.centroid - s.pixel).norm();
      if (d <= best) {
        best = d;
        nearest = &st;
      }
    }
    if (nearest == nullptr || !(nearest->label == s.label)) ++wrong;
  }
  for (size_t c = 0; c < truth.size(); ++c)
    for (const SpotTruth& st : truth[c].spots) {
      if (st.state != SpotState::kVisible) continue;
      ++t->visible;
      bool found = false;
      for (const AssignedSpot& s : a.assigned)
        found = found || (s.camera == static_cast<int>(c) && s.label == st.label);
      if (found) continue;
      ++t->missed;
      // Missed by the association (a detection was there) or by the detector (none was).
      for (const Spot& d : r.detections[c].spots)
        if ((d.pixel - st.centroid).norm() <= 1.0) {
          ++t->missed_detected;
          break;
        }
    }
  t->assigned += static_cast<long>(a.assigned.size());
  t->wrong += wrong;
  switch (a.status) {
    case AssociationStatus::kTracked:
      ++t->tracked;
      break;
    case AssociationStatus::kReacquired:
      ++t->reacquired;
      break;
    case AssociationStatus::kLost:
      ++t->lost;
      break;
  }
  if (a.status != AssociationStatus::kLost) {
    t->bad_poses += wrong > 0;
    const double deg = rad_to_deg(
        log_so3(a.pose.world_from_body.rotation * true_pose.rotation.transpose()).norm());
    const double mm = (a.pose.world_from_body.translation - true_pose.translation).norm();
    t->max_deg = std::max(t->max_deg, deg);
    t->max_mm = std::max(t->max_mm, mm);
    t->rms_deg2 += deg * deg;
    t->rms_mm2 += mm * mm;
  }
  (void)rig;
  return wrong;
}

void print(const char* what, const Tally& t) {
  const long posed = t.tracked + t.reacquired;
  std::printf(
      "%s: %ld frame pairs: tracked %ld, reacquired %ld, lost %ld; detections %ld, assigned "
      "%ld, wrong %ld (%.2g of assigned), visible truth %ld, missed %ld (%ld of them detected); "
      "full-frame fallbacks "
      "%ld (camera frames); poses from a wrong set %ld; pose error max %.4f deg %.3f mm, rms "
      "%.4f deg %.3f mm\n",
      what, t.frames, t.tracked, t.reacquired, t.lost, t.detections, t.assigned, t.wrong,
      t.assigned > 0 ? static_cast<double>(t.wrong) / t.assigned : 0.0, t.visible, t.missed,
      t.missed_detected, t.full_frames, t.bad_poses, t.max_deg, t.max_mm,
      posed > 0 ? std::sqrt(t.rms_deg2 / posed) : 0.0,
      posed > 0 ? std::sqrt(t.rms_mm2 / posed) : 0.0);
}

TEST(FrameTracker, AcceptancePaperMotionWithDistractors) {
  const Config& cfg = paper_rig();
  const Trajectory traj = *Trajectory::named("paper-5.2");
  const int runs = kSanitized ? 1 : 10;
  const int frames = kSanitized ? 300 : 1000;
  Tally all;
  double process_s = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int run = 1; run <= runs; ++run) {
    Scene scene(acceptance_options(), static_cast<uint64_t>(run), traj);
    FrameTracker tracker(scene.rig(), cfg.detector, cfg.solver, cfg.association);
    Tally t;
    for (int k = 0; k < frames; ++k) {
      const int64_t mid = scene.render(k);
      const auto p0 = std::chrono::steady_clock::now();
      const TrackResult& r = tracker.process(scene.views(), mid);
      process_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - p0).count();
      EXPECT_EQ(r.t_ns, mid);
      check_frame(scene.rig(), scene.truth(), r, scene.pose(mid), &t);
    }
    char name[32];
    std::snprintf(name, sizeof name, "seed %d", run);
    print(name, t);
    all.frames += t.frames;
    all.detections += t.detections;
    all.assigned += t.assigned;
    all.wrong += t.wrong;
    all.missed += t.missed;
    all.missed_detected += t.missed_detected;
    all.visible += t.visible;
    all.tracked += t.tracked;
    all.reacquired += t.reacquired;
    all.lost += t.lost;
    all.full_frames += t.full_frames;
    all.bad_poses += t.bad_poses;
    all.max_deg = std::max(all.max_deg, t.max_deg);
    all.max_mm = std::max(all.max_mm, t.max_mm);
    all.rms_deg2 += t.rms_deg2;
    all.rms_mm2 += t.rms_mm2;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  print("all runs", all);
  std::printf(
      "%.1f s for %ld frame pairs, %.1f s of it in FrameTracker::process (%.2f ms per "
      "pair: detection and association)\n",
      s, all.frames, process_s, 1e3 * process_s / std::max<long>(1, all.frames));
  EXPECT_EQ(all.frames, static_cast<long>(runs) * frames);
  EXPECT_LE(static_cast<double>(all.wrong), 1e-4 * static_cast<double>(all.assigned));
  EXPECT_EQ(all.bad_poses, 0);
  EXPECT_GT(all.assigned, 0);
}

// Frames until the tracker reports a verified pose again; the labels of every verified frame
// are checked on the way.
int frames_to_pose(Scene& scene, FrameTracker& tracker, int64_t first_frame, int limit, Tally* t) {
  for (int i = 0; i < limit; ++i) {
    const int64_t mid = scene.render(first_frame + i);
    const TrackResult& r = tracker.process(scene.views(), mid);
    EXPECT_EQ(check_frame(scene.rig(), scene.truth(), r, scene.pose(mid), t), 0);
    if (r.association.status != AssociationStatus::kLost) return i + 1;
  }
  return limit + 1;
}

TEST(FrameTracker, ReacquiresMidMotionAfterAMissingCameraAndAnOcclusion) {
  const Config& cfg = paper_rig();
  const Trajectory traj = *Trajectory::named("paper-5.2");
  Scene scene(acceptance_options(), 77, traj);
  FrameTracker tracker(scene.rig(), cfg.detector, cfg.solver, cfg.association);
  Tally t;
  // Started at t = 3.7 s, far from the zero pose (pitch 7.4, yaw -13.5, roll 1.9 deg).
  const int64_t start = 370;
  const int first = frames_to_pose(scene, tracker, start, 10, &t);
  std::printf("mid-motion start: verified pose in frame %d\n", first);
  EXPECT_LE(first, 3);
  int64_t k = start + first;
  for (int i = 0; i < 50; ++i, ++k) frames_to_pose(scene, tracker, k, 1, &t);

  // Camera 2's frames go missing for 5 frames.
  for (int i = 0; i < 5; ++i, ++k) {
    const int64_t mid = scene.render(k);
    std::vector<ImageView> views = scene.views();
    views[1] = ImageView{};
    const TrackResult& r = tracker.process(views, mid);
    EXPECT_EQ(r.detections[1].spots.size(), 0u);
    EXPECT_EQ(r.association.status, AssociationStatus::kLost) << "one wall alone gives no plane";
  }
  const int after_missing = frames_to_pose(scene, tracker, k, 10, &t);
  std::printf("camera back after 5 missing frames: verified pose in frame %d\n", after_missing);
  EXPECT_LE(after_missing, 3);
  k += after_missing;
  for (int i = 0; i < 50; ++i, ++k) frames_to_pose(scene, tracker, k, 1, &t);

  // The whole scene occluded for 5 frames: no spot reaches either wall.
  RenderOptions dark = acceptance_options();
  for (int w = 0; w < static_cast<int>(scene.rig().walls.size()); ++w)
    dark.occlusions.push_back({w, -1e6, 1e6, -1e6, 1e6});
  Scene occluded(dark, 77, traj);
  for (int i = 0; i < 5; ++i, ++k) {
    const int64_t mid = occluded.render(k);
    const TrackResult& r = tracker.process(occluded.views(), mid);
    EXPECT_EQ(r.association.status, AssociationStatus::kLost);
    EXPECT_TRUE(r.association.assigned.empty());
  }
  const int after_occlusion = frames_to_pose(scene, tracker, k, 10, &t);
  std::printf("after a 5-frame occlusion: verified pose in frame %d\n", after_occlusion);
  EXPECT_LE(after_occlusion, 3);
  k += after_occlusion;

  // Reset in the middle of the motion: the zero pose is far off, re-acquisition finds it.
  tracker.reset();
  const int after_reset = frames_to_pose(scene, tracker, k + 40, 10, &t);
  std::printf("after reset() at t = %.2f s: verified pose in frame %d\n", (k + 40) * 0.01,
              after_reset);
  EXPECT_LE(after_reset, 3);
  print("re-acquisition frames", t);
  EXPECT_EQ(t.bad_poses, 0);
}

}  // namespace
}  // namespace planepose
