#include <cmath>
#include <limits>

#include "planepose/solver.hpp"

namespace planepose {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
bool seen(const Vec3& p) {
  return !std::isnan(p.x());
}
}  // namespace

const char* to_string(SolverMethod m) {
  return m == SolverMethod::kPm ? "pm" : "ml";
}

const char* to_string(SolveReason r) {
  switch (r) {
    case SolveReason::kNone:
      return "none";
    case SolveReason::kTooFewSpots:
      return "too few spots on a disk";
    case SolveReason::kDegeneratePlane:
      return "a disk's spots do not define a plane";
    case SolveReason::kNoCenter:
      return "no disk centre (fewer than two complete beams)";
    case SolveReason::kParallelNormals:
      return "disk normals (nearly) parallel";
    case SolveReason::kBadLabel:
      return "spot label names no beam of the target";
    case SolveReason::kSingleCenter:
      return "position from one disk centre";
    case SolveReason::kNoOrientation:
      return "normal sign unresolved";
  }
  return "?";
}

const OptionChoice kSolverMethods[] = {{"pm", static_cast<int>(SolverMethod::kPm)},
                                       {"ml", static_cast<int>(SolverMethod::kMl)}};
const OptionChoice kCenterMethods[] = {
    {"paper", static_cast<int>(CenterMethod::kPaper)},
    {"least-squares", static_cast<int>(CenterMethod::kLeastSquares)}};

const OptionSection<SolverOptions>& solver_options_section() {
  using O = SolverOptions;
  static const OptionSection<O> section{
      "solver",
      {
          choice_option<O>("method", &O::method, kSolverMethods,
                           "`pm`: the intersected-planes method alone; `ml`: PM, then the "
                           "maximum-likelihood refinement of the 6-DoF pose from the associated "
                           "spots' centroids, weighted by their covariances, with a 6x6 covariance "
                           "per pose (published in `pose_t`); where ML fails or finds the spots "
                           "inconsistent, the PM pose is published without a covariance"),
          choice_option<O>("center", &O::center, kCenterMethods,
                           "disk centre: the paper's 1/d-weighted pairwise intersections (eq. "
                           "25-27) or the least-squares point of all beams"),
          option<O>("min_spots_per_disk", &O::min_spots_per_disk,
                    at_least(3, "a plane needs at least 3 spots"),
                    "fewer spots on a disk: no normal from it; at most 2 x the disk's beams",
                    "integer >= 3"),
          option<O>("min_plane_conditioning", &O::min_plane_conditioning, in_range(0, 1, "()"),
                    "sigma2 / sigma1 of a disk's spots; below: collinear"),
          option<O>("min_normals_angle_deg", &O::min_normals_angle_deg,
                    in_range(0, 90, "()", "angle"),
                    "fitted normals closer than this give no attitude; must not exceed the "
                    "largest angle between two disk planes of the target"),
          option<O>("max_plane_rms_mm", &O::max_plane_rms_mm, positive(),
                    "a disk whose spots scatter more than this off their plane is rejected"),
          option<O>("ml_max_iterations", &O::ml_max_iterations, at_least(1),
                    "ML: Levenberg-Marquardt iterations per solve (PM's start is within a few "
                    "sigma; 2-4 are used)"),
          option<O>("ml_robust_sigma", &O::ml_robust_sigma, positive(),
                    "ML: Huber loss beyond this whitened residual (sigmas of the spot's own "
                    "covariance); the final solve is plain least squares over the inliers"),
          option<O>("ml_outlier_p", &O::ml_outlier_p, in_range(0, 1, "()", "probability"),
                    "ML: a spot whose whitened residual is this unlikely (chi-square, 2 dof) is "
                    "an outlier: flagged, excluded and published unlabelled"),
          option<O>("ml_consistency_p", &O::ml_consistency_p, in_range(0, 1, "()", "probability"),
                    "ML: when the inliers' total chi-square is this unlikely (or more than a "
                    "quarter of the spots are outliers) the spots do not fit the pose and the PM "
                    "pose stands"),
      }};
  return section;
}

std::string SolverOptions::check() const {
  return check_options(solver_options_section(), *this);
}

std::optional<Vec3> normals_intersection(const Vec3& center_a, const Vec3& normal_a,
                                         const Vec3& center_b, const Vec3& normal_b) {
  const auto r =
      closest_points({center_a, normal_a.normalized()}, {center_b, normal_b.normalized()});
  if (!r) return std::nullopt;
  return r->midpoint;
}

PmSolver::PmSolver(const Target& target, const SolverOptions& options)
    : target_(target), options_(options) {
  const size_t n = target.disks.size();
  points_.resize(n);
  plus_end_.resize(n);
  minus_end_.resize(n);
  size_t max_beams = 0;
  for (size_t d = 0; d < n; ++d) {
    const size_t b = target.disks[d].beam_directions_in_body.size();
    max_beams = std::max(max_beams, b);
    points_[d].reserve(2 * b);
    plus_end_[d].assign(b, Vec3::Constant(kNaN));
    minus_end_[d].assign(b, Vec3::Constant(kNaN));
  }
  lines_.reserve(max_beams);
  line_beams_.reserve(max_beams);
  solution_.disks.resize(n);
}

SolveReason PmSolver::estimate_disk(int d, const Rigid3* prior, DiskEstimate& out) {
  const Disk& disk = target_.disks[static_cast<size_t>(d)];
  const auto& pts = points_[static_cast<size_t>(d)];
  const auto& plus = plus_end_[static_cast<size_t>(d)];
  const auto& minus = minus_end_[static_cast<size_t>(d)];
  out = DiskEstimate{};
  out.spots = static_cast<int>(pts.size());
  if (out.spots < options_.min_spots_per_disk) return SolveReason::kTooFewSpots;
  const auto fit = fit_plane_tls(pts, options_.min_plane_conditioning);
  if (!fit || fit->rms_residual > options_.max_plane_rms_mm) return SolveReason::kDegeneratePlane;
  out.plane_rms_mm = fit->rms_residual;
  Vec3 n = fit->plane.normal;

  lines_.clear();
  line_beams_.clear();
  for (size_t b = 0; b < plus.size(); ++b) {
    if (seen(plus[b]) && seen(minus[b])) {
      lines_.push_back(Line3::through(minus[b], plus[b]));  // oriented along +direction
      line_beams_.push_back(static_cast<int>(b));
    }
  }
  out.full_beams = static_cast<int>(lines_.size());

  // Orient n like the body normal: the fan's handedness n . (d_i x d_j) is rigid-invariant.
  double sign_w = 0.0, sign_m = 0.0;
  if (lines_.size() >= 2) {
    double best = -1.0;
    for (size_t i = 0; i < lines_.size(); ++i) {
      for (size_t j = i + 1; j < lines_.size(); ++j) {
        const Vec3 c = lines_[i].direction.cross(lines_[j].direction);
        if (c.norm() <= best) continue;
        best = c.norm();
        sign_w = n.dot(c);
        sign_m = disk.normal_in_body.dot(
            disk.beam_directions_in_body[static_cast<size_t>(line_beams_[i])].cross(
                disk.beam_directions_in_body[static_cast<size_t>(line_beams_[j])]));
      }
    }
  } else if (lines_.size() == 1) {
    // One complete beam: the centre lies on it, so a lone spot of another beam sits on the
    // side given by its end and direction.
    const Line3& li = lines_[0];
    const int bi = line_beams_[0];
    double best = -1.0;
    for (size_t b = 0; b < plus.size(); ++b) {
      if (static_cast<int>(b) == bi) continue;
      for (int end : {+1, -1}) {
        const Vec3& p = end > 0 ? plus[b] : minus[b];
        if (!seen(p)) continue;
        const Vec3 r = (p - li.point) - (p - li.point).dot(li.direction) * li.direction;
        const Vec3 c = li.direction.cross(r);
        if (c.norm() <= best) continue;
        best = c.norm();
        sign_w = n.dot(c);
        sign_m =
            disk.normal_in_body.dot(disk.beam_directions_in_body[static_cast<size_t>(bi)].cross(
                end * disk.beam_directions_in_body[b]));
      }
    }
  }
  if (sign_w != 0.0 && sign_m != 0.0) {
    if ((sign_w > 0) != (sign_m > 0)) n = -n;
  } else if (prior != nullptr) {
    if (n.dot(prior->rotation * disk.normal_in_body) < 0) n = -n;
  } else {
    return SolveReason::kNoOrientation;
  }
  out.has_normal = true;
  out.normal_in_world = n;

  if (lines_.size() >= 2) {
    const auto c = disk_center(lines_, options_.center);
    if (c) {
      out.has_center = true;
      out.center_in_world = *c;
    }
  }
  return SolveReason::kNone;
}

const PoseSolution& PmSolver::solve(std::span<const WorldSpot> spots, const Rigid3* prior) {
  PoseSolution& sol = solution_;
  sol.status = PoseStatus::kInvalid;
  sol.reason = SolveReason::kNone;
  sol.spots_used = 0;
  sol.disk_a = sol.disk_b = -1;
  sol.world_from_body = Rigid3::identity();
  const size_t ndisks = target_.disks.size();
  for (size_t d = 0; d < ndisks; ++d) {
    points_[d].clear();
    std::fill(plus_end_[d].begin(), plus_end_[d].end(), Vec3::Constant(kNaN));
    std::fill(minus_end_[d].begin(), minus_end_[d].end(), Vec3::Constant(kNaN));
  }
  for (const WorldSpot& s : spots) {
    const SpotLabel& l = s.label;
    if (l.disk < 0 || static_cast<size_t>(l.disk) >= ndisks || l.beam < 0 ||
        static_cast<size_t>(l.beam) >= plus_end_[static_cast<size_t>(l.disk)].size() ||
        (l.end != 1 && l.end != -1) || !s.point_in_world.allFinite()) {
      sol.reason = SolveReason::kBadLabel;
      return sol;
    }
    const size_t d = static_cast<size_t>(l.disk), b = static_cast<size_t>(l.beam);
    Vec3& slot = l.end > 0 ? plus_end_[d][b] : minus_end_[d][b];
    if (seen(slot)) {  // two spots claim one beam end: the association is wrong
      sol.reason = SolveReason::kBadLabel;
      return sol;
    }
    slot = s.point_in_world;
    points_[d].push_back(s.point_in_world);
  }

  SolveReason first_failure = SolveReason::kNone;
  for (size_t d = 0; d < ndisks; ++d) {
    const SolveReason why = estimate_disk(static_cast<int>(d), prior, sol.disks[d]);
    if (first_failure == SolveReason::kNone) first_failure = why;
  }

  // The pair of disks with normals whose body normals are furthest from parallel.
  double best = -1.0;
  for (size_t a = 0; a < ndisks; ++a) {
    if (!sol.disks[a].has_normal) continue;
    for (size_t b = a + 1; b < ndisks; ++b) {
      if (!sol.disks[b].has_normal) continue;
      const double s =
          target_.disks[a].normal_in_body.cross(target_.disks[b].normal_in_body).norm();
      if (s > best) {
        best = s;
        sol.disk_a = static_cast<int>(a);
        sol.disk_b = static_cast<int>(b);
      }
    }
  }
  if (sol.disk_a < 0) {
    sol.reason = first_failure == SolveReason::kNone ? SolveReason::kTooFewSpots : first_failure;
    return sol;
  }
  const DiskEstimate& ea = sol.disks[static_cast<size_t>(sol.disk_a)];
  const DiskEstimate& eb = sol.disks[static_cast<size_t>(sol.disk_b)];
  const Disk& da = target_.disks[static_cast<size_t>(sol.disk_a)];
  const Disk& db = target_.disks[static_cast<size_t>(sol.disk_b)];
  const Vec3 cross_w = ea.normal_in_world.cross(eb.normal_in_world);
  if (cross_w.norm() < std::sin(deg_to_rad(options_.min_normals_angle_deg))) {
    sol.reason = SolveReason::kParallelNormals;
    return sol;
  }
  // Eq. 12-16: D_w = R D_m with D = [L1 L2 B]; under noise D_w D_m^-1 is only nearly a
  // rotation, so it is projected onto SO(3).
  Mat3 d_w, d_m;
  d_w << ea.normal_in_world, eb.normal_in_world, cross_w.normalized();
  d_m << da.normal_in_body, db.normal_in_body,
      da.normal_in_body.cross(db.normal_in_body).normalized();
  sol.world_from_body.rotation = project_to_so3(d_w * d_m.inverse());
  const Mat3& r = sol.world_from_body.rotation;
  sol.spots_used = ea.spots + eb.spots;

  if (ea.has_center && eb.has_center) {
    // Eq. 17: T = X_w - R X_m with X the midpoint of the common perpendicular of the normals.
    const auto x_w = normals_intersection(ea.center_in_world, ea.normal_in_world,
                                          eb.center_in_world, eb.normal_in_world);
    const auto x_m = normals_intersection(da.center_in_body, da.normal_in_body, db.center_in_body,
                                          db.normal_in_body);
    if (x_w && x_m) {
      sol.world_from_body.translation = *x_w - r * *x_m;
      sol.status = PoseStatus::kOk;
      return sol;
    }
  }
  const DiskEstimate* with_center = ea.has_center ? &ea : eb.has_center ? &eb : nullptr;
  if (with_center == nullptr) {
    sol.reason = SolveReason::kNoCenter;
    return sol;
  }
  const Disk& dc = with_center == &ea ? da : db;
  sol.world_from_body.translation = with_center->center_in_world - r * dc.center_in_body;
  sol.status = PoseStatus::kDegraded;
  sol.reason = SolveReason::kSingleCenter;
  return sol;
}

}  // namespace planepose
