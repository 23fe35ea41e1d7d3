#include "planepose/trajectory.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace planepose {

namespace {

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    out.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

constexpr const char* kColumns[] = {"seq", "timestamp_ns", "x_mm", "y_mm", "z_mm",
                                    "qw",  "qx",           "qy",   "qz"};

}  // namespace

std::optional<Trajectory> Trajectory::named(const std::string& name) {
  if (name == "paper-5.1") return Trajectory(TrajectoryKind::kPaper51);
  if (name == "paper-5.2") return Trajectory(TrajectoryKind::kPaper52);
  if (name == "static") return Trajectory(TrajectoryKind::kStatic);
  if (name == "single-axis-pitch") return Trajectory(TrajectoryKind::kPitchOnly);
  if (name == "single-axis-yaw") return Trajectory(TrajectoryKind::kYawOnly);
  if (name == "single-axis-roll") return Trajectory(TrajectoryKind::kRollOnly);
  return std::nullopt;
}

Trajectory Trajectory::from_csv(const std::string& text, const std::string& source) {
  Trajectory t(TrajectoryKind::kTable);
  t.source_ = source;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    throw TrajectoryError(source + ":" + std::to_string(line_no) + ": " + what);
  };
  bool header = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const auto cells = split_csv_line(line);
    if (!header) {
      for (size_t i = 0; i < 9; ++i) {
        if (i >= cells.size() || cells[i] != kColumns[i])
          fail(std::string(
                   "expected the header seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz; column ") +
               std::to_string(i + 1) + " is '" + (i < cells.size() ? cells[i] : "") + "'");
      }
      header = true;
      continue;
    }
    if (cells.size() < 9) fail("expected 9 columns, found " + std::to_string(cells.size()));
    double v[9];
    for (size_t i = 0; i < 9; ++i) {
      errno = 0;
      char* end = nullptr;
      v[i] = std::strtod(cells[i].c_str(), &end);
      if (cells[i].empty() || end != cells[i].c_str() + cells[i].size() || errno != 0 ||
          !std::isfinite(v[i]))
        fail(std::string("column ") + kColumns[i] + ": expected a number, found '" + cells[i] +
             "'");
    }
    const int64_t t_ns = std::strtoll(cells[1].c_str(), nullptr, 10);
    if (!t.samples_.empty() && t_ns <= t.samples_.back().t_ns)
      fail("timestamp_ns must increase from row to row");
    Quat q(v[5], v[6], v[7], v[8]);
    if (q.norm() < 1e-9) fail("quaternion qw,qx,qy,qz is zero");
    t.samples_.push_back({t_ns, Vec3(v[2], v[3], v[4]), q.normalized()});
  }
  if (!header) throw TrajectoryError(source + ": empty file (expected a header and rows)");
  if (t.samples_.empty()) throw TrajectoryError(source + ": no rows after the header");
  return t;
}

std::string Trajectory::name() const {
  switch (kind_) {
    case TrajectoryKind::kPaper51:
      return "paper-5.1";
    case TrajectoryKind::kPaper52:
      return "paper-5.2";
    case TrajectoryKind::kStatic:
      return "static";
    case TrajectoryKind::kPitchOnly:
      return "single-axis-pitch";
    case TrajectoryKind::kYawOnly:
      return "single-axis-yaw";
    case TrajectoryKind::kRollOnly:
      return "single-axis-roll";
    case TrajectoryKind::kTable:
      return source_;
  }
  return "?";
}

double Trajectory::duration_s() const {
  if (kind_ != TrajectoryKind::kTable) return 0.0;
  return static_cast<double>(samples_.back().t_ns - samples_.front().t_ns) * 1e-9;
}

Rigid3 Trajectory::ground_from_body(double t) const {
  const double w = 0.2 * kPi;
  Euler e;
  switch (kind_) {
    case TrajectoryKind::kPaper51:
      e = {deg_to_rad(10 * std::sin(w * t)), deg_to_rad(20 * std::cos(w * t)),
           deg_to_rad(10 * std::cos(w * t)), false};
      break;
    case TrajectoryKind::kPaper52:
      e = {deg_to_rad(10 * std::sin(w * t)), deg_to_rad(20 * std::cos(w * t)), deg_to_rad(0.5 * t),
           false};
      break;
    case TrajectoryKind::kStatic:
      break;
    case TrajectoryKind::kPitchOnly:
      e.pitch = deg_to_rad(10 * std::sin(w * t));
      break;
    case TrajectoryKind::kYawOnly:
      e.yaw = deg_to_rad(20 * std::cos(w * t));
      break;
    case TrajectoryKind::kRollOnly:
      e.roll = deg_to_rad(0.5 * t);
      break;
    case TrajectoryKind::kTable: {
      const double t_ns = static_cast<double>(samples_.front().t_ns) + t * 1e9;
      // The last sample at or before t (the first when t precedes them all).
      const auto after = std::upper_bound(
          samples_.begin() + 1, samples_.end(), t_ns,
          [](double t, const Sample& x) { return t < static_cast<double>(x.t_ns); });
      const size_t i = static_cast<size_t>(after - samples_.begin()) - 1;
      const Sample& a = samples_[i];
      if (i + 1 >= samples_.size() || t_ns <= static_cast<double>(a.t_ns))
        return {a.attitude.toRotationMatrix(), a.position};
      const Sample& b = samples_[i + 1];
      const double f = (t_ns - static_cast<double>(a.t_ns)) / static_cast<double>(b.t_ns - a.t_ns);
      return {a.attitude.slerp(f, b.attitude).toRotationMatrix(),
              (1 - f) * a.position + f * b.position};
    }
  }
  return {rotation_from_euler(e), Vec3::Zero()};
}

BodyRates Trajectory::rates(double t_s) const {
  // Central differences of the pose over +-h: exact to O(h²) for the smooth named motions
  // (1e-10 relative at h = 10 us), the mean over the step for a table's piecewise motion.
  constexpr double h = 1e-5;
  const Rigid3 a = ground_from_body(t_s - h), b = ground_from_body(t_s + h);
  return {log_so3(a.rotation.transpose() * b.rotation) / (2 * h),
          (b.translation - a.translation) / (2 * h)};
}

}  // namespace planepose
