// Total-station CSV files of the calibration tools and their unit check.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "planepose/calib.hpp"
#include "planepose/csv.hpp"      // the project's CSV line splitter and number parsers
#include "planepose/options.hpp"  // join

namespace planepose {

namespace {

std::string compose(const std::string& source, int line, const std::string& what,
                    const std::string& fix) {
  std::string s = source;
  if (!s.empty() && line > 0) s.append(":").append(std::to_string(line));
  if (!s.empty()) s.append(": ");
  s.append(what);
  if (!fix.empty()) s.append("; ").append(fix);
  return s;
}

double cell_number(const std::vector<std::string>& cells, size_t i, const std::string& column,
                   const std::string& source, int line) {
  double v = 0;
  if (i >= cells.size() || !csv::parse_double(cells[i], &v))
    throw CalibInputError(source, line,
                          "column " + column + ": expected a number in mm, found '" +
                              (i < cells.size() ? cells[i] : "") + "'",
                          "write plain decimal numbers, one row per point");
  return v;
}

}  // namespace

CalibInputError::CalibInputError(const std::string& source, int line, const std::string& what,
                                 const std::string& fix)
    : std::runtime_error(compose(source, line, what, fix)) {}

namespace {

struct Row {
  std::string name;
  Vec3 position_mm = Vec3::Zero();
  int line = 0;
};

// Rows `NAME,x_mm,y_mm[,z_mm]` under the header `first,x_mm,y_mm[,z_mm]`; z is required when
// `z_optional` is false (0 where the column is absent).
std::vector<Row> parse_rows(const std::string& text, const std::string& source,
                            const std::string& first, bool z_optional, const std::string& layout) {
  std::vector<Row> out;
  bool header = false, has_z = false;
  csv::for_each_line(text, [&](int line, const std::vector<std::string>& cells) {
    if (!header) {
      const std::vector<std::string> xy = {first, "x_mm", "y_mm"};
      const bool ok = cells.size() >= 3 && std::equal(xy.begin(), xy.end(), cells.begin());
      has_z = ok && cells.size() >= 4 && cells[3] == "z_mm";
      if (!ok || (!z_optional && !has_z))
        throw CalibInputError(source, line,
                              "expected the header " + first +
                                  (z_optional ? ",x_mm,y_mm[,z_mm]" : ",x_mm,y_mm,z_mm") +
                                  ", found '" + join(cells, ",") + "'",
                              layout);
      header = true;
      return;
    }
    Row r;
    r.name = cells[0];
    r.line = line;
    if (r.name.empty())
      throw CalibInputError(source, line, "empty " + first, "fill the " + first + " column");
    const char* const columns[3] = {"x_mm", "y_mm", "z_mm"};
    for (int i = 0; i < (has_z ? 3 : 2); ++i)
      r.position_mm[i] = cell_number(cells, static_cast<size_t>(i + 1), columns[i], source, line);
    out.push_back(r);
  });
  if (!header) throw CalibInputError(source, 0, "empty file", "expected a header and points");
  return out;
}

}  // namespace

std::vector<SurveyedPoint> parse_points_csv(const std::string& text, const std::string& source,
                                            bool require_z) {
  std::vector<SurveyedPoint> out;
  std::set<std::string> ids;
  for (const Row& r : parse_rows(text, source, "id", !require_z,
                                 "one row per point, coordinates in millimetres")) {
    if (!ids.insert(r.name).second)
      throw CalibInputError(source, r.line, "id '" + r.name + "' appears twice",
                            "ids must be unique; remove or rename the duplicate");
    out.push_back({r.name, r.position_mm, r.line});
  }
  return out;
}

std::vector<WallPoint> parse_wall_points_csv(const std::string& text, const std::string& source) {
  std::vector<WallPoint> out;
  for (const Row& r : parse_rows(text, source, "wall", false,
                                 "one row per scanned point, instrument frame, millimetres"))
    out.push_back({r.name, r.position_mm, r.line});
  return out;
}

std::vector<KnownAttitude> parse_attitudes_csv(const std::string& text, const std::string& source) {
  std::vector<KnownAttitude> out;
  bool header = false, has_xyz = false;
  const std::vector<std::string> angles = {"seq", "alpha_deg", "beta_deg", "gamma_deg"};
  const std::vector<std::string> xyz = {"x_mm", "y_mm", "z_mm"};
  csv::for_each_line(text, [&](int line, const std::vector<std::string>& cells) {
    if (!header) {
      if (cells.size() < 4 || !std::equal(angles.begin(), angles.end(), cells.begin()))
        throw CalibInputError(source, line,
                              "expected the header seq,alpha_deg,beta_deg,gamma_deg[,x_mm,y_mm,"
                              "z_mm], found '" +
                                  join(cells, ",") + "'",
                              "one row per frame seq: the attitude device's angles in degrees");
      has_xyz = cells.size() >= 7 && std::equal(xyz.begin(), xyz.end(), cells.begin() + 4);
      header = true;
      return;
    }
    KnownAttitude a;
    a.line = line;
    if (!csv::parse_int(cells[0], &a.seq) || a.seq < 0)
      throw CalibInputError(source, line,
                            "seq: expected a whole number >= 0, found '" + cells[0] + "'",
                            "use the frame seq of frames.csv");
    if (!out.empty() && a.seq <= out.back().seq)
      throw CalibInputError(source, line, "seq " + std::to_string(a.seq) + " is not increasing",
                            "one row per seq, in order");
    double e[3];
    for (int i = 0; i < 3; ++i) {
      const auto col = static_cast<size_t>(i + 1);
      if (col >= cells.size() || !csv::parse_double(cells[col], &e[i]))
        throw CalibInputError(source, line, "column " + angles[col] + ": expected a number",
                              "angles in degrees");
    }
    a.ground_from_body.rotation =
        rotation_from_euler({deg_to_rad(e[0]), deg_to_rad(e[1]), deg_to_rad(e[2])});
    if (has_xyz) {
      const char* const columns[3] = {"x_mm", "y_mm", "z_mm"};
      for (int i = 0; i < 3; ++i)
        a.ground_from_body.translation[i] =
            cell_number(cells, static_cast<size_t>(i + 4), columns[i], source, line);
    }
    out.push_back(a);
  });
  if (!header) throw CalibInputError(source, 0, "empty file", "expected a header and attitudes");
  return out;
}

void check_extent_mm(const std::vector<Vec3>& points, double min_extent_mm,
                     const std::string& source, const std::string& what) {
  if (points.size() < 2) return;
  Vec3 lo = points[0], hi = points[0];
  for (const Vec3& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = (hi - lo).maxCoeff();
  if (extent >= min_extent_mm) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s span only %.4g (largest axis), expected at least %.4g mm",
                what.c_str(), extent, min_extent_mm);
  // A survey in metres spans a few units where millimetres span thousands.
  const bool metres = extent * 1000.0 >= min_extent_mm && extent < 1000.0;
  throw CalibInputError(source, 0, buf,
                        metres ? "these look like metres: the files must be in millimetres "
                                 "(multiply every coordinate by 1000)"
                               : "the points must spread over the surveyed area");
}

}  // namespace planepose
