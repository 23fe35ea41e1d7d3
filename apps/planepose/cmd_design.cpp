// planepose design: the predicted accuracy of a rig design over its motion envelope (the
// Cramer-Rao bound of the spot noise through the rig) and where its spots leave the walls.
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/config.hpp"
#include "planepose/report.hpp"
#include "planepose/study.hpp"

namespace planepose::app {

namespace {

struct Range {
  double lo = 0, hi = 0;
  bool given = false;
};

// "LO:HI" (or one value) for --alpha-deg and the like.
Range parse_range(const ArgParser& args, const std::string& name) {
  Range r;
  if (!args.has(name)) return r;
  const std::string v = args.get(name);
  const size_t colon = v.find(':');
  try {
    size_t used = 0;
    r.lo = std::stod(v.substr(0, colon), &used);
    if (used != (colon == std::string::npos ? v.size() : colon)) throw std::invalid_argument(v);
    r.hi = r.lo;
    if (colon != std::string::npos) {
      const std::string hi = v.substr(colon + 1);
      r.hi = std::stod(hi, &used);
      if (used != hi.size()) throw std::invalid_argument(v);
    }
  } catch (const std::exception&) {
    throw UsageError("design: --" + name + ": expected LO:HI (two numbers), found '" + v + "'");
  }
  if (r.hi < r.lo) throw UsageError("design: --" + name + ": expected LO <= HI, found '" + v + "'");
  r.given = true;
  return r;
}

std::string label_name(const Rig& rig, const SpotLabel& l) {
  return rig.target.disks[static_cast<size_t>(l.disk)].id + std::to_string(l.beam) +
         (l.end > 0 ? "+" : "-");
}

std::string where_text(const Rig& rig, const SpotCoverage::Where& w) {
  const std::string wall = w.wall >= 0 ? rig.walls[static_cast<size_t>(w.wall)].id : "";
  switch (w.loss) {
    case SpotLoss::kNoWall:
      return "meets no wall";
    case SpotLoss::kNoCamera:
      return "on " + wall + " outside every camera's image";
    default: {
      char buf[160];
      std::snprintf(buf, sizeof buf, "off %s beyond %s by up to %.0f mm", wall.c_str(),
                    to_string(w.loss), w.beyond_mm);
      return buf;
    }
  }
}

}  // namespace

int cmd_design(int argc, char** argv) {
  ArgParser args(
      "design",
      "planepose design --config FILE [--trajectory NAME|CSV] [--alpha-deg LO:HI ...] [--json]",
      "The predicted accuracy of a rig design before it is built: for every pose of the motion\n"
      "envelope, the Cramer-Rao bound of the spot noise through the rig (walls, cameras with\n"
      "distortion, the laser disks' beams), as 1-sigma per axis: pitch alpha, yaw beta, roll\n"
      "gamma (deg) and x, y, z (mm) of ground_from_body; RMS over the envelope (sqrt of the\n"
      "mean variance, as montecarlo's crlb_rms) and the worst pose. Then which beam ends'\n"
      "spots leave their walls (which edge, how far) or every camera's image, and for what\n"
      "fraction of the envelope. The envelope is the trajectory (default: paper-5.1 over\n"
      "simulation.duration_s at simulation.frame_rate_hz), or, when any range is given, a grid\n"
      "over the ranges (--steps values per ranged axis; unranged axes stay at 0).\n"
      "Spot noise: the centroid Cramer-Rao bound of the configured spot (simulation:\n"
      "spot_sigma_px, spot_peak_dn, background_dn, read_noise_dn, gain_dn_per_e), or\n"
      "--noise-px; --noise-3d-mm adds in-wall noise. Calibration (camera extrinsic, beam\n"
      "straightness) errors are systematic per rig and not in the bound: montecarlo\n"
      "--extrinsic-deg / --straightness-deg shows their effect.");
  add_config_option(args, Need::kRequired);
  add_trajectory_option(args, "paper-5.1");
  args.option("rate", "HZ", "trajectory sampling (default: simulation.frame_rate_hz)");
  args.option("duration", "S", "trajectory length (default: simulation.duration_s)");
  for (const char* axis : {"alpha-deg", "beta-deg", "gamma-deg", "x-mm", "y-mm", "z-mm"})
    args.option(axis, "LO:HI", std::string("envelope range of ") + axis);
  args.option("steps", "N", "grid values per ranged axis", "5");
  args.option("noise-px", "PX", "centroid noise per image axis (default: the spot's CRLB)");
  args.option("noise-3d-mm", "MM", "in-wall spot noise per axis", "0");
  args.flag("json", "print one JSON object on stdout instead of the table");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  const std::string config_path = args.get("config");
  const Config config = load_config(config_path);
  const Rig& rig = config.rig;
  const SimulationOptions& sim = config.simulation;

  SpotNoise noise;
  noise.noise_3d_mm = args.get_double("noise-3d-mm");
  if (args.has("noise-px")) {
    noise.noise_px = args.get_double("noise-px");
  } else if (!rig.cameras.empty()) {
    noise.noise_px = centroid_crlb_px(sim.spot_sigma_px, sim.spot_peak_dn, sim.background_dn,
                                      sim.read_noise_dn, sim.gain_dn_per_e);
  }
  if (noise.noise_px < 0 || noise.noise_3d_mm < 0)
    throw UsageError("design: noise levels must not be negative");
  if (!(noise.noise_px > 0 || noise.noise_3d_mm > 0))
    throw UsageError("design: no spot noise: " + config_path +
                     " has no camera; give --noise-3d-mm");
  if (noise.noise_px > 0 && rig.cameras.empty())
    throw UsageError("design: --noise-px needs cameras in " + config_path);

  // The envelope.
  const char* axes[kNumErrorKeys] = {"alpha-deg", "beta-deg", "gamma-deg", "x-mm", "y-mm", "z-mm"};
  Range ranges[kNumErrorKeys];
  bool grid = false;
  for (int k = 0; k < kNumErrorKeys; ++k) {
    ranges[k] = parse_range(args, axes[k]);
    grid = grid || ranges[k].given;
  }
  std::vector<Rigid3> poses;
  std::string envelope;
  if (grid) {
    if (args.has("trajectory")) throw UsageError("design: give --trajectory or ranges, not both");
    const long long steps = args.get_int("steps");
    if (steps < 1 || steps > 50) throw UsageError("design: --steps expects 1 to 50");
    std::vector<std::vector<double>> values(kNumErrorKeys);
    std::ostringstream env;
    for (int k = 0; k < kNumErrorKeys; ++k) {
      const Range& r = ranges[k];
      if (!r.given || r.hi == r.lo || steps == 1) {
        values[k] = {r.given ? 0.5 * (r.lo + r.hi) : 0.0};
      } else {
        for (long long i = 0; i < steps; ++i)
          values[k].push_back(r.lo + (r.hi - r.lo) * static_cast<double>(i) /
                                         static_cast<double>(steps - 1));
      }
      if (r.given) env << (env.tellp() > 0 ? ", " : "") << axes[k] << " " << r.lo << ":" << r.hi;
    }
    envelope = "grid " + env.str() + " (" + std::to_string(steps) + " values per range)";
    std::vector<size_t> idx(kNumErrorKeys, 0);
    for (;;) {
      const Euler e{deg_to_rad(values[0][idx[0]]), deg_to_rad(values[1][idx[1]]),
                    deg_to_rad(values[2][idx[2]]), false};
      poses.push_back(
          {rotation_from_euler(e), Vec3(values[3][idx[3]], values[4][idx[4]], values[5][idx[5]])});
      int k = 0;
      while (k < kNumErrorKeys && ++idx[k] == values[k].size()) idx[k++] = 0;
      if (k == kNumErrorKeys) break;
    }
  } else {
    const Trajectory traj = trajectory_from_arg(args.get("trajectory"));
    const double rate = args.has("rate") ? args.get_double("rate") : sim.frame_rate_hz;
    double duration = args.has("duration") ? args.get_double("duration") : sim.duration_s;
    if (!args.has("duration") && traj.duration_s() > 0) duration = traj.duration_s();
    if (!(rate > 0) || !(duration > 0))
      throw UsageError("design: --rate and --duration expect positive numbers");
    const int64_t n = std::max<int64_t>(1, std::llround(rate * duration));
    for (int64_t i = 0; i < n; ++i)
      poses.push_back(traj.ground_from_body(static_cast<double>(i) / rate));
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s motion, %lld poses (%.0f Hz, %.1f s)", traj.name().c_str(),
                  static_cast<long long>(n), rate, duration);
    envelope = buf;
  }

  const DesignResult d = design_study(rig, poses, noise);
  const double n = static_cast<double>(std::max<int64_t>(1, d.poses));

  if (args.has("json")) {
    Json j;
    j["config"] = config_path;
    j["poses"] = d.poses;
    j["noise_px"] = noise.noise_px;
    j["noise_3d_mm"] = noise.noise_3d_mm;
    j["crlb"]["rms"] = json_errors(d.crlb.rms);
    j["crlb"]["worst"] = json_errors(d.crlb.worst);
    j["crlb"]["unobservable"] = d.crlb.failures;
    j["spots_expected"] = rig.spots_expected();
    j["all_spots_fraction"] = static_cast<double>(d.all_spots_poses) / n;
    Json& spots = j["spots"] = Json::array();
    for (const SpotCoverage& c : d.spots) {
      if (c.lost == 0) continue;
      Json where = Json::array();
      for (const SpotCoverage::Where& w : c.where)
        where.push_back({{"loss", to_string(w.loss)},
                         {"wall", w.wall >= 0 ? rig.walls[static_cast<size_t>(w.wall)].id : ""},
                         {"fraction", static_cast<double>(w.poses) / n},
                         {"beyond_mm", w.beyond_mm}});
      spots.push_back({{"label", label_name(rig, c.label)},
                       {"lost_fraction", static_cast<double>(c.lost) / n},
                       {"where", std::move(where)}});
    }
    std::cout << json_text(j) << "\n";
    return kExitOk;
  }

  std::printf("planepose design: %s, %s\n", config_path.c_str(), envelope.c_str());
  std::printf(
      "spot noise: %.4g px per image axis%s, %.3g mm per in-wall axis\n", noise.noise_px,
      args.has("noise-px") || rig.cameras.empty() ? "" : " (centroid CRLB of the configured spot)",
      noise.noise_3d_mm);
  std::printf("\npredicted 1-sigma (Cramer-Rao bound of the spot noise):\n%-8s", "");
  for (const char* k : kErrorKeyNames) std::printf(" %10s", k);
  std::printf("\n%-8s", "rms");
  for (double v : d.crlb.rms) std::printf(" %10.4f", v);
  std::printf("\n%-8s", "worst");
  for (double v : d.crlb.worst) std::printf(" %10.4f", v);
  std::printf("\n");
  if (d.crlb.failures > 0)
    std::printf("%lld of %lld poses unobservable (too few spots for six degrees of freedom)\n",
                static_cast<long long>(d.crlb.failures), static_cast<long long>(d.poses));
  std::printf("\nspots: %d beam ends; all seen in %.1f%% of the envelope\n", rig.spots_expected(),
              100.0 * static_cast<double>(d.all_spots_poses) / n);
  for (const SpotCoverage& c : d.spots) {
    if (c.lost == 0) continue;
    std::printf("  %-6s lost in %5.1f%%:", label_name(rig, c.label).c_str(),
                100.0 * static_cast<double>(c.lost) / n);
    for (size_t i = 0; i < c.where.size(); ++i)
      std::printf("%s %s (%.1f%%)", i ? ";" : "", where_text(rig, c.where[i]).c_str(),
                  100.0 * static_cast<double>(c.where[i].poses) / n);
    std::printf("\n");
  }
  std::printf(
      "calibration errors (camera extrinsics, beam straightness) are not in the bound: see "
      "planepose montecarlo --extrinsic-deg / --straightness-deg\n");
  return kExitOk;
}

}  // namespace planepose::app
