// planepose montecarlo --sweep noise-px|extrinsic|straightness --out DIR: the curves of the
// paper's Figs. 9-11 with the CSV behind them.
#include "montecarlo_sweep.hpp"

#include <chrono>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "planepose/report.hpp"
#include "planepose/sweep.hpp"

namespace planepose::app {

void add_sweep_options(ArgParser& args) {
  args.option("sweep", "KIND",
              "the paper's error study: noise-px (Fig. 9, 0-1 px), straightness (Fig. 10, "
              "0-0.1 deg) or extrinsic (Fig. 11, 0-0.1 deg with 0-10 mm); one study per value, "
              "written to --out as sweep_KIND.csv and PNG curves");
  args.option("sweep-values", "LIST",
              "swept magnitudes, comma-separated and increasing (px or deg; default: six "
              "values over the paper's range)");
  args.option("out", "DIR", "folder of the sweep's CSV, gnuplot script and PNGs");
  args.flag("no-plots", "with --sweep: the CSV only (no gnuplot needed)");
}

namespace {

std::vector<double> parse_values(const ArgParser& args) {
  std::vector<double> v;
  if (!args.has("sweep-values")) return v;
  std::stringstream in(args.get("sweep-values"));
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const double d = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size())
      throw UsageError("montecarlo: --sweep-values expects comma-separated numbers, got '" +
                       args.get("sweep-values") + "'");
    v.push_back(d);
  }
  if (v.empty()) throw UsageError("montecarlo: --sweep-values lists no value");
  return v;
}

}  // namespace

int run_montecarlo_sweep(const ArgParser& args, const Config& config, MonteCarloOptions base) {
  const auto kind = parse_sweep_kind(args.get("sweep"));
  if (!kind)
    throw UsageError("montecarlo: --sweep expects noise-px, extrinsic or straightness, got '" +
                     args.get("sweep") + "'");
  if (!args.has("out")) throw UsageError("montecarlo: --sweep needs --out DIR");
  SweepOptions sweep;
  sweep.kind = *kind;
  sweep.values = parse_values(args);
  if (const std::string err = sweep.check(); !err.empty()) throw UsageError("montecarlo: " + err);
  if (!args.has("noise-3d-mm")) base.noise_3d_mm = 0.0;
  if (*kind != SweepKind::kStraightness && config.rig.cameras.empty())
    throw UsageError(std::string("montecarlo: --sweep ") + to_string(*kind) + " needs cameras in " +
                     args.get("config"));
  const bool plots = !args.has("no-plots");
  if (plots) {
    try {
      find_gnuplot();  // before minutes of study, not after
    } catch (const ReportInputError& e) {
      throw UsageError(std::string("montecarlo: ") + e.what());
    }
  }

  std::fprintf(stderr, "planepose montecarlo --sweep %s: %d trials x %.0f Hz x %.1f s per value\n",
               to_string(*kind), base.trials, base.rate_hz, base.duration_s);
  auto last = std::chrono::steady_clock::now();
  const SweepResult r = run_sweep(config.rig, config.solver, base, sweep, [&](const SweepPoint& p) {
    const auto now = std::chrono::steady_clock::now();
    std::fprintf(stderr, "  %s %g (%.1f s):", to_string(*kind), p.value,
                 std::chrono::duration<double>(now - last).count());
    last = now;
    for (const MethodResult& m : p.result.methods)
      std::fprintf(stderr, "  %s rms alpha %.4f deg z %.3f mm", m.name.c_str(),
                   m.errors.rms[kAlphaDeg], m.errors.rms[kZmm]);
    std::fprintf(stderr, "\n");
  });
  const std::vector<std::string> files = write_sweep(r, args.get("out"), plots);
  for (const std::string& f : files) std::printf("montecarlo: wrote %s\n", f.c_str());
  return kExitOk;
}

}  // namespace planepose::app
