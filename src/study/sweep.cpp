// The error-study sweeps of paper section 5.1 (Figs. 9-11) over run_montecarlo.
#include "planepose/sweep.hpp"

#include <cmath>

namespace planepose {

const char* to_string(SweepKind k) {
  switch (k) {
    case SweepKind::kNoisePx:
      return "noise-px";
    case SweepKind::kStraightness:
      return "straightness";
    case SweepKind::kExtrinsic:
      return "extrinsic";
  }
  return "?";
}

std::optional<SweepKind> parse_sweep_kind(const std::string& s) {
  for (SweepKind k : {SweepKind::kNoisePx, SweepKind::kStraightness, SweepKind::kExtrinsic})
    if (s == to_string(k)) return k;
  return std::nullopt;
}

std::string SweepOptions::check() const {
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i]) || values[i] < 0)
      return "sweep values: expected magnitudes >= 0, found " + std::to_string(values[i]);
    if (i > 0 && !(values[i] > values[i - 1]))
      return "sweep values: expected increasing magnitudes, found " +
             std::to_string(values[i - 1]) + " then " + std::to_string(values[i]);
  }
  if (!std::isfinite(extrinsic_mm_per_deg) || extrinsic_mm_per_deg < 0)
    return "sweep extrinsic_mm_per_deg: expected a number >= 0";
  return {};
}

std::vector<double> default_sweep_values(SweepKind kind) {
  const double top = kind == SweepKind::kNoisePx ? 1.0 : 0.1;
  std::vector<double> v;
  for (int i = 0; i <= 5; ++i) v.push_back(top * i / 5.0);
  return v;
}

MonteCarloOptions sweep_point_options(const MonteCarloOptions& base, const SweepOptions& sweep,
                                      double value) {
  MonteCarloOptions o = base;
  switch (sweep.kind) {
    case SweepKind::kNoisePx:
      o.noise_px = value;
      break;
    case SweepKind::kStraightness:
      o.straightness_deg = value;
      break;
    case SweepKind::kExtrinsic:
      o.extrinsic_deg = value;
      o.extrinsic_mm = value * sweep.extrinsic_mm_per_deg;
      break;
  }
  return o;
}

SweepResult run_sweep(const Rig& rig, const SolverOptions& solver, const MonteCarloOptions& base,
                      const SweepOptions& sweep,
                      const std::function<void(const SweepPoint&)>& progress) {
  SweepResult r;
  r.options = sweep;
  if (r.options.values.empty()) r.options.values = default_sweep_values(sweep.kind);
  for (double v : r.options.values) {
    SweepPoint p;
    p.value = v;
    p.result = run_montecarlo(rig, solver, sweep_point_options(base, r.options, v));
    r.points.push_back(std::move(p));
    if (progress) progress(r.points.back());
  }
  return r;
}

}  // namespace planepose
