// Pose solvers: the paper's intersected-planes method (PM, eq. 5-27) with its centre options,
// and the stereo feature-point baseline (TM) the paper compares against.
#pragma once

#include "planepose/core.hpp"
#include "planepose/geometry.hpp"
#include "planepose/rig.hpp"

#include <span>
#include <string>
#include <vector>

namespace planepose {

enum class SolverMethod { kPm, kMl };
const char* to_string(SolverMethod m);

struct SolverOptions {
  SolverMethod method = SolverMethod::kPm;
  CenterMethod center = CenterMethod::kLeastSquares;
  int min_spots_per_disk = 3;            // on its plane; fewer -> that disk gives no normal
  double min_plane_conditioning = 1e-3;  // sigma2/sigma1 of a disk's spots; below: collinear
  double min_normals_angle_deg = 10.0;   // fitted disk normals closer than this: no attitude
  double max_plane_rms_mm = 50.0;        // a disk whose spots scatter more is not a plane
  // Returns an empty string when consistent, else what is wrong (names the option).
  std::string check() const;
};

// A spot measured on a wall, back in world frame, with its identity.
struct WorldSpot {
  SpotLabel label;
  int wall = -1;
  Vec3 point_in_world = Vec3::Zero();
};

// Why a pose is not OK (reported with DEGRADED and INVALID).
enum class SolveReason : int8_t {
  kNone = 0,
  kTooFewSpots = 1,      // a disk has fewer spots than min_spots_per_disk
  kDegeneratePlane = 2,  // a disk's spots are (nearly) collinear or not on a plane
  kNoCenter = 3,         // a disk has fewer than two complete beams: no centre
  kParallelNormals = 4,  // the fitted normals are too close to parallel
  kBadLabel = 5,         // a spot names a disk or beam the target does not have
  kSingleCenter = 6,     // DEGRADED: position from one disk centre, not the intersection
  kNoOrientation = 7,    // a normal's sign could not be resolved (no full beam pair, no prior)
};
const char* to_string(SolveReason r);

struct DiskEstimate {
  bool has_normal = false;
  bool has_center = false;
  Vec3 normal_in_world = Vec3::Zero();  // oriented like Disk::normal_in_body
  Vec3 center_in_world = Vec3::Zero();
  int spots = 0;
  int full_beams = 0;  // beams seen at both ends
  double plane_rms_mm = 0.0;
};

struct PoseSolution {
  PoseStatus status = PoseStatus::kInvalid;
  SolveReason reason = SolveReason::kNone;
  Rigid3 world_from_body;
  int spots_used = 0;
  int disk_a = -1, disk_b = -1;  // the two disks whose normals gave the attitude
  std::vector<DiskEstimate> disks;
};

// The paper's method. Holds its buffers so that solving a frame does not allocate once the
// first frames have sized them.
class PmSolver {
 public:
  PmSolver(const Target& target, const SolverOptions& options);
  // `prior_world_from_body`, when given, resolves the sign of a normal that the spots alone
  // cannot (a disk without two complete beams); the previous pose or the zero pose. The result
  // is the solver's own buffer, valid until the next solve (returning it by value would
  // allocate its per-disk vector on every call).
  const PoseSolution& solve(std::span<const WorldSpot> spots,
                            const Rigid3* prior_world_from_body = nullptr);
  const SolverOptions& options() const { return options_; }

 private:
  // kNone when the disk gave a normal (and maybe a centre), else why not.
  SolveReason estimate_disk(int d, const Rigid3* prior, DiskEstimate& out);
  const Target& target_;
  SolverOptions options_;
  std::vector<std::vector<Vec3>> points_;    // per disk
  std::vector<std::vector<Vec3>> plus_end_;  // per disk, per beam (NaN = not seen)
  std::vector<std::vector<Vec3>> minus_end_;
  std::vector<Line3> lines_;
  std::vector<int> line_beams_;
  // Body-frame quantities fixed by the target.
  std::vector<double> body_sin_between_normals_;
  PoseSolution solution_;
};

// Position the body-frame target model puts at the "intersection" of eq. 17: the midpoint of
// the common perpendicular of the two disks' normal lines (through their centres).
std::optional<Vec3> normals_intersection(const Vec3& center_a, const Vec3& normal_a,
                                         const Vec3& center_b, const Vec3& normal_b);

// TM baseline: feature points of Target::tm_points_in_body observed in world frame.
// nullopt with fewer than 3 usable points.
std::optional<Rigid3> solve_tm(const Target& target, std::span<const Vec3> points_in_world);

}  // namespace planepose
