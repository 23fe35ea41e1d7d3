// What planepose writes for people and other programs (docs/cli.md `report`, issue 7): figures
// drawn by gnuplot from data files and a generated script (one helper for the accuracy report
// and the error-study sweeps), the accuracy report of a pose CSV against a truth CSV (in the
// manner of the paper's Figs. 13-15 and Table 4), the sweep's CSV and curves (Figs. 9-11), and
// the JSON helpers the commands share. Not on the live path: allocates freely, throws.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "planepose/imageio.hpp"
#include "planepose/study.hpp"
#include "planepose/sweep.hpp"

namespace planepose {

// Input that cannot give a report (poses and truth without a common instant, gnuplot missing):
// the message says what is wrong and what to do; the commands exit 2 with it.
struct ReportInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// --- JSON output (one object on stdout, or summary.json) ---

// Built as ordered_json so that the keys keep the order docs/cli.md shows; a double that is not
// finite is written as null.
using Json = nlohmann::ordered_json;

Json json_errors(const ErrorVector& e);  // {"alpha_deg":…,…,"z_mm":…}
// {"max":…,"rms":…,"mean":…,"std":…}, each a json_errors object (listen, report, montecarlo).
Json json_error_stats(const ErrorStats& s);
// One line of compact JSON, no newline. Bytes that are not UTF-8 (a file name) become U+FFFD
// instead of throwing.
std::string json_text(const Json& j);

// --- gnuplot figures ---

struct PlotSeries {
  std::string data;    // data file, relative to the output folder
  std::string using_;  // gnuplot `using` columns, e.g. "1:3" or "1:($3-$9):($3+$9)"
  std::string title;   // legend entry; empty: not in the legend
  std::string style;   // gnuplot `with` clause, e.g. "lines lw 2 lc rgb '#1f77b4'"
};

struct PlotPanel {
  std::string title, xlabel, ylabel;
  std::vector<PlotSeries> series;
  std::string settings;  // further gnuplot commands for this panel (ranges, key position)
  bool csv = false;      // the series' files are comma-separated with a header line (empty cells
                         // missing), else whitespace-separated without a header (NaN missing)
};

// One PNG: a caption over rows x cols panels, filled row by row.
struct PlotFigure {
  std::string png;      // file name in the output folder
  std::string caption;  // which figure of the paper it corresponds to, and what it shows
  int width = 1200, height = 900;
  int rows = 1, cols = 1;
  std::vector<PlotPanel> panels;
};

// The gnuplot script that draws `figures` (pngcairo when the gnuplot has it, else png; UTF-8
// text, no enhanced-text markup, so names with underscores print as they are).
std::string gnuplot_script(const std::vector<PlotFigure>& figures);

// The gnuplot executable on PATH; ReportInputError naming the Debian package when none is.
std::string find_gnuplot();

// Writes DIR/SCRIPT (gnuplot_script) and runs gnuplot on it in DIR; then checks that every
// figure's PNG is a complete PNG of its size. ReportInputError when gnuplot is missing,
// std::runtime_error (with gnuplot's exit status) when it fails.
void render_figures(const std::string& dir, const std::string& script,
                    const std::vector<PlotFigure>& figures);

// Width and height of a complete PNG file (signature, IHDR first, IEND last); nullopt when the
// file is missing, truncated or not a PNG.
std::optional<std::pair<int, int>> png_size(const std::string& path);

// --- accuracy report: a pose CSV against a truth CSV ---

enum class ReportJoin : int8_t {
  kAuto = 0,  // by seq when every pose that finds a truth of its seq agrees with it in time
              // (within the tolerance), else by nearest timestamp
  kSeq = 1,
  kTime = 2,  // nearest truth timestamp within the tolerance, each truth used once
};
const char* to_string(ReportJoin j);  // "auto", "seq", "time"

struct ReportOptions {
  ReportJoin join = ReportJoin::kAuto;
  int64_t tolerance_ns = 1'000'000;  // pose and truth instants this close are the same instant
  int histogram_bins = 40;
  bool plots = true;  // false: tables and data only (no gnuplot)
  std::string title = "planepose accuracy report";
  std::string check() const;
};

// Matched rows: indices into the pose and truth vectors.
struct PoseTruthJoin {
  ReportJoin used = ReportJoin::kSeq;            // kSeq or kTime
  std::vector<std::pair<size_t, size_t>> pairs;  // (pose, truth), in pose order
  int64_t unmatched_poses = 0;                   // poses (any status) without a truth
  int64_t missing_poses = 0;  // truths inside the poses' time span without a pose
  int64_t truth_outside = 0;  // truths before the first or after the last pose
};
// ReportInputError when no pose meets a truth.
PoseTruthJoin join_poses_truth(const std::vector<PoseRecord>& poses,
                               const std::vector<TruthRecord>& truth, const ReportOptions& options);

struct ReportSummary {
  int64_t poses = 0, ok = 0, degraded = 0, invalid = 0, truths = 0;
  PoseTruthJoin join;
  ErrorStats errors;  // estimate - truth over the matched OK poses (as `listen --truth`)
  // Poses with sigma columns among the matched OK ones, and per key the fraction of their
  // errors inside +-3 sigma; sigma_samples = 0 when the pose CSV carries none.
  int64_t sigma_samples = 0;
  ErrorVector within_3sigma{};
  double duration_s = 0.0;  // span of the matched poses' timestamps
};

// Joins and summarises (no files).
ReportSummary summarize_report(const std::vector<PoseRecord>& poses,
                               const std::vector<TruthRecord>& truth, const ReportOptions& options);

// The whole report into DIR (created): summary.csv (mean, std, RMSE, max per key), counts.csv,
// summary.json, poses.dat (the matched poses over time), histograms.dat, report.gp and the
// PNGs attitude.png, position.png (Fig. 14: measured and true over time), attitude_error.png,
// position_error.png (errors over time, +-3 sigma bands when the CSV has sigmas),
// histograms.png (Fig. 15), and index.html tying them together. `sources` names the input
// files in the index. Returns the summary.
ReportSummary write_report(const std::vector<PoseRecord>& poses,
                           const std::vector<TruthRecord>& truth, const ReportOptions& options,
                           const std::string& dir, const std::string& sources);

// The summary as the JSON object of summary.json and `report --json`.
Json report_json(const ReportSummary& s);

// --- error-study sweep output ---

// DIR/sweep_KIND.csv (one row per swept value: per method and key the Monte Carlo RMS, its
// first-order prediction and the Cramer-Rao bound where the study has them), DIR/sweep_KIND.gp
// and the PNGs sweep_KIND_attitude.png and sweep_KIND_position.png (the paper's Figs. 9-11 (a)
// and (b)); `plots` false: the CSV only. Returns the files written, CSV first.
std::vector<std::string> write_sweep(const SweepResult& sweep, const std::string& dir,
                                     bool plots = true);

// The CSV text of write_sweep (header and rows).
std::string sweep_csv(const SweepResult& sweep);

}  // namespace planepose
