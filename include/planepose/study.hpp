// The paper's simulation study (section 5.1, Table 2, Figs. 9-11): vehicle trajectories, the
// perturbation model (spot noise in 3D or in the image, camera extrinsic error, beam
// straightness error), Monte Carlo trials of PM / PM-LS / TM, and the first-order error
// propagation that predicts their spread. Pure computation; the apps print the results.
#pragma once

#include "planepose/core.hpp"
#include "planepose/rig.hpp"
#include "planepose/solver.hpp"
#include "planepose/trajectory.hpp"

#include <array>
#include <cstdint>
#include <optional>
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

struct MethodResult {
  std::string name;  // "PM", "PM-LS", "TM"
  ErrorStats errors;
  bool has_prediction = false;
  ErrorVector predicted_rms{};
};

struct MonteCarloResult {
  MonteCarloOptions options;
  int64_t instants = 0;      // per trial
  double tm_noise_mm = 0.0;  // what TM got
  std::vector<MethodResult> methods;
};

// Runs the study on `rig` (its target is the true and the modelled one; perturbations make the
// truth differ from the model the solvers use). Deterministic for a given options.seed.
MonteCarloResult run_montecarlo(const Rig& rig, const SolverOptions& solver,
                                const MonteCarloOptions& options);

// Mean ground sample distance of the rig's cameras at their wall (mm per pixel), at the image
// centre; 0 when the rig has no camera.
double mean_mm_per_px(const Rig& rig);

}  // namespace planepose
