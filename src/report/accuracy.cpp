// The accuracy report of a run against truth (issue 7; the paper's Figs. 13-15 and Table 4).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <sstream>

#include "planepose/report.hpp"
#include "report_internal.hpp"

namespace planepose {

namespace fs = std::filesystem;
using report_detail::number;

const char* to_string(ReportJoin j) {
  switch (j) {
    case ReportJoin::kAuto:
      return "auto";
    case ReportJoin::kSeq:
      return "seq";
    case ReportJoin::kTime:
      return "time";
  }
  return "?";
}

std::string ReportOptions::check() const {
  if (tolerance_ns < 0) return "report tolerance: expected a time >= 0";
  if (histogram_bins < 2 || histogram_bins > 1000)
    return "report histogram_bins: expected 2 to 1000 bins, found " +
           std::to_string(histogram_bins);
  return {};
}

namespace {

// Pairs by equal seq (both files have strictly increasing seq).
std::vector<std::pair<size_t, size_t>> join_by_seq(const std::vector<PoseRecord>& poses,
                                                   const std::vector<TruthRecord>& truth) {
  std::vector<std::pair<size_t, size_t>> pairs;
  size_t j = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    while (j < truth.size() && truth[j].seq < poses[i].seq) ++j;
    if (j < truth.size() && truth[j].seq == poses[i].seq) pairs.emplace_back(i, j);
  }
  return pairs;
}

// Each pose with the truth nearest in time, within the tolerance; a truth serves one pose.
std::vector<std::pair<size_t, size_t>> join_by_time(const std::vector<PoseRecord>& poses,
                                                    const std::vector<TruthRecord>& truth,
                                                    int64_t tolerance_ns) {
  std::vector<size_t> order(truth.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return truth[a].timestamp_ns < truth[b].timestamp_ns;
  });
  std::vector<char> used(truth.size(), 0);
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i < poses.size(); ++i) {
    const int64_t t = poses[i].timestamp_ns;
    const auto it = std::lower_bound(order.begin(), order.end(), t, [&](size_t a, int64_t v) {
      return truth[a].timestamp_ns < v;
    });
    size_t best = truth.size();
    int64_t best_dt = 0;
    for (auto c = it == order.begin() ? it : it - 1; c != order.end() && c <= it; ++c) {
      const int64_t dt = std::abs(truth[*c].timestamp_ns - t);
      if (!used[*c] && dt <= tolerance_ns && (best == truth.size() || dt < best_dt)) {
        best = *c;
        best_dt = dt;
      }
    }
    if (best == truth.size()) continue;
    used[best] = 1;
    pairs.emplace_back(i, best);
  }
  return pairs;
}

std::string span_text(int64_t first_ns, int64_t last_ns) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "[%.6f, %.6f] s", static_cast<double>(first_ns) / 1e9,
                static_cast<double>(last_ns) / 1e9);
  return buf;
}

std::array<double, 6> euler_position(const Rigid3& ground_from_body) {
  const Euler e = euler_from_rotation(ground_from_body.rotation);
  const Vec3& p = ground_from_body.translation;
  return {rad_to_deg(e.pitch), rad_to_deg(e.yaw), rad_to_deg(e.roll), p.x(), p.y(), p.z()};
}

}  // namespace

PoseTruthJoin join_poses_truth(const std::vector<PoseRecord>& poses,
                               const std::vector<TruthRecord>& truth,
                               const ReportOptions& options) {
  PoseTruthJoin j;
  if (options.join != ReportJoin::kTime) {
    j.pairs = join_by_seq(poses, truth);
    j.used = ReportJoin::kSeq;
    // Seq numbers of two programs (the daemon's instants, the simulator's) need not mean the
    // same instant: in auto mode they count only when their timestamps agree.
    const bool agree = std::all_of(j.pairs.begin(), j.pairs.end(), [&](const auto& p) {
      return std::abs(poses[p.first].timestamp_ns - truth[p.second].timestamp_ns) <=
             options.tolerance_ns;
    });
    if (options.join == ReportJoin::kAuto && (j.pairs.empty() || !agree)) j.pairs.clear();
  }
  if (options.join == ReportJoin::kTime || (options.join == ReportJoin::kAuto && j.pairs.empty())) {
    j.pairs = join_by_time(poses, truth, options.tolerance_ns);
    j.used = ReportJoin::kTime;
  }
  if (j.pairs.empty()) {
    std::string what = "no pose matches a truth";
    if (options.join != ReportJoin::kTime) what += " by seq";
    if (options.join != ReportJoin::kSeq)
      what += std::string(options.join == ReportJoin::kAuto ? " or" : "") +
              " by timestamp within " + number(static_cast<double>(options.tolerance_ns) / 1e6) +
              " ms";
    if (!poses.empty() && !truth.empty()) {
      auto [pmin, pmax] = std::minmax_element(
          poses.begin(), poses.end(),
          [](const PoseRecord& a, const PoseRecord& b) { return a.timestamp_ns < b.timestamp_ns; });
      auto [tmin, tmax] = std::minmax_element(truth.begin(), truth.end(),
                                              [](const TruthRecord& a, const TruthRecord& b) {
                                                return a.timestamp_ns < b.timestamp_ns;
                                              });
      what += ": poses seq " + std::to_string(poses.front().seq) + ".." +
              std::to_string(poses.back().seq) + " at " +
              span_text(pmin->timestamp_ns, pmax->timestamp_ns) + ", truth seq " +
              std::to_string(truth.front().seq) + ".." + std::to_string(truth.back().seq) + " at " +
              span_text(tmin->timestamp_ns, tmax->timestamp_ns);
    } else {
      what += poses.empty() ? ": the pose file has no rows" : ": the truth file has no rows";
    }
    throw ReportInputError(what);
  }
  j.unmatched_poses = static_cast<int64_t>(poses.size() - j.pairs.size());
  int64_t first = poses.front().timestamp_ns, last = first;
  for (const PoseRecord& p : poses) {
    first = std::min(first, p.timestamp_ns);
    last = std::max(last, p.timestamp_ns);
  }
  std::vector<char> matched(truth.size(), 0);
  for (const auto& p : j.pairs) matched[p.second] = 1;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (matched[i]) continue;
    const int64_t t = truth[i].timestamp_ns;
    if (t < first - options.tolerance_ns || t > last + options.tolerance_ns)
      ++j.truth_outside;
    else
      ++j.missing_poses;
  }
  return j;
}

ReportSummary summarize_report(const std::vector<PoseRecord>& poses,
                               const std::vector<TruthRecord>& truth,
                               const ReportOptions& options) {
  ReportSummary s;
  s.poses = static_cast<int64_t>(poses.size());
  s.truths = static_cast<int64_t>(truth.size());
  for (const PoseRecord& p : poses) {
    if (p.status == PoseStatus::kOk)
      ++s.ok;
    else if (p.status == PoseStatus::kDegraded)
      ++s.degraded;
    else
      ++s.invalid;
  }
  s.join = join_poses_truth(poses, truth, options);
  ErrorAccumulator acc;
  std::array<int64_t, kNumErrorKeys> with_sigma{}, inside{};
  int64_t first = 0, last = 0;
  bool any = false;
  for (const auto& [pi, ti] : s.join.pairs) {
    const PoseRecord& p = poses[pi];
    const int64_t t = p.timestamp_ns;
    first = any ? std::min(first, t) : t;
    last = any ? std::max(last, t) : t;
    any = true;
    if (p.status != PoseStatus::kOk) continue;
    const ErrorVector e = pose_error(p.ground_from_body, truth[ti].ground_from_body);
    acc.add(e);
    bool has_sigma = false;
    for (int k = 0; k < kNumErrorKeys; ++k) {
      if (!std::isfinite(p.sigma[k])) continue;
      has_sigma = true;
      ++with_sigma[k];
      if (std::abs(e[k]) <= 3.0 * p.sigma[k]) ++inside[k];
    }
    if (has_sigma) ++s.sigma_samples;
  }
  s.errors = acc.stats();
  for (int k = 0; k < kNumErrorKeys; ++k)
    s.within_3sigma[k] = with_sigma[k] > 0
                             ? static_cast<double>(inside[k]) / static_cast<double>(with_sigma[k])
                             : 0.0;
  s.duration_s = static_cast<double>(last - first) / 1e9;
  return s;
}

Json report_json(const ReportSummary& s) {
  Json o;
  o["poses"] = s.poses;
  o["ok"] = s.ok;
  o["degraded"] = s.degraded;
  o["invalid"] = s.invalid;
  o["truths"] = s.truths;
  o["join"] = to_string(s.join.used);
  o["matched"] = s.join.pairs.size();
  o["unmatched_poses"] = s.join.unmatched_poses;
  o["missing_poses"] = s.join.missing_poses;
  o["truth_outside"] = s.join.truth_outside;
  o["compared"] = s.errors.samples;
  o["duration_s"] = s.duration_s;
  o["errors"] = s.errors.samples > 0 ? json_error_stats(s.errors) : Json();
  o["sigma_samples"] = s.sigma_samples;
  o["within_3sigma"] = s.sigma_samples > 0 ? json_errors(s.within_3sigma) : Json();
  return o;
}

namespace {

constexpr const char* kAxisLabel[kNumErrorKeys] = {"pitch α [deg]", "yaw β [deg]", "roll γ [deg]",
                                                   "x [mm]",        "y [mm]",      "z [mm]"};
constexpr const char* kAxisName[kNumErrorKeys] = {"pitch α", "yaw β", "roll γ", "x", "y", "z"};

// poses.dat columns: 1 t [s], 2 status (0 OK, 1 DEGRADED), 3-8 truth, 9-14 measured, 15-20
// error, 21-26 sigma (NaN: none), each in the error keys' order.
std::string poses_data(const std::vector<PoseRecord>& poses, const std::vector<TruthRecord>& truth,
                       const PoseTruthJoin& join, int64_t t0) {
  std::ostringstream o;
  o << "# t_s status truth(alpha beta gamma deg, x y z mm) measured(same) error(same) "
       "sigma(same)\n";
  for (const auto& [pi, ti] : join.pairs) {
    const PoseRecord& p = poses[pi];
    if (p.status == PoseStatus::kInvalid) continue;
    const auto tv = euler_position(truth[ti].ground_from_body);
    const auto mv = euler_position(p.ground_from_body);
    const ErrorVector e = pose_error(p.ground_from_body, truth[ti].ground_from_body);
    o << number(static_cast<double>(p.timestamp_ns - t0) / 1e9) << ' '
      << (p.status == PoseStatus::kOk ? 0 : 1);
    for (double v : tv) o << ' ' << number(v);
    for (double v : mv) o << ' ' << number(v);
    for (double v : e) o << ' ' << number(v);
    for (double v : p.sigma) o << ' ' << number(v);
    o << '\n';
  }
  return o.str();
}

// histograms.dat: per key three columns (bin centre, count, normal count from mean and std).
std::string histogram_data(const std::vector<PoseRecord>& poses,
                           const std::vector<TruthRecord>& truth, const ReportSummary& s,
                           int bins) {
  std::array<std::vector<double>, kNumErrorKeys> values;
  for (const auto& [pi, ti] : s.join.pairs) {
    if (poses[pi].status != PoseStatus::kOk) continue;
    const ErrorVector e = pose_error(poses[pi].ground_from_body, truth[ti].ground_from_body);
    for (int k = 0; k < kNumErrorKeys; ++k) values[k].push_back(e[k]);
  }
  std::array<double, kNumErrorKeys> lo{}, width{};
  std::array<std::vector<int64_t>, kNumErrorKeys> counts;
  for (int k = 0; k < kNumErrorKeys; ++k) {
    counts[k].assign(static_cast<size_t>(bins), 0);
    if (values[k].empty()) continue;
    const auto [mn, mx] = std::minmax_element(values[k].begin(), values[k].end());
    double a = *mn, b = *mx;
    if (!(b > a)) {  // all equal: one bin's width around the value
      a -= 0.5e-9;
      b += 0.5e-9;
    }
    lo[k] = a;
    width[k] = (b - a) / bins;
    for (double v : values[k]) {
      const int i = std::clamp(static_cast<int>((v - a) / width[k]), 0, bins - 1);
      ++counts[k][static_cast<size_t>(i)];
    }
  }
  std::ostringstream o;
  o << "# per key (alpha beta gamma deg, x y z mm): bin_centre count normal_count\n";
  for (int i = 0; i < bins; ++i) {
    for (int k = 0; k < kNumErrorKeys; ++k) {
      const double c = lo[k] + (i + 0.5) * width[k];
      const double sd = s.errors.std[k];
      const double n = static_cast<double>(values[k].size());
      const double z = sd > 0 ? (c - s.errors.mean[k]) / sd : 0.0;
      const double normal =
          sd > 0 ? n * width[k] * std::exp(-0.5 * z * z) / (sd * std::sqrt(2.0 * M_PI)) : NAN;
      o << (k ? " " : "") << number(c) << ' ' << counts[k][static_cast<size_t>(i)] << ' '
        << number(normal);
    }
    o << '\n';
  }
  return o.str();
}

const char* kTrueStyle = "lines lw 1 lc rgb '#d62728'";
const char* kMeasuredStyle = "points pt 7 ps 0.5 lc rgb '#1f77b4'";
const char* kDegradedStyle = "points pt 6 ps 0.7 lc rgb '#ff7f0e'";

std::string col(int c) {
  return "$" + std::to_string(c);
}

// A figure for a panel title.
std::string brief(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::vector<PlotFigure> report_figures(const ReportSummary& s, bool sigma) {
  std::vector<PlotFigure> figs;
  const int half = 3;
  for (int group = 0; group < 2; ++group) {
    const bool attitude = group == 0;
    PlotFigure f;
    f.png = attitude ? "attitude.png" : "position.png";
    f.caption = std::string("Measured and true ") + (attitude ? "attitude" : "position") +
                " over time (as paper Fig. 14)";
    f.rows = 3;
    f.width = 1200;
    f.height = 1000;
    for (int k = group * half; k < group * half + half; ++k) {
      PlotPanel p;
      p.title = kAxisName[k];
      p.xlabel = "time [s]";
      p.ylabel = kAxisLabel[k];
      // The truth drawn last, thin, so that it shows through measurements that cover it.
      p.series.push_back({"poses.dat", "1:(" + col(2) + "==0 ? " + col(9 + k) + " : NaN)",
                          "measured (OK)", kMeasuredStyle});
      if (s.degraded > 0)
        p.series.push_back({"poses.dat", "1:(" + col(2) + "==1 ? " + col(9 + k) + " : NaN)",
                            "measured (DEGRADED)", kDegradedStyle});
      p.series.push_back({"poses.dat", "1:" + std::to_string(3 + k), "true", kTrueStyle});
      f.panels.push_back(p);
    }
    figs.push_back(f);
  }
  for (int group = 0; group < 2; ++group) {
    const bool attitude = group == 0;
    PlotFigure f;
    f.png = attitude ? "attitude_error.png" : "position_error.png";
    f.caption = std::string(attitude ? "Attitude" : "Position") +
                " error (measured - true) over time (as paper Fig. 13)" +
                (sigma ? ", with the poses' own ±3σ" : "");
    f.rows = 3;
    f.width = 1200;
    f.height = 1000;
    for (int k = group * half; k < group * half + half; ++k) {
      PlotPanel p;
      p.title = std::string(kAxisName[k]) + " error: RMSE " + brief(s.errors.rms[k]) +
                ", max |e| " + brief(s.errors.max[k]);
      p.xlabel = "time [s]";
      p.ylabel = std::string("error ") + kAxisLabel[k];
      if (sigma)
        p.series.push_back({"poses.dat", "1:(-3*" + col(21 + k) + "):(3*" + col(21 + k) + ")",
                            "±3σ (pose CSV)",
                            "filledcurves fs transparent solid 0.25 noborder lc rgb '#2ca02c'"});
      p.series.push_back({"poses.dat", "1:(" + col(2) + "==0 ? " + col(15 + k) + " : NaN)",
                          "error (OK)", "lines lw 1 lc rgb '#1f77b4'"});
      if (s.degraded > 0)
        p.series.push_back({"poses.dat", "1:(" + col(2) + "==1 ? " + col(15 + k) + " : NaN)",
                            "error (DEGRADED)", kDegradedStyle});
      f.panels.push_back(p);
    }
    figs.push_back(f);
  }
  PlotFigure h;
  h.png = "histograms.png";
  h.caption =
      "Error distributions of the OK poses (as paper Fig. 15), with the normal "
      "distribution of their mean and std";
  h.rows = 2;
  h.cols = 3;
  h.width = 1500;
  h.height = 900;
  for (int k = 0; k < kNumErrorKeys; ++k) {
    PlotPanel p;
    p.title = std::string(kAxisName[k]) + ": mean " + brief(s.errors.mean[k]) + ", std " +
              brief(s.errors.std[k]);
    p.xlabel = std::string("error ") + kAxisLabel[k];
    p.ylabel = "poses per bin";
    p.settings = "set boxwidth 0.9 relative\nset style fill solid 0.6 noborder\nset yrange [0:*]";
    const std::string centre = std::to_string(1 + 3 * k) + ":";
    p.series.push_back(
        {"histograms.dat", centre + std::to_string(2 + 3 * k), "errors", "boxes lc rgb '#1f77b4'"});
    p.series.push_back({"histograms.dat", centre + std::to_string(3 + 3 * k), "normal",
                        "lines lw 2 lc rgb '#d62728'"});
    h.panels.push_back(p);
  }
  figs.push_back(h);
  return figs;
}

std::string stats_rows_csv(const ReportSummary& s) {
  std::string o = "statistic";
  for (const char* k : kErrorKeyNames) {
    o += ',';
    o += k;
  }
  o += "\n";
  auto row = [&](const char* name, const ErrorVector& v) {
    o += name;
    for (double x : v) {
      o += ',';
      if (s.errors.samples > 0) o += number(x);
    }
    o += "\n";
  };
  row("mean", s.errors.mean);
  row("std", s.errors.std);
  row("rmse", s.errors.rms);
  row("max", s.errors.max);
  if (s.sigma_samples > 0) row("within_3sigma", s.within_3sigma);
  return o;
}

std::vector<std::pair<std::string, int64_t>> counts(const ReportSummary& s) {
  return {{"poses", s.poses},
          {"ok", s.ok},
          {"degraded", s.degraded},
          {"invalid", s.invalid},
          {"truths", s.truths},
          {"matched", static_cast<int64_t>(s.join.pairs.size())},
          {"unmatched_poses", s.join.unmatched_poses},
          {"missing_poses", s.join.missing_poses},
          {"truth_outside", s.join.truth_outside},
          {"compared", s.errors.samples}};
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (const char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else
      o += c;
  }
  return o;
}

std::string index_html(const ReportSummary& s, const ReportOptions& options,
                       const std::string& sources, const std::vector<PlotFigure>& figures) {
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" << html_escape(options.title)
    << "</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:1500px}"
       "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
       "text-align:right}th:first-child,td:first-child{text-align:left}img{max-width:100%}"
       "</style></head><body>\n<h1>"
    << html_escape(options.title) << "</h1>\n<p>" << html_escape(sources) << "</p>\n<p>"
    << s.join.pairs.size() << " poses matched with truth by "
    << (s.join.used == ReportJoin::kSeq
            ? "seq"
            : "nearest timestamp within " +
                  number(static_cast<double>(options.tolerance_ns) / 1e6) + " ms")
    << " over " << number(s.duration_s)
    << " s; the errors (measured - true) are those of the OK poses, as paper Table 4.</p>\n";
  o << "<h2>Summary (as paper Table 4)</h2>\n<table><tr><th></th>";
  for (const char* k : kAxisLabel) o << "<th>" << html_escape(k) << "</th>";
  o << "</tr>\n";
  auto row = [&](const char* name, const ErrorVector& v, int digits) {
    o << "<tr><td>" << name << "</td>";
    for (double x : v) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.*g", digits, x);
      o << "<td>" << (s.errors.samples > 0 ? buf : "") << "</td>";
    }
    o << "</tr>\n";
  };
  row("mean error", s.errors.mean, 4);
  row("std", s.errors.std, 4);
  row("RMSE", s.errors.rms, 4);
  row("max |error|", s.errors.max, 4);
  if (s.sigma_samples > 0) row("within ±3σ (fraction)", s.within_3sigma, 4);
  o << "</table>\n<table><tr><th>count</th><th>value</th></tr>\n";
  for (const auto& [name, v] : counts(s))
    o << "<tr><td>" << name << "</td><td>" << v << "</td></tr>\n";
  o << "</table>\n<p>Tables: <a href=\"summary.csv\">summary.csv</a>, "
       "<a href=\"counts.csv\">counts.csv</a>, <a href=\"summary.json\">summary.json</a>; data: "
       "<a href=\"poses.dat\">poses.dat</a>, <a href=\"histograms.dat\">histograms.dat</a>";
  if (!figures.empty()) o << "; figures redrawn by <code>gnuplot report.gp</code> in this folder";
  o << ".</p>\n";
  for (const PlotFigure& f : figures)
    o << "<h2>" << html_escape(f.caption) << "</h2>\n<p><img src=\"" << html_escape(f.png)
      << "\" alt=\"" << html_escape(f.caption) << "\" width=\"" << f.width << "\"></p>\n";
  if (figures.empty())
    o << "<p>No figures: "
      << (!options.plots ? "--no-plots." : "no OK pose met its truth, there are no errors to plot.")
      << "</p>\n";
  o << "</body></html>\n";
  return o.str();
}

}  // namespace

ReportSummary write_report(const std::vector<PoseRecord>& poses,
                           const std::vector<TruthRecord>& truth, const ReportOptions& options,
                           const std::string& dir, const std::string& sources) {
  if (const std::string err = options.check(); !err.empty()) throw std::invalid_argument(err);
  // Before anything is written: a missing gnuplot is the user's to fix first.
  if (options.plots) find_gnuplot();
  ReportSummary s = summarize_report(poses, truth, options);
  report_detail::make_dir(dir);
  const auto path = [&](const char* name) { return (fs::path(dir) / name).string(); };
  int64_t t0 = INT64_MAX;
  for (const auto& [pi, ti] : s.join.pairs) t0 = std::min(t0, poses[pi].timestamp_ns);
  report_detail::write_file(path("poses.dat"), poses_data(poses, truth, s.join, t0));
  report_detail::write_file(path("histograms.dat"),
                            histogram_data(poses, truth, s, options.histogram_bins));
  report_detail::write_file(path("summary.csv"), stats_rows_csv(s));
  std::string c = "count,value\n";
  for (const auto& [name, v] : counts(s)) {
    c += name;
    c += ',';
    c += std::to_string(v);
    c += '\n';
  }
  report_detail::write_file(path("counts.csv"), c);
  report_detail::write_file(path("summary.json"), json_text(report_json(s)) + "\n");
  std::vector<PlotFigure> figures;
  if (options.plots && s.errors.samples > 0) {
    figures = report_figures(s, s.sigma_samples > 0);
    render_figures(dir, "report.gp", figures);
  }
  report_detail::write_file(path("index.html"), index_html(s, options, sources, figures));
  return s;
}

}  // namespace planepose
