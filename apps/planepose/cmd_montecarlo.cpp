#include <cstdio>
#include <iostream>

#include "cli.hpp"
#include "commands.hpp"
#include "montecarlo_sweep.hpp"
#include "planepose/config.hpp"
#include "planepose/report.hpp"
#include "planepose/study.hpp"

namespace planepose::app {

namespace {

void print_json(const MonteCarloResult& r) {
  const MonteCarloOptions& o = r.options;
  Json j;
  j["trials"] = o.trials;
  j["instants_per_trial"] = r.instants;
  j["trajectory"] = o.trajectory.name();
  j["seed"] = o.seed;
  j["noise_3d_mm"] = o.noise_3d_mm;
  j["noise_px"] = o.noise_px;
  j["extrinsic_deg"] = o.extrinsic_deg;
  j["extrinsic_mm"] = o.extrinsic_mm;
  j["straightness_deg"] = o.straightness_deg;
  j["tm_noise_mm"] = r.tm_noise_mm;
  if (r.has_crlb) j["crlb_rms"] = json_errors(r.crlb_rms);
  Json& methods = j["methods"] = Json::object();
  for (const MethodResult& m : r.methods) {
    Json& mj = methods[m.name] = json_error_stats(m.errors);
    if (m.has_prediction) mj["predicted_rms"] = json_errors(m.predicted_rms);
    if (m.has_covariance) {
      mj["nees_mean"] = m.nees_mean;
      mj["within_3sigma"] = json_errors(m.within_3sigma);
    }
    mj["samples"] = m.errors.samples;
    mj["failures"] = m.errors.failures;
  }
  std::cout << json_text(j) << "\n";
}

void print_row(const char* method, const char* what, const ErrorVector& e) {
  std::printf("%-7s %-10s", method, what);
  for (int k = 0; k < kNumErrorKeys; ++k) std::printf(" %10.4f", e[k]);
  std::printf("\n");
}

void print_table(const std::string& config_path, const MonteCarloResult& r) {
  const MonteCarloOptions& o = r.options;
  std::printf(
      "planepose montecarlo: %s, %d trials x %lld poses (%s motion, %.0f Hz, %.1f s), seed %llu\n",
      config_path.c_str(), o.trials, static_cast<long long>(r.instants),
      o.trajectory.name().c_str(), o.rate_hz, o.duration_s,
      static_cast<unsigned long long>(o.seed));
  std::printf(
      "perturbations: spot 3D noise %.3g mm per in-wall axis, image noise %.3g px, "
      "extrinsic %.3g deg / %.3g mm, straightness %.3g deg; TM points %.3g mm per axis\n\n",
      o.noise_3d_mm, o.noise_px, o.extrinsic_deg, o.extrinsic_mm, o.straightness_deg,
      r.tm_noise_mm);
  std::printf("%-7s %-10s", "method", "");
  for (const char* k : kErrorKeyNames) std::printf(" %10s", k);
  std::printf("\n");
  for (const MethodResult& m : r.methods) {
    print_row(m.name.c_str(), "max", m.errors.max);
    print_row("", "rms", m.errors.rms);
    if (m.has_prediction) print_row("", "pred. rms", m.predicted_rms);
    if (m.has_covariance) {
      print_row("", "in 3 sigma", m.within_3sigma);
      std::printf("%-7s NEES mean %.3f (6 when the covariance is honest)\n", "", m.nees_mean);
    }
    if (m.errors.failures > 0)
      std::printf("%-7s %lld of %lld poses INVALID\n", "",
                  static_cast<long long>(m.errors.failures),
                  static_cast<long long>(m.errors.failures + m.errors.samples));
  }
  if (r.has_crlb) print_row("CRLB", "rms", r.crlb_rms);
  std::printf("\npaper Table 2 (max, 2 mm 3D noise):\n");
  print_row("TM", "max", {0.321, 0.262, 0.272, 1.615, 1.833, 1.677});
  print_row("PM", "max", {0.112, 0.133, 0.072, 1.653, 2.095, 1.756});
  std::printf(
      "PM = eq. 26-27 centre (1/d weights), PM-LS = least-squares centre, "
      "ML = maximum likelihood from PM-LS, TM = stereo feature points (Horn); CRLB = Cramer-Rao "
      "bound of the spot noise (sqrt of the mean per-pose variance)\n");
}

}  // namespace

int cmd_montecarlo(int argc, char** argv) {
  ArgParser args("montecarlo", "planepose montecarlo --config FILE [--trials N] [--json] [...]",
                 "The paper's simulation study (section 5.1, Table 2): the vehicle follows the\n"
                 "trajectory at the given rate; each trial perturbs the measurement, and PM (the\n"
                 "paper's method, eq. 26 weights), PM-LS (least-squares disk centre) and TM (the\n"
                 "stereo feature-point baseline) estimate every pose. Reports max, RMS, mean and\n"
                 "std of the errors in pitch alpha, yaw beta, roll gamma (deg) and x, y, z (mm),\n"
                 "and the RMS predicted by first-order propagation through the same pipeline.");
  add_config_option(args, Need::kRequired);
  args.option("trials", "N", "Monte Carlo trials", "20");
  args.option("seed", "S", "random seed", "1");
  add_trajectory_option(args, "paper-5.1");
  args.option("rate", "HZ", "pose rate", "100");
  args.option("duration", "S", "length of a trial", "10");
  args.option("noise-3d-mm", "MM",
              "spot 3D noise per in-wall axis (default: config simulation.noise_3d_mm)");
  args.option("noise-px", "PX", "spot image-coordinate noise per axis, through the cameras", "0");
  args.option("extrinsic-deg", "DEG", "camera_from_wall rotation error per axis, per trial", "0");
  args.option("extrinsic-mm", "MM", "camera_from_wall translation error per axis, per trial", "0");
  args.option("straightness-deg", "DEG", "beam direction error, in and out of the fan plane", "0");
  args.flag("no-predict", "skip the first-order error propagation");
  args.flag("json", "print one JSON object on stdout instead of the table");
  add_sweep_options(args);  // --sweep: the error study of Figs. 9-11 (montecarlo_sweep.cpp)
  if (!args.parse(argc, argv, 1)) return kExitOk;
  const Config config = load_config(args.get("config"));

  MonteCarloOptions o;
  o.trials = static_cast<int>(args.get_int("trials"));
  o.seed = static_cast<uint64_t>(args.get_int("seed"));
  o.trajectory = trajectory_from_arg(args.get("trajectory"));
  o.rate_hz = args.get_double("rate");
  o.duration_s = args.get_double("duration");
  o.noise_3d_mm =
      args.has("noise-3d-mm") ? args.get_double("noise-3d-mm") : config.simulation.noise_3d_mm;
  o.noise_px = args.get_double("noise-px");
  o.extrinsic_deg = args.get_double("extrinsic-deg");
  o.extrinsic_mm = args.get_double("extrinsic-mm");
  o.straightness_deg = args.get_double("straightness-deg");
  o.predict = !args.has("no-predict");
  if (const std::string err = o.check(); !err.empty()) throw UsageError("montecarlo: " + err);
  if ((o.noise_px > 0 || o.extrinsic_deg > 0 || o.extrinsic_mm > 0) && config.rig.cameras.empty())
    throw UsageError("montecarlo: image noise and extrinsic errors need cameras in " +
                     args.get("config"));

  if (args.has("sweep")) return run_montecarlo_sweep(args, config, o);
  const MonteCarloResult r = run_montecarlo(config.rig, config.solver, o);
  if (args.has("json"))
    print_json(r);
  else
    print_table(args.get("config"), r);
  return kExitOk;
}

}  // namespace planepose::app
