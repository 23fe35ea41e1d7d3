// Pose solvers: the paper's intersected-planes method (PM, eq. 5-27) with its centre options,
// the maximum-likelihood refinement (ML) of the 6-DoF pose from the spots with the rigid target
// model, its covariance and the Cramer-Rao bound, and the stereo feature-point baseline (TM)
// the paper compares against.
#pragma once

#include "planepose/core.hpp"
#include "planepose/geometry.hpp"
#include "planepose/options.hpp"
#include "planepose/rig.hpp"

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace planepose {

using Mat2 = Eigen::Matrix2d;
using Mat26 = Eigen::Matrix<double, 2, 6>;

enum class SolverMethod { kPm, kMl };
const char* to_string(SolverMethod m);

struct SolverOptions {
  SolverMethod method = SolverMethod::kMl;  // the pipeline: PM, then ML from PM's pose
  CenterMethod center = CenterMethod::kLeastSquares;
  int min_spots_per_disk = 3;            // on its plane; fewer -> that disk gives no normal
  double min_plane_conditioning = 1e-3;  // sigma2/sigma1 of a disk's spots; below: collinear
  double min_normals_angle_deg = 10.0;   // fitted disk normals closer than this: no attitude
  double max_plane_rms_mm = 50.0;        // a disk whose spots scatter more is not a plane
  // ML refinement (method kMl; PM gives its start).
  int ml_max_iterations = 10;      // Levenberg-Marquardt iterations (PM starts within ~1 sigma)
  double ml_robust_sigma = 3.0;    // Huber loss beyond this whitened residual norm (sigmas)
  double ml_outlier_p = 1e-4;      // a spot whose whitened residual is this unlikely (chi2, 2
                                   // dof) is flagged as an outlier and excluded
  double ml_consistency_p = 1e-4;  // the inliers' total chi2 this unlikely: not consistent
  // Returns an empty string when consistent, else what is wrong (names the option).
  std::string check() const;
};

// The `solver` section of the config (options.hpp).
const OptionSection<SolverOptions>& solver_options_section();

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

// --- Maximum likelihood (ML) and the Cramer-Rao bound ---
//
// Pose perturbation convention (covariances, Jacobians, Fisher information): a 6-vector
// (dtheta, dt) with world_from_body = (exp(dtheta) R, t + dt): dtheta a small-angle rotation
// vector in rad expressed in the WORLD frame (left perturbation), dt in mm in world. The
// same convention in the ground frame (ground_from_body = (exp(dtheta_g) R_gb, t_gb + dt_g))
// is what PoseOutput::covariance and pose_t carry: covariance_in_ground() converts.

// One spot as the ML solver sees it: its identity and either its centroid in a camera's image
// (px, the live case) or its point on its wall (wall frame x, y in mm: the study's in-wall
// noise), with that measurement's own 2x2 covariance (px^2 or mm^2).
enum class ObservationSpace : int8_t { kImage = 0, kWall = 1 };
struct Observation {
  SpotLabel label;
  int wall = -1;    // index into Rig::walls: the wall the spot is on
  int camera = -1;  // kImage: index into Rig::cameras (that camera looks at `wall`)
  ObservationSpace space = ObservationSpace::kImage;
  Vec2 value = Vec2::Zero();
  Mat2 covariance = Mat2::Identity();
};
// A detected spot (centroid and its uncertainty from the detector's noise model) as an image
// observation of camera `camera` (on wall `wall`).
Observation image_observation(const Spot& spot, const SpotLabel& label, int camera, int wall);
// A predicted spot as an in-wall observation (kWall) of its wall point, covariance in mm^2.
Observation wall_observation(const PredictedSpot& spot, const Mat2& covariance);

// Where the observation's beam end meets its wall at a pose (body model -> world -> wall plane
// -> camera with distortion for kImage), and optionally the 2x6 Jacobian with respect to the
// world-frame perturbation above. False when the label is unknown, the beam end runs parallel
// to or away from the wall, or the point is behind the camera.
bool predict_observation(const Rig& rig, const Observation& obs, const Rigid3& world_from_body,
                         Vec2* predicted, Mat26* jacobian = nullptr);

// Fisher information of the pose (world-frame perturbation, sum of J^T C^-1 J over the
// observations, each at its own covariance and at its noise-free prediction) and its inverse,
// the Cramer-Rao bound on any unbiased estimator's covariance. ok = false when an observation
// cannot be predicted or the information is singular (too few spots for six degrees of freedom).
struct PoseCrlb {
  bool ok = false;
  Mat6 information = Mat6::Zero();
  Mat6 covariance = Mat6::Zero();  // world-frame (dtheta rad, dt mm)
};
PoseCrlb pose_crlb(const Rig& rig, const Rigid3& world_from_body,
                   std::span<const Observation> observations);

// World-frame pose covariance -> the same pose's covariance in the ground frame (both in the
// perturbation convention above): both blocks rotated by ground_from_world.
Mat6 covariance_in_ground(const Rig& rig, const Mat6& covariance_world);

enum class MlStatus : int8_t {
  kOk = 0,            // converged; every spot consistent with the pose
  kOutliers = 1,      // converged after excluding the flagged spots
  kInconsistent = 2,  // the inliers' chi-square test fails, or more than a quarter of the spots
                      // (at least 2) are outliers: the assignment or the noise model is wrong
                      // (the caller should reject the assignment and retry)
  kFailed = 3,        // too few usable spots, a prediction failed, or a singular information
};
const char* to_string(MlStatus s);

struct MlSolution {
  MlStatus status = MlStatus::kFailed;
  Rigid3 world_from_body;
  Mat6 covariance_world = Mat6::Zero();     // (J^T J)^-1 of the whitened inlier residuals
  std::vector<char> outlier;                // per observation: flagged and excluded
  std::vector<double> normalized_residual;  // per observation: whitened residual norm (sigmas)
  double chi2 = 0.0;                        // sum of the inliers' squared whitened residuals
  int dof = 0;                              // 2 x inliers - 6
  double p_value = 1.0;                     // P(chi2_dof >= chi2)
  double rms = 0.0;                         // RMS residual of the inliers in observation units
                                            // (px for image observations), per spot
  int used = 0;                             // inliers
  int iterations = 0;
};

// The ML refinement: minimises the whitened residuals of every observation (Ceres,
// Levenberg-Marquardt with dense QR and the analytic Jacobian of predict_observation, Huber
// loss at options.ml_robust_sigma), flags spots whose whitened residual fails the chi-square
// test at ml_outlier_p, re-solves without them, and reports the inliers' total chi-square
// test. Holds its buffers: solving does not grow them once a frame with the most spots has
// sized them (Ceres itself allocates its internal program inside each Solve; bounded, freed
// before solve() returns).
class MlSolver {
 public:
  MlSolver(const Rig& rig, const SolverOptions& options);
  ~MlSolver();
  MlSolver(MlSolver&&) noexcept;
  MlSolver& operator=(MlSolver&&) noexcept;
  // `initial` is the start (PM's pose, or the previous one). The result is the solver's own
  // buffer, valid until the next solve.
  const MlSolution& solve(std::span<const Observation> observations,
                          const Rigid3& initial_world_from_body);
  const SolverOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Upper tail of the chi-square distribution with `dof` degrees of freedom: P(X >= x).
double chi2_upper_tail(double x, int dof);

// TM baseline: feature points of Target::tm_points_in_body observed in world frame.
// nullopt with fewer than 3 usable points.
std::optional<Rigid3> solve_tm(const Target& target, std::span<const Vec3> points_in_world);

}  // namespace planepose
