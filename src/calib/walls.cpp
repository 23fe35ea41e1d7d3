// Walls from total-station points (paper 3.1): robust TLS plane per wall, flatness, the wall
// frames and world_from_wall, and the walls' relative pose as a sanity check.
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "planepose/calib.hpp"

namespace planepose {

namespace {

std::string fmt(const char* f, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

// Deterministic RANSAC: the plane through three points with the most points within `tol`.
std::vector<int> ransac_plane(const std::vector<Vec3>& pts, double tol) {
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<size_t> pick(0, pts.size() - 1);
  std::vector<int> best;
  for (int it = 0; it < 400; ++it) {
    const Vec3 &a = pts[pick(rng)], &b = pts[pick(rng)], &c = pts[pick(rng)];
    const Vec3 n = (b - a).cross(c - a);
    if (n.norm() < 1e-9 * (b - a).squaredNorm()) continue;
    const Vec3 u = n.normalized();
    std::vector<int> in;
    for (size_t i = 0; i < pts.size(); ++i)
      if (std::abs(u.dot(pts[i] - a)) < tol) in.push_back(static_cast<int>(i));
    if (in.size() > best.size()) best = std::move(in);
  }
  return best;
}

struct RobustPlane {
  PlaneFit fit;
  std::vector<int> inliers;
  double threshold = 0;
};

std::optional<RobustPlane> robust_plane(const std::vector<Vec3>& pts, const WallsOptions& o) {
  std::vector<int> in = ransac_plane(pts, std::max(o.outlier_mm, 3.0 * o.max_flatness_mm));
  if (in.size() < 3) return std::nullopt;
  RobustPlane r;
  for (int iter = 0; iter < 5; ++iter) {
    std::vector<Vec3> sel;
    for (int i : in) sel.push_back(pts[static_cast<size_t>(i)]);
    const auto fit = fit_plane_tls(sel, 1e-3);
    if (!fit) return std::nullopt;
    r.fit = *fit;
    std::vector<double> abs_res;
    for (int i : in)
      abs_res.push_back(std::abs(fit->plane.signed_distance(pts[static_cast<size_t>(i)])));
    std::nth_element(abs_res.begin(), abs_res.begin() + abs_res.size() / 2, abs_res.end());
    const double sigma = 1.4826 * abs_res[abs_res.size() / 2];
    r.threshold = std::max(o.outlier_mm, 5.0 * sigma);
    std::vector<int> next;
    for (size_t i = 0; i < pts.size(); ++i)
      if (std::abs(fit->plane.signed_distance(pts[i])) <= r.threshold)
        next.push_back(static_cast<int>(i));
    if (next == in) break;
    in = std::move(next);
    if (in.size() < 3) return std::nullopt;
  }
  r.inliers = in;
  return r;
}

}  // namespace

std::string WallsOptions::check() const {
  if (min_points < 3) return "walls.min_points: expected an integer >= 3";
  for (const auto& [k, v] : {std::pair<const char*, double>{"min_extent_mm", min_extent_mm},
                             {"max_flatness_mm", max_flatness_mm},
                             {"outlier_mm", outlier_mm},
                             {"wrong_wall_mm", wrong_wall_mm},
                             {"max_parallel_deg", max_parallel_deg},
                             {"max_distance_mm", max_distance_mm}})
    if (auto e = check_positive("walls", k, v); !e.empty()) return e;
  if (!(min_distance_mm >= 0 && min_distance_mm < max_distance_mm))
    return "walls.min_distance_mm: expected 0 <= min_distance_mm < max_distance_mm";
  return {};
}

WallsCalibration calibrate_walls(const std::vector<WallPoint>& points,
                                 const std::vector<std::string>& wall_ids,
                                 const Vec3& origin_in_instrument, const WallsOptions& o,
                                 const std::string& source) {
  if (const std::string e = o.check(); !e.empty()) throw std::invalid_argument(e);
  std::vector<std::string> ids = wall_ids;
  if (ids.empty())
    for (const WallPoint& p : points)
      if (std::find(ids.begin(), ids.end(), p.wall) == ids.end()) ids.push_back(p.wall);
  std::string id_list;
  for (const auto& id : ids) id_list += (id_list.empty() ? "" : ", ") + id;
  std::vector<std::vector<Vec3>> pts(ids.size());
  std::vector<std::vector<int>> lines(ids.size());
  for (const WallPoint& p : points) {
    const auto it = std::find(ids.begin(), ids.end(), p.wall);
    if (it == ids.end())
      throw CalibInputError(source, p.line, "unknown wall '" + p.wall + "'",
                            "the wall column must name one of the rig's walls: " + id_list);
    const auto k = static_cast<size_t>(it - ids.begin());
    pts[k].push_back(p.position_mm);
    lines[k].push_back(p.line);
  }
  std::vector<Vec3> all;
  for (const WallPoint& p : points) all.push_back(p.position_mm);
  check_extent_mm(all, o.min_extent_mm, source, "the wall points");

  WallsCalibration out;
  std::vector<RobustPlane> planes;
  for (size_t k = 0; k < ids.size(); ++k) {
    if (static_cast<int>(pts[k].size()) < o.min_points)
      throw CalibInputError(source, 0,
                            "wall '" + ids[k] + "' has " + std::to_string(pts[k].size()) +
                                " points, expected at least " + std::to_string(o.min_points),
                            "scan more points spread over the whole wall");
    const auto rp = robust_plane(pts[k], o);
    if (!rp || static_cast<int>(rp->inliers.size()) < o.min_points)
      throw CalibInputError(source, 0,
                            "wall '" + ids[k] + "': no plane fits " + std::to_string(o.min_points) +
                                " of its points (collinear, or "
                                "too many outliers)",
                            "scan points spread in two directions over the wall");
    planes.push_back(*rp);
  }
  // A point far from its own wall but on another one was labelled with the wrong wall.
  for (size_t k = 0; k < ids.size(); ++k)
    for (size_t i = 0; i < pts[k].size(); ++i) {
      const double d = std::abs(planes[k].fit.plane.signed_distance(pts[k][i]));
      if (d <= o.wrong_wall_mm) continue;
      std::string where = "it lies near no wall plane (a mistyped coordinate?)";
      std::string fix = "correct or delete the row";
      for (size_t j = 0; j < ids.size(); ++j)
        if (j != k &&
            std::abs(planes[j].fit.plane.signed_distance(pts[k][i])) <= planes[j].threshold) {
          where = fmt("it lies %.1f mm from that plane but %.2f mm from wall '", d,
                      std::abs(planes[j].fit.plane.signed_distance(pts[k][i]))) +
                  ids[j] + "'s";
          fix = "the row belongs to wall '" + ids[j] + "': correct its wall column";
        }
      throw CalibInputError(source, lines[k][i], "point labelled wall '" + ids[k] + "': " + where,
                            fix);
    }

  const Vec3 up = Vec3::UnitZ();  // a levelled total station's vertical axis
  for (size_t k = 0; k < ids.size(); ++k) {
    const RobustPlane& rp = planes[k];
    WallFit w;
    w.id = ids[k];
    w.fit = rp.fit;
    w.points = static_cast<int>(rp.inliers.size());
    for (size_t i = 0; i < pts[k].size(); ++i)
      if (!std::binary_search(rp.inliers.begin(), rp.inliers.end(), static_cast<int>(i))) {
        w.rejected_lines.push_back(lines[k][i]);
        w.rejected_mm.push_back(rp.fit.plane.signed_distance(pts[k][i]));
      }
    // Flatness and the plane's own uncertainty from the inliers' scatter.
    Mat3 scatter = Mat3::Zero();
    double max_abs = 0;
    for (int i : rp.inliers) {
      const Vec3 q = pts[k][static_cast<size_t>(i)] - rp.fit.centroid;
      scatter += q * q.transpose();
      max_abs =
          std::max(max_abs, std::abs(rp.fit.plane.signed_distance(pts[k][static_cast<size_t>(i)])));
    }
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(scatter);
    const double n = w.points;
    const double sigma_r = rp.fit.rms_residual * std::sqrt(n / std::max(1.0, n - 3.0));
    w.flatness_rms_mm = rp.fit.rms_residual;
    w.flatness_max_mm = max_abs;
    w.normal_sigma_deg = rad_to_deg(sigma_r / std::sqrt(std::max(eig.eigenvalues()(1), 1e-12)));
    w.offset_sigma_mm = sigma_r / std::sqrt(n);

    Vec3 z = rp.fit.plane.normal;
    const Vec3 origin1 =
        k == 0 ? origin_in_instrument : out.walls[0].instrument_from_wall.translation;
    if (k == 0) {
      if (z.dot(-rp.fit.centroid) < 0) z = -z;  // into the room: towards the instrument
    } else {
      const Vec3 z1 = out.walls[0].instrument_from_wall.rotation.col(2);
      if (std::abs(z.dot(z1)) > std::cos(deg_to_rad(45.0))) {
        if (z.dot(z1) < 0) z = -z;
      } else if (z.dot(-rp.fit.centroid) < 0) {
        z = -z;
      }
    }
    const Vec3 y_raw = up - up.dot(z) * z;
    if (y_raw.norm() < std::sin(deg_to_rad(10.0)))
      throw CalibInputError(source, 0,
                            "wall '" + ids[k] +
                                "' is within 10 deg of horizontal in the "
                                "instrument frame",
                            "the instrument frame's z must be vertical (level the total station "
                            "or export its points with z up)");
    const Vec3 y = y_raw.normalized();
    const Vec3 x = y.cross(z);
    w.instrument_from_wall.rotation.col(0) = x;
    w.instrument_from_wall.rotation.col(1) = y;
    w.instrument_from_wall.rotation.col(2) = z;
    const double dist = rp.fit.plane.signed_distance(origin1);
    w.instrument_from_wall.translation = origin1 - dist * rp.fit.plane.normal;
    const Rigid3 wall_from_instrument = w.instrument_from_wall.inverse();
    bool first = true;
    for (int i : rp.inliers) {
      const Vec3 q = wall_from_instrument * pts[k][static_cast<size_t>(i)];
      if (first) {
        w.x_min_mm = w.x_max_mm = q.x();
        w.y_min_mm = w.y_max_mm = q.y();
        first = false;
      }
      w.x_min_mm = std::min(w.x_min_mm, q.x());
      w.x_max_mm = std::max(w.x_max_mm, q.x());
      w.y_min_mm = std::min(w.y_min_mm, q.y());
      w.y_max_mm = std::max(w.y_max_mm, q.y());
    }
    if (w.x_max_mm - w.x_min_mm < o.min_extent_mm || w.y_max_mm - w.y_min_mm < o.min_extent_mm)
      throw CalibInputError(
          source, 0,
          "wall '" + ids[k] + "' points span " +
              fmt("%.0f x %.0f mm in the wall plane, expected at least %.0f mm "
                  "in both directions",
                  w.x_max_mm - w.x_min_mm, w.y_max_mm - w.y_min_mm, o.min_extent_mm),
          "scan points spread in two directions over the wall (not along "
          "one line)");
    if (w.flatness_rms_mm > o.max_flatness_mm)
      out.problems.push_back("wall '" + w.id + "': flatness RMS " +
                             fmt("%.2f mm exceeds %.2f mm", w.flatness_rms_mm, o.max_flatness_mm));
    out.walls.push_back(std::move(w));
  }
  out.world_from_instrument = out.walls[0].instrument_from_wall.inverse();
  for (size_t k = 0; k < out.walls.size(); ++k) {
    out.world_from_wall.push_back(out.world_from_instrument * out.walls[k].instrument_from_wall);
    if (k == 0) continue;
    const double c = std::abs(out.walls[0].fit.plane.normal.dot(out.walls[k].fit.plane.normal));
    const double angle = rad_to_deg(std::acos(std::min(1.0, c)));
    const double dist = std::abs(out.walls[0].fit.plane.signed_distance(out.walls[k].fit.centroid));
    out.parallelism_deg.push_back(angle);
    out.distance_mm.push_back(dist);
    if (angle < 45.0) {  // facing walls: the paper's rig; check they really are
      if (angle > o.max_parallel_deg)
        out.problems.push_back(
            "walls '" + out.walls[0].id + "' and '" + out.walls[k].id +
            fmt("' are %.3f deg from parallel (limit %.3f deg)", angle, o.max_parallel_deg));
      if (dist < o.min_distance_mm || dist > o.max_distance_mm)
        out.problems.push_back("wall '" + out.walls[k].id +
                               fmt("' is %.1f mm from wall 1, outside [%.0f, %.0f] mm", dist,
                                   o.min_distance_mm, o.max_distance_mm));
    }
  }
  out.passed = out.problems.empty();
  return out;
}

}  // namespace planepose
