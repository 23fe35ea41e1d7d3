// planepose report: a run's poses against truth (docs/cli.md, issue 7) — figures in the manner of
// the paper's Figs. 13-15, a Table-4 summary and an index page.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/imageio.hpp"
#include "planepose/report.hpp"

namespace planepose::app {

namespace {

void print_summary(const ReportSummary& s, const std::string& dir) {
  std::printf(
      "report: %lld poses (%lld OK, %lld DEGRADED, %lld INVALID), %lld truths; %zu matched by "
      "%s, %lld poses without truth, %lld truths without a pose, %lld truths outside the run\n",
      static_cast<long long>(s.poses), static_cast<long long>(s.ok),
      static_cast<long long>(s.degraded), static_cast<long long>(s.invalid),
      static_cast<long long>(s.truths), s.join.pairs.size(), to_string(s.join.used),
      static_cast<long long>(s.join.unmatched_poses), static_cast<long long>(s.join.missing_poses),
      static_cast<long long>(s.join.truth_outside));
  if (s.errors.samples > 0) {
    std::printf("  errors of %lld OK poses (measured - true):\n  %-13s",
                static_cast<long long>(s.errors.samples), "");
    for (const char* k : kErrorKeyNames) std::printf(" %11s", k);
    std::printf("\n");
    auto row = [](const char* name, const ErrorVector& e) {
      std::printf("  %-13s", name);
      for (double v : e) std::printf(" %11.5f", v);
      std::printf("\n");
    };
    row("mean", s.errors.mean);
    row("std", s.errors.std);
    row("RMSE", s.errors.rms);
    row("max", s.errors.max);
    if (s.sigma_samples > 0) row("within 3 sigma", s.within_3sigma);
  } else {
    std::printf("  no OK pose met its truth: no errors to report\n");
  }
  std::printf("report: %s\n", (std::filesystem::path(dir) / "index.html").string().c_str());
}

}  // namespace

int cmd_report(int argc, char** argv) {
  ArgParser args(
      "report", "planepose report --poses CSV --truth CSV --out DIR [--join auto|seq|time] [...]",
      "A run's poses (a pose CSV, docs/formats.md, e.g. from listen --poses-csv) against truth\n"
      "(truth.csv of an image folder, or listen --truth-csv): the errors (measured - true) of\n"
      "the OK poses in pitch alpha, yaw beta, roll gamma (deg) and x, y, z (mm) as the paper's\n"
      "Table 4 (mean, std, RMSE, max |error|; with sigma columns the fraction inside +-3 sigma)\n"
      "and the pose counts, into DIR: summary.csv, counts.csv, summary.json, index.html, and\n"
      "gnuplot figures (measured and true over time, errors over time with +-3 sigma bands,\n"
      "histograms; paper Figs. 13-15) with their data files and script. Poses and truth join on\n"
      "seq when the seqs agree in time, else on the nearest timestamp within --tolerance-ms.");
  args.required("poses", "CSV", "pose CSV (seq,timestamp_ns,x_mm,...,status,reason,sigma_...)");
  args.required("truth", "CSV", "truth CSV (seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz)");
  args.required("out", "DIR", "report folder (created; files in it are replaced)");
  args.option("join", "MODE",
              "auto (seq when the seqs agree in time, else time), seq, or time (nearest "
              "timestamp)",
              "auto");
  args.option("tolerance-ms", "MS", "largest time difference of a pose and its truth", "1");
  args.option("bins", "N", "histogram bins", "40");
  args.option("title", "TEXT", "title of the index page", "planepose accuracy report");
  args.flag("no-plots", "tables and data only (no gnuplot needed)");
  args.flag("json", "print the summary as one JSON object on stdout (summary.json's)");
  if (!args.parse(argc, argv, 1)) return kExitOk;

  ReportOptions o;
  constexpr ReportJoin kJoins[] = {ReportJoin::kAuto, ReportJoin::kSeq, ReportJoin::kTime};
  o.join = kJoins[args.get_choice("join", {"auto", "seq", "time"})];
  const double tol_ms = args.get_double("tolerance-ms");
  if (!(tol_ms >= 0) || !std::isfinite(tol_ms))
    throw UsageError("report: --tolerance-ms expects a time >= 0 in ms, got " +
                     args.get("tolerance-ms"));
  o.tolerance_ns = std::llround(tol_ms * 1e6);
  o.histogram_bins = static_cast<int>(args.get_int("bins"));
  o.title = args.get("title");
  o.plots = !args.has("no-plots");
  if (const std::string err = o.check(); !err.empty()) throw UsageError("report: " + err);

  const std::string dir = args.get("out");
  ReportSummary s;
  try {
    const std::vector<PoseRecord> poses = read_pose_csv(args.get("poses"));
    const std::vector<TruthRecord> truth = read_truth_csv(args.get("truth"));
    s = write_report(poses, truth, o, dir,
                     "poses " + args.get("poses") + ", truth " + args.get("truth"));
  } catch (const ImageIoError& e) {
    throw UsageError(std::string("report: ") + e.what());
  } catch (const ReportInputError& e) {
    throw UsageError(std::string("report: ") + e.what());
  }
  if (args.has("json"))
    std::cout << json_text(report_json(s)) << "\n";
  else
    print_summary(s, dir);
  return kExitOk;
}

}  // namespace planepose::app
