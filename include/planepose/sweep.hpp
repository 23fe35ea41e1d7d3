// The paper's error study (section 5.1, Figs. 9-11): the Monte Carlo study of study.hpp run
// once per magnitude of one error source, so that every method's RMS (and its first-order
// prediction and the Cramer-Rao bound, where run_montecarlo reports them) can be drawn against
// that magnitude. Pure computation; report.hpp writes the CSV and the curves.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "planepose/rig.hpp"
#include "planepose/solver.hpp"
#include "planepose/study.hpp"

namespace planepose {

enum class SweepKind : int8_t {
  kNoisePx = 0,       // spot image positioning error, px per axis (Fig. 9)
  kStraightness = 1,  // beam straightness, deg in and out of the fan plane (Fig. 10)
  kExtrinsic = 2,     // camera extrinsic error, deg per rotation axis, with
                      // SweepOptions::extrinsic_mm_per_deg mm per translation axis (Fig. 11)
};
const char* to_string(SweepKind k);  // "noise-px", "straightness", "extrinsic"
std::optional<SweepKind> parse_sweep_kind(const std::string& s);

struct SweepOptions {
  SweepKind kind = SweepKind::kNoisePx;
  // Swept magnitudes (px or deg), increasing; empty: the paper's range (default_values).
  std::vector<double> values;
  // Translation error per degree of rotation error in the extrinsic sweep: the paper sweeps
  // [0, 0.1] deg together with [0, 10] mm.
  double extrinsic_mm_per_deg = 100.0;
  std::string check() const;
};

// The paper's ranges, six values from 0: [0, 1] px; [0, 0.1] deg.
std::vector<double> default_sweep_values(SweepKind kind);

// The study's options at one swept value: `base` with the swept source set to `value` (the
// other sources as in `base`).
MonteCarloOptions sweep_point_options(const MonteCarloOptions& base, const SweepOptions& sweep,
                                      double value);

struct SweepPoint {
  double value = 0.0;  // px or deg
  MonteCarloResult result;
};

struct SweepResult {
  SweepOptions options;  // values filled in
  std::vector<SweepPoint> points;
};

// Runs the study at every value with base.seed: every value draws the same standard normals
// (common random numbers), so the curves' steps are the error source's effect, not sampling
// noise. `progress` (may be empty) is called after each value.
SweepResult run_sweep(const Rig& rig, const SolverOptions& solver, const MonteCarloOptions& base,
                      const SweepOptions& sweep,
                      const std::function<void(const SweepPoint&)>& progress = {});

}  // namespace planepose
