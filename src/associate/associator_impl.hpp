// Internal to the association library: the state an Associator shares between tracking
// (associator.cpp) and re-acquisition (reacquire.cpp).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "planepose/associate.hpp"

namespace planepose {

// One detection given a label by the gated assignment, while it is being verified.
struct Candidate {
  SpotLabel label;
  int camera = -1;
  int wall = -1;
  int index = -1;  // into that camera's DetectionResult::spots
  int flat = -1;   // index over all cameras' detections
  Vec2 pixel = Vec2::Zero();
  Vec3 world = Vec3::Zero();  // back-projected onto its camera's wall
  Vec2 reprojected = Vec2::Zero();
  double residual_px = 0.0;
  bool active = true;
};

// One assignment pass and its verification.
struct Pass {
  std::vector<Candidate> candidates;
  PoseSolution solution;
  int verified = 0;  // active candidates once verified
  double rms_px = 0.0, max_px = 0.0;
};

// Re-acquisition: a detection back on its wall, a candidate beam line between two walls, and
// a hypothesised fan (coplanar lines through one centre).
struct DetectionOnWall {
  Vec3 point = Vec3::Zero();
  int wall = -1;
  int flat = -1;
};
struct BeamLine {
  int a = -1, b = -1;  // DetectionOnWall indices; the line runs from a to b
  Vec3 direction = Vec3::Zero();
  double length = 0.0;
};
struct Fan {
  Vec3 center = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  std::vector<int> lines;    // BeamLine indices, no two sharing a point
  std::vector<int> singles;  // DetectionOnWall indices of spots in the plane seen at one end only
  double error_mm = 0.0;     // worst distance of a line from the centre or a point off the plane
};
// One fan's beams named after a model disk's: a rotation in the plane and a reflection.
// A model disk's in-plane basis (b1 along its first beam, b2 = n x b1) and its beams' angles.
struct DiskModel {
  Vec3 b1 = Vec3::UnitX(), b2 = Vec3::UnitY(), normal = Vec3::UnitZ();
  std::vector<double> angles;  // rad
};
// v with its component along unit `normal` removed, normalised.
inline Vec3 in_plane(const Vec3& v, const Vec3& normal) {
  return (v - v.dot(normal) * normal).normalized();
}
struct FanLabelling {
  int fan = -1;
  int disk = -1;
  int reflection = +1;  // +1: the body normal maps to the fan normal, -1: to its opposite
  double offset = 0.0;  // rad, in (-pi, pi]: world angle = reflection * body angle + offset
  int matched = 0;      // spots that the labelling names
  int matched_lines = 0;
  Vec3 e1 = Vec3::UnitX(), e2 = Vec3::UnitY();  // the fan's in-plane basis (e2 = n x e1)
  std::vector<WorldSpot> spots;
};

struct Associator::Impl {
  Impl(const Rig& r, const SolverOptions& s, const AssociationOptions& o);

  // Gated assignment from `pose` (the prior of the solve) with `gate_px`, then the verification.
  // True when a verified pose came out; `pass` holds it.
  bool assign_and_verify(std::span<const DetectionResult> per_camera, const Rigid3& pose,
                         double gate_px, Pass* pass);
  bool verify(const Rigid3& prior, Pass* pass);
  bool explains_all_predicted(const Pass& pass);
  // The whole tracking step from `pose` (both passes) into `out`.
  AssociationStatus track_from(std::span<const DetectionResult> per_camera, const Rigid3& pose,
                               AssociationResult* out);
  // Residual of one candidate against a pose: its beam's reprojection into its camera
  // (infinite when the beam end meets another wall or none).
  double residual(const Candidate& c, const Rigid3& world_from_body, Vec2* reprojected) const;

  // Re-acquisition steps (reacquire.cpp).
  void limit_points();
  void find_fans();
  void label_fan(int fan, int disk);
  bool pose_from_fan(const FanLabelling& l, Rigid3* world_from_body) const;

  Rig rig;
  AssociationOptions options;
  PmSolver pm;
  std::vector<int> disk_slot;  // first label slot of each disk (2 slots per beam)
  int slots = 0;
  std::vector<DiskModel> disk_models;
  // Two beams of one disk cross at no less than this (sine of half the smallest angle between
  // any two of a disk's beam lines): pairs of lines closer to parallel seed no fan.
  double min_beam_sin = 0.0;

  // Tracking scratch.
  std::vector<PredictedPixel> predicted;
  std::vector<int> rows;
  std::vector<double> cost;
  std::vector<int> row_to_col;
  AssignmentScratch assignment;
  std::vector<WorldSpot> world_spots;
  std::vector<Vec3> slot_sum;
  std::vector<int> slot_count;
  std::vector<int> slot_wall;
  std::vector<char> ever_assigned;  // per flat detection, within one track_from
  Pass first, second;

  // Re-acquisition scratch.
  std::vector<DetectionOnWall> points;
  std::vector<double> point_snr;
  std::vector<int> order;
  std::vector<BeamLine> lines;
  std::vector<char> pair_covered;  // lines x lines: both lines already in one fan
  std::vector<char> point_used;
  std::vector<std::pair<double, int>> support;
  std::vector<Line3> fit_lines;
  std::vector<Vec3> fit_points;
  std::vector<Fan> fans;  // the first fan_count are this frame's
  int fan_count = 0;
  std::vector<int> fan_order, fan_rank, fan_score;
  std::vector<double> theta, psi, psi_tol;
  std::vector<int> line_beam, single_beam;
  std::vector<char> beam_taken;
  std::vector<std::pair<int, double>> offsets;
  std::vector<FanLabelling> labellings;  // the first labelling_count are this frame's
  int labelling_count = 0;
  std::vector<int> labelling_order;
  std::vector<Rigid3> tried;
  AssociationResult trial;
  std::vector<int64_t> best_set, trial_set;
  std::vector<int> camera_flat0;  // first flat detection index of each camera
  std::vector<char> explained;    // per flat detection: in the best verified set so far
};

}  // namespace planepose
