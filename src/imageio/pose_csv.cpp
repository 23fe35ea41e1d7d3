// Pose CSV files (docs/formats.md): what `run --poses-csv` and `listen --poses-csv` write and what
// `report` reads.
#include <cmath>

#include "planepose/csv.hpp"
#include "planepose/imageio.hpp"

namespace planepose {

namespace {

using namespace csv;

constexpr const char* kPoseColumns[] = {"seq",
                                        "timestamp_ns",
                                        "x_mm",
                                        "y_mm",
                                        "z_mm",
                                        "qw",
                                        "qx",
                                        "qy",
                                        "qz",
                                        "pitch_deg",
                                        "yaw_deg",
                                        "roll_deg",
                                        "rms_px",
                                        "spots_used",
                                        "status",
                                        "reason",
                                        "sigma_pitch_deg",
                                        "sigma_yaw_deg",
                                        "sigma_roll_deg",
                                        "sigma_x_mm",
                                        "sigma_y_mm",
                                        "sigma_z_mm"};
constexpr size_t kNumPoseColumns = sizeof kPoseColumns / sizeof kPoseColumns[0];

std::string cell(double v) {
  return std::isfinite(v) ? shortest(v) : std::string();
}

}  // namespace

const std::string& pose_csv_header() {
  static const std::string header = [] {
    std::string h;
    for (size_t i = 0; i < kNumPoseColumns; ++i) {
      if (i) h += ',';
      h += kPoseColumns[i];
    }
    return h;
  }();
  return header;
}

std::string format_pose_csv_row(const PoseRecord& p) {
  std::string row = std::to_string(p.seq);
  // Appended piece by piece: GCC 12 warns (-Wrestrict, falsely) on "," + std::string.
  auto add = [&row](const std::string& s) {
    row += ',';
    row += s;
  };
  add(std::to_string(p.timestamp_ns));
  if (p.status == PoseStatus::kInvalid) {
    row += ",,,,,,,,,,";
  } else {
    const Vec3& t = p.ground_from_body.translation;
    const Quat q = p.ground_from_body.quaternion();
    const Euler e = euler_from_rotation(p.ground_from_body.rotation);
    for (double v : {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z(), rad_to_deg(e.pitch),
                     rad_to_deg(e.yaw), rad_to_deg(e.roll)})
      add(shortest(v));
  }
  add(shortest(p.rms_px));
  add(std::to_string(p.spots_used));
  add(to_string(p.status));
  add(p.reason);
  for (double s : p.sigma) add(cell(s));
  return row;
}

std::vector<PoseRecord> parse_pose_csv(const std::string& text, const std::string& source) {
  std::vector<PoseRecord> out;
  bool header = false;
  for_each_line(text, [&](int line, const std::vector<std::string>& cells) {
    auto fail = [&](const std::string& what) { throw ImageIoError(source, line, what); };
    if (!header) {
      check_header(cells, kPoseColumns, source, line);
      header = true;
      return;
    }
    if (cells.size() < kNumPoseColumns)
      fail("expected " + std::to_string(kNumPoseColumns) + " columns, found " +
           std::to_string(cells.size()));
    auto number = [&](size_t i, double* v) {
      if (!parse_double(cells[i], v))
        fail(std::string("column ") + kPoseColumns[i] + ": expected a number, found '" + cells[i] +
             "'");
    };
    PoseRecord p;
    p.line = line;
    int64_t spots = 0;
    if (!parse_int(cells[0], &p.seq) || p.seq < 0)
      fail("column seq: expected an integer >= 0, found '" + cells[0] + "'");
    if (!parse_int(cells[1], &p.timestamp_ns))
      fail("column timestamp_ns: expected an integer (ns), found '" + cells[1] + "'");
    if (cells[14] == "OK") {
      p.status = PoseStatus::kOk;
    } else if (cells[14] == "DEGRADED") {
      p.status = PoseStatus::kDegraded;
    } else if (cells[14] == "INVALID") {
      p.status = PoseStatus::kInvalid;
    } else {
      fail("column status: expected OK, DEGRADED or INVALID, found '" + cells[14] + "'");
    }
    if (p.status != PoseStatus::kInvalid) {
      double v[7];
      for (size_t i = 0; i < 7; ++i) number(i + 2, &v[i]);
      const Quat q(v[3], v[4], v[5], v[6]);
      if (q.norm() < 1e-9) fail("quaternion qw,qx,qy,qz is zero");
      p.ground_from_body.translation = Vec3(v[0], v[1], v[2]);
      p.ground_from_body.rotation = q.normalized().toRotationMatrix();
    }
    number(12, &p.rms_px);
    if (!parse_int(cells[13], &spots) || spots < 0)
      fail("column spots_used: expected an integer >= 0, found '" + cells[13] + "'");
    p.spots_used = static_cast<int>(spots);
    p.reason = cells[15];
    for (size_t i = 0; i < 6; ++i)
      if (!cells[16 + i].empty()) number(16 + i, &p.sigma[i]);
    if (!out.empty() && p.seq <= out.back().seq)
      fail("seq " + std::to_string(p.seq) + " is not after the previous row's " +
           std::to_string(out.back().seq));
    out.push_back(p);
  });
  if (!header) throw ImageIoError(source, 1, "expected the header " + pose_csv_header());
  return out;
}

std::vector<PoseRecord> read_pose_csv(const std::string& path) {
  return parse_pose_csv(read_text(path), path);
}

std::vector<TruthRecord> read_truth_csv(const std::string& path) {
  return parse_truth_csv(read_text(path), path);
}

}  // namespace planepose
