// The paper's simulation study (section 5.1, Table 2, Figs. 9-11): vehicle trajectories, the
// perturbation model (spot noise in 3D or in the image, camera extrinsic error, beam
// straightness error), Monte Carlo trials of PM / PM-LS / ML / TM, the first-order error
// propagation that predicts their spread, and the Cramer-Rao bound of the spot noise through
// the rig (the yardstick of every method, and what `planepose design` predicts). Pure
// computation; the apps print the results.
#pragma once

#include "planepose/core.hpp"
#include "planepose/rig.hpp"
#include "planepose/solver.hpp"
#include "planepose/trajectory.hpp"

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace planepose {

// The six error components every study reports, in this order.
enum ErrorKey : int { kAlphaDeg = 0, kBetaDeg, kGammaDeg, kXmm, kYmm, kZmm, kNumErrorKeys };
constexpr std::array<const char*, kNumErrorKeys> kErrorKeyNames = {
    "alpha_deg", "beta_deg", "gamma_deg", "x_mm", "y_mm", "z_mm"};
using ErrorVector = std::array<double, kNumErrorKeys>;

// Estimated minus true ground_from_body: Euler angle differences (wrapped, deg) and position
// differences (mm).
ErrorVector pose_error(const Rigid3& estimate_ground_from_body,
                       const Rigid3& truth_ground_from_body);

// The ML/CRLB pose error as a 6-vector in the ground-frame perturbation convention of
// solver.hpp: log(R_est R_true^T) (rad, ground frame) and p_est - p_true (mm).
Vec6 pose_error_vector(const Rigid3& estimate_ground_from_body,
                       const Rigid3& truth_ground_from_body);

// Variances of the error keys (deg^2 for alpha, beta, gamma; mm^2 for x, y, z) that a
// ground-frame pose covariance implies at `ground_from_body` (first order: the Euler angles'
// Jacobian with respect to the left rotation perturbation). Infinite angle variances at the
// Euler singularity.
ErrorVector error_variances(const Mat6& covariance_ground, const Rigid3& ground_from_body);

// Measurement noise of the spots as the bound sees it: in-wall (per wall axis, mm) and in the
// image (per pixel axis, through the cameras). Calibration and beam errors are systematic per
// rig and not part of the bound.
struct SpotNoise {
  double noise_3d_mm = 0.0;
  double noise_px = 0.0;
};

// The noise-free observations of the spots the rig sees at a pose (every beam end on its
// wall; with noise_px > 0 only those a camera images), each with its covariance: image
// observations when the noise is in the image only, else in-wall observations with the
// in-wall noise plus the image noise carried onto the wall. Into `out` (cleared).
void nominal_observations(const Rig& rig, const Rigid3& world_from_body, const SpotNoise& noise,
                          std::vector<Observation>* out);

// Cramer-Rao bound of the error keys over a trajectory, averaged the way an RMS is: sqrt of
// the mean over the instants of the per-instant variances. `failures` counts instants where
// the pose is not observable (too few spots).
struct CrlbSummary {
  ErrorVector rms{};    // deg, mm
  ErrorVector worst{};  // largest per-instant 1-sigma
  int64_t instants = 0;
  int64_t failures = 0;
};
CrlbSummary trajectory_crlb(const Rig& rig, const Trajectory& trajectory, double rate_hz,
                            double duration_s, const SpotNoise& noise);
// The same over any set of ground_from_body poses (a motion envelope's grid).
CrlbSummary poses_crlb(const Rig& rig, std::span<const Rigid3> ground_from_body,
                       const SpotNoise& noise);

// A rig design over a motion envelope (`planepose design`): the bound above, and where each
// beam end's spot is lost: off its wall's rectangle (which edge, by how much) or on the wall
// but outside every camera's image.
enum class SpotLoss : int8_t { kXMin = 0, kXMax, kYMin, kYMax, kNoWall, kNoCamera };
const char* to_string(SpotLoss l);
struct SpotCoverage {
  SpotLabel label;
  int64_t lost = 0;  // poses of the envelope without this spot
  struct Where {
    SpotLoss loss = SpotLoss::kNoWall;
    int wall = -1;  // the wall whose plane the beam end meets (-1: none)
    int64_t poses = 0;
    double beyond_mm = 0;  // edges: the furthest the spot lands beyond the edge
  };
  std::vector<Where> where;
};
struct DesignResult {
  CrlbSummary crlb;
  int64_t poses = 0;
  int64_t all_spots_poses = 0;      // poses where every beam end's spot is seen
  std::vector<SpotCoverage> spots;  // every beam end of the target
};
DesignResult design_study(const Rig& rig, std::span<const Rigid3> ground_from_body,
                          const SpotNoise& noise);

struct MonteCarloOptions {
  int trials = 20;
  uint64_t seed = 1;
  Trajectory trajectory{TrajectoryKind::kPaper51};
  double rate_hz = 100.0;
  double duration_s = 10.0;
  double noise_3d_mm = 2.0;       // per in-wall axis of each spot (plane-constrained points)
  double noise_px = 0.0;          // per image axis of each spot, through the cameras
  double extrinsic_deg = 0.0;     // per rotation axis of each camera_from_wall, fixed per trial
  double extrinsic_mm = 0.0;      // per translation axis of each camera_from_wall
  double straightness_deg = 0.0;  // per beam, in-plane and out-of-plane, fixed per trial
  bool predict = true;            // first-order propagation alongside the trials
  std::string check() const;
  // Noise in 3D the TM baseline's feature points get: the spots' 3D noise, plus the pixel noise
  // scaled to the wall (`mm_per_px`), so that both methods see comparable measurement noise.
  double tm_noise_mm(double mm_per_px) const;
};

struct ErrorStats {
  ErrorVector max{}, rms{}, mean{}, std{};
  int64_t samples = 0;
  int64_t failures = 0;  // poses the method could not produce (INVALID)
};

// Running max |e|, RMS, mean and sample std (n - 1) of the error keys, and the failures: the
// one accumulation behind montecarlo, listen --truth and report.
class ErrorAccumulator {
 public:
  void add(const ErrorVector& e);
  void add_failure() { ++failures_; }
  ErrorStats stats() const;
  int64_t samples() const { return n_; }
  int64_t failures() const { return failures_; }

 private:
  ErrorVector sum_{}, sumsq_{}, maxabs_{};
  int64_t n_ = 0, failures_ = 0;
};

struct MethodResult {
  std::string name;  // "PM", "PM-LS", "ML", "TM"
  ErrorStats errors;
  bool has_prediction = false;
  ErrorVector predicted_rms{};
  // Methods that report a covariance per pose (ML): mean normalised estimation error squared
  // (6 when the covariance is honest) and per error key the fraction of errors inside its
  // 3-sigma bound.
  bool has_covariance = false;
  double nees_mean = 0.0;
  ErrorVector within_3sigma{};
};

struct MonteCarloResult {
  MonteCarloOptions options;
  int64_t instants = 0;      // per trial
  double tm_noise_mm = 0.0;  // what TM got
  std::vector<MethodResult> methods;
  // The Cramer-Rao bound of the spot noise (SpotNoise of the options) over the trajectory.
  bool has_crlb = false;
  ErrorVector crlb_rms{};
  // The method of that name ("PM", "ML", ...), null when the study did not run it.
  const MethodResult* find(const std::string& name) const;
  // The same, std::out_of_range when missing.
  const MethodResult& method(const std::string& name) const;
};

// Runs the study on `rig` (its target is the true and the modelled one; perturbations make the
// truth differ from the model the solvers use). Deterministic for a given options.seed.
MonteCarloResult run_montecarlo(const Rig& rig, const SolverOptions& solver,
                                const MonteCarloOptions& options);

// Mean ground sample distance of the rig's cameras at their wall (mm per pixel), at the image
// centre; 0 when the rig has no camera.
double mean_mm_per_px(const Rig& rig);

}  // namespace planepose
