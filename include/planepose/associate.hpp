// Beam association (issue 4): which disk, beam and beam end each detected spot belongs to.
// Tracking: project every beam's spot from a predicted pose, solve the gated assignment
// (Hungarian) and verify the pose that the assignment gives against every assigned spot.
// Re-acquisition with no prior: hypothesise fans (coplanar beam lines through one centre) from
// the spots of both walls, label their beams from the fan's angular pattern, and verify.
// Pure code over value types: no threads, no I/O, no allocation per frame once warmed up.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "planepose/core.hpp"
#include "planepose/image.hpp"
#include "planepose/rig.hpp"
#include "planepose/solver.hpp"

namespace planepose {

struct AssociationOptions {
  // A detection further than this from a beam's predicted spot is never that beam's spot.
  double gate_px = 8.0;
  // Verification: after solving, every assigned spot must lie within verify_max_px of the
  // solved pose's reprojection, and their RMS within verify_rms_px; the worst spot is dropped
  // and the rest re-solved until they do (or too few remain).
  double verify_max_px = 1.0;
  double verify_rms_px = 0.4;
  // Fewest verified spots for a pose (the solver's own per-disk rules apply on top).
  int min_spots = 6;
  // Re-acquisition: a spot belongs to a hypothesised fan when its wall point lies within this
  // of the fan plane and its beam line passes this close to the fan centre.
  double fan_tolerance_mm = 25.0;
  // ... and its beam's angle in the fan matches a model beam within this.
  double fan_angle_tolerance_deg = 0.5;
  int max_hypotheses = 256;  // labelled hypotheses verified per re-acquisition, at most
  // Frames without a verified pose before the tracker stops predicting and re-acquires.
  int lost_frames_before_reacquire = 1;
  std::string check() const;  // "association.KEY: what was expected, found ..."
};

// The `association` section of the config (options.hpp).
const OptionSection<AssociationOptions>& association_options_section();

// One detected spot given its identity.
struct AssignedSpot {
  SpotLabel label;
  int camera = -1;
  int wall = -1;
  int index = -1;  // into that camera's DetectionResult::spots
  Vec2 pixel = Vec2::Zero();
  Vec2 predicted_pixel = Vec2::Zero();  // at the verified pose
  double residual_px = 0.0;
};

enum class AssociationStatus : int8_t {
  kTracked = 0,     // assignment from the predicted pose, verified
  kReacquired = 1,  // assignment from the spot pattern alone, verified
  kLost = 2,        // nothing verified: no pose
};
const char* to_string(AssociationStatus s);

struct AssociationResult {
  AssociationStatus status = AssociationStatus::kLost;
  PoseSolution pose;  // from the verified assignment (status kInvalid when lost)
  std::vector<AssignedSpot> assigned;
  int detections = 0;   // spots offered, all cameras
  int dropped = 0;      // assigned first, then dropped by the verification
  int hypotheses = 0;   // labelled hypotheses tried (re-acquisition)
  double rms_px = 0.0;  // of the verified spots
  double max_px = 0.0;
};

// Minimum-cost assignment of rows to columns (Hungarian / Jonker-Volgenant shortest augmenting
// paths). `cost` is row-major rows x cols; entries >= `forbidden` (and NaN) may not be used.
// row_to_col[r] is the column of row r or -1. An unassigned row costs `forbidden`: the result
// minimises the sum of (cost - forbidden) over the pairs used, so a pair is used only where it
// beats leaving its row out (with forbidden = +inf: the most pairs, then the least cost). Returns
// the summed cost of the pairs used. Allocation-free once `scratch` has grown to the problem size.
struct AssignmentScratch {
  std::vector<double> u, v, shortest;
  std::vector<int> path, col_to_row, row_of;
  std::vector<char> seen_cols;
};
double solve_assignment(std::span<const double> cost, int rows, int cols, double forbidden,
                        std::vector<int>* row_to_col, AssignmentScratch* scratch);

// Every beam end's spot as the cameras see it at a pose, into `out` (cleared; keeps capacity).
void predict_pixels(const Rig& rig, const Rigid3& world_from_body,
                    std::vector<PredictedPixel>* out);

class Associator {
 public:
  // Throws std::invalid_argument when an option is inconsistent (start-up only).
  Associator(const Rig& rig, const SolverOptions& solver, const AssociationOptions& options);
  ~Associator();
  Associator(Associator&&) noexcept;
  Associator& operator=(Associator&&) noexcept;

  // `per_camera[c]` holds camera c's detections (index as in rig.cameras; a camera without a
  // frame has an empty result). Tracking assignment against the spots predicted at
  // `predicted_world_from_body`, verified; `out` is cleared and filled.
  AssociationStatus track(std::span<const DetectionResult> per_camera,
                          const Rigid3& predicted_world_from_body, AssociationResult* out);
  // Assignment from the spot pattern alone. Where the pattern is symmetric (several labelled
  // hypotheses verify equally well) the one whose pose is nearest `prior_world_from_body`
  // wins: the last good pose, or the zero pose at start.
  AssociationStatus reacquire(std::span<const DetectionResult> per_camera,
                              const Rigid3& prior_world_from_body, AssociationResult* out);

  const AssociationOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Constant angular and linear velocity from the last two verified poses: the predicted pose of
// the next instant (the zero pose before any, or after reset()).
class MotionPredictor {
 public:
  explicit MotionPredictor(const Rigid3& zero_world_from_body) : zero_(zero_world_from_body) {}
  void update(const Rigid3& world_from_body, int64_t t_ns);
  Rigid3 predict(int64_t t_ns) const;
  bool has_motion() const { return history_ > 0; }
  // The last verified pose, or the zero pose.
  const Rigid3& last() const { return history_ > 0 ? pose_[1] : zero_; }
  void reset() { history_ = 0; }

 private:
  Rigid3 zero_;
  Rigid3 pose_[2];  // [1] the newest
  int64_t t_[2] = {0, 0};
  int history_ = 0;
};

// The per-frame loop of the measurement: predicts the pose (constant velocity from the last
// verified poses, the zero pose at start), detects in tracking windows around the predicted
// spots, falls back to the full frame for a camera where an expected spot is missing, tracks,
// and re-acquires when tracking is lost.
struct TrackResult {
  int64_t t_ns = 0;
  Rigid3 predicted_world_from_body;
  std::vector<DetectionResult> detections;  // per camera
  std::vector<char> full_frame;             // per camera: full-frame detection ran
  AssociationResult association;
};

class FrameTracker {
 public:
  FrameTracker(const Rig& rig, const DetectorOptions& detector, const SolverOptions& solver,
               const AssociationOptions& options);
  ~FrameTracker();
  FrameTracker(FrameTracker&&) noexcept;
  FrameTracker& operator=(FrameTracker&&) noexcept;

  // images[c] is camera c's frame of the instant t_ns (mid-exposure); an image with null data
  // is a missing frame. The result stays valid until the next call.
  const TrackResult& process(std::span<const ImageView> images, int64_t t_ns);
  // Forget the motion: the next frame re-acquires from the zero pose.
  void reset();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace planepose
