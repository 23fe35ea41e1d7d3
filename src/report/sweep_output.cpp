// The error-study sweep's CSV and curves (paper Figs. 9-11).
#include <algorithm>
#include <filesystem>
#include <map>

#include "planepose/report.hpp"
#include "report_internal.hpp"

namespace planepose {

namespace fs = std::filesystem;
using report_detail::number;

namespace {

// One curve family of the CSV: a method's Monte Carlo RMS and, where the study predicts it,
// its first-order prediction.
struct MethodColumns {
  std::string name;
  bool nonzero = false;           // any RMS above round-off (TM sees no calibration or beam errors)
  bool prediction = false;        // predicted_rms at some value
  int rms_col = 0, pred_col = 0;  // 1-based CSV columns of alpha_deg
};

struct SweepLayout {
  std::vector<std::string> value_columns;
  std::vector<MethodColumns> methods;
  bool crlb = false;
  int crlb_col = 0;
  int columns = 0;
};

SweepLayout layout_of(const SweepResult& s) {
  SweepLayout l;
  l.value_columns = {s.options.kind == SweepKind::kNoisePx        ? "noise_px"
                     : s.options.kind == SweepKind::kStraightness ? "straightness_deg"
                                                                  : "extrinsic_deg"};
  if (s.options.kind == SweepKind::kExtrinsic) l.value_columns.push_back("extrinsic_mm");
  // Methods in the order the study reports them, the union over the values (ML runs only
  // where there is spot noise).
  for (const SweepPoint& p : s.points) {
    for (const MethodResult& m : p.result.methods) {
      auto it = std::find_if(l.methods.begin(), l.methods.end(),
                             [&](const MethodColumns& c) { return c.name == m.name; });
      if (it == l.methods.end()) {
        l.methods.push_back({m.name});
        it = l.methods.end() - 1;
      }
      it->prediction = it->prediction || m.has_prediction;
      // Above round-off (deg, mm): at zero error every method gives ~1e-13.
      for (double v : m.errors.rms) it->nonzero = it->nonzero || v > 1e-9;
    }
    l.crlb = l.crlb || p.result.has_crlb;
  }
  int c = static_cast<int>(l.value_columns.size()) + 1;  // after the values: trials
  for (MethodColumns& m : l.methods) {
    m.rms_col = c + 1;
    c += kNumErrorKeys;
    if (m.prediction) {
      m.pred_col = c + 1;
      c += kNumErrorKeys;
    }
  }
  if (l.crlb) {
    l.crlb_col = c + 1;
    c += kNumErrorKeys;
  }
  l.columns = c;
  return l;
}

// Appends ",CELL" (GCC 12 warns, falsely, on "," + std::string).
void add(std::string& row, const std::string& cell) {
  row += ',';
  row += cell;
}

std::string cell(bool present, double v) {
  return present ? number(v) : std::string();
}

const char* kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"};
// Marker per method: an open circle first and smaller filled ones after it, so that methods
// with equal RMS (PM and PM-LS share their attitude) both show.
const char* kMarkers[] = {"pt 6 ps 1.8", "pt 7 ps 0.9",  "pt 9 ps 1.1",
                          "pt 5 ps 0.9", "pt 13 ps 1.1", "pt 4 ps 1.4"};

}  // namespace

std::string sweep_csv(const SweepResult& s) {
  const SweepLayout l = layout_of(s);
  std::string o;
  for (const std::string& v : l.value_columns) {
    o += v;
    o += ',';
  }
  o += "trials";
  for (const MethodColumns& m : l.methods) {
    for (const char* k : kErrorKeyNames) add(o, m.name + "_rms_" + k);
    if (m.prediction)
      for (const char* k : kErrorKeyNames) add(o, m.name + "_pred_" + k);
  }
  if (l.crlb)
    for (const char* k : kErrorKeyNames) add(o, std::string("crlb_") + k);
  o += "\n";
  for (const SweepPoint& p : s.points) {
    o += number(p.value);
    if (s.options.kind == SweepKind::kExtrinsic)
      add(o, number(p.value * s.options.extrinsic_mm_per_deg));
    add(o, std::to_string(p.result.options.trials));
    for (const MethodColumns& c : l.methods) {
      const MethodResult* m = p.result.find(c.name);
      // A method with no pose at a value (all INVALID) has no RMS there either.
      const bool has = m != nullptr && m->errors.samples > 0;
      for (int k = 0; k < kNumErrorKeys; ++k) add(o, cell(has, has ? m->errors.rms[k] : 0));
      if (c.prediction)
        for (int k = 0; k < kNumErrorKeys; ++k)
          add(o, cell(m != nullptr && m->has_prediction, m != nullptr ? m->predicted_rms[k] : 0.0));
    }
    if (l.crlb)
      for (int k = 0; k < kNumErrorKeys; ++k) add(o, cell(p.result.has_crlb, p.result.crlb_rms[k]));
    o += "\n";
  }
  return o;
}

std::vector<std::string> write_sweep(const SweepResult& s, const std::string& dir, bool plots) {
  if (plots) find_gnuplot();
  report_detail::make_dir(dir);
  const std::string kind = to_string(s.options.kind);
  std::string stem = "sweep_" + kind;
  std::replace(stem.begin(), stem.end(), '-', '_');
  const std::string csv = stem + ".csv";
  std::vector<std::string> written = {(fs::path(dir) / csv).string()};
  report_detail::write_file(written[0], sweep_csv(s));
  if (!plots) return written;

  const SweepLayout l = layout_of(s);
  const char* figure = s.options.kind == SweepKind::kNoisePx        ? "9"
                       : s.options.kind == SweepKind::kStraightness ? "10"
                                                                    : "11";
  const std::string source = s.options.kind == SweepKind::kNoisePx ? "spot image positioning error"
                             : s.options.kind == SweepKind::kStraightness
                                 ? "beam straightness error"
                                 : "camera extrinsic calibration error";
  const std::string xlabel = s.options.kind == SweepKind::kNoisePx
                                 ? "spot image positioning error σ [px] per axis"
                             : s.options.kind == SweepKind::kStraightness
                                 ? "beam straightness error σ [deg], in and out of the fan plane"
                                 : "extrinsic error σ: rotation [deg] per axis (translation " +
                                       number(s.options.extrinsic_mm_per_deg) + " mm/deg)";
  const MonteCarloResult& first = s.points.front().result;
  const std::string study = std::to_string(first.options.trials) + " trials × " +
                            std::to_string(first.instants) + " poses per value, " +
                            first.options.trajectory.name() + " motion";
  static const char* kNames[kNumErrorKeys] = {"pitch α", "yaw β", "roll γ", "x", "y", "z"};
  std::vector<PlotFigure> figures;
  for (int group = 0; group < 2; ++group) {
    const bool attitude = group == 0;
    PlotFigure f;
    f.png = stem + (attitude ? "_attitude.png" : "_position.png");
    f.caption = std::string("Paper Fig. ") + figure + (attitude ? "(a)" : "(b)") + ": " +
                (attitude ? "attitude" : "position") + " error vs " + source + " (" + study +
                "): Monte Carlo RMS as points, first-order prediction as lines" +
                (l.crlb ? ", Cramér-Rao bound dashed" : "");
    f.cols = 3;
    f.width = 1500;
    f.height = 560;
    for (int k = group * 3; k < group * 3 + 3; ++k) {
      PlotPanel p;
      p.csv = true;
      p.title = kNames[k];
      p.xlabel = xlabel;
      p.ylabel = std::string("RMS error ") + kNames[k] + (attitude ? " [deg]" : " [mm]");
      p.settings = "set key top left opaque box\nset xrange [0:*]\nset yrange [0:*]";
      int colour = 0;
      for (const MethodColumns& m : l.methods) {
        const std::string marker = kMarkers[colour % 6];
        const std::string rgb = std::string("lc rgb '") + kColours[colour++ % 6] + "'";
        if (!m.nonzero) continue;
        p.series.push_back({csv, "1:" + std::to_string(m.rms_col + k), m.name + " Monte Carlo",
                            "points " + marker + " " + rgb});
        if (m.prediction)
          p.series.push_back({csv, "1:" + std::to_string(m.pred_col + k), m.name + " first-order",
                              "lines lw 2 " + rgb});
      }
      if (l.crlb)
        p.series.push_back({csv, "1:" + std::to_string(l.crlb_col + k), "Cramér-Rao bound",
                            "lines lw 2 dt 2 lc rgb '#000000'"});
      f.panels.push_back(p);
    }
    figures.push_back(f);
  }
  render_figures(dir, stem + ".gp", figures);
  written.push_back((fs::path(dir) / (stem + ".gp")).string());
  for (const PlotFigure& f : figures) written.push_back((fs::path(dir) / f.png).string());
  return written;
}

}  // namespace planepose
