// Re-acquisition from the spot pattern alone. Every detection goes back onto its wall; any two
// points on different walls may be one beam; beams of one disk are coplanar lines through one
// centre, so fans are found by hypothesise-and-verify over pairs of nearly intersecting lines.
// A fan's beams are named from their angles in its plane against each model disk's (up to a
// rotation in the plane and a reflection), each naming is solved for a pose, and the pose is
// verified by the tracking step over all detections. Generic over disks, beams, walls and
// cameras: nothing here knows the default rig.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "associator_impl.hpp"

namespace planepose {

namespace {

// Fans kept for labelling, best first: the true ones rank at the top, the rest are chance
// crossings of lines from different disks or distractors.
constexpr int kExtraFans = 6;
// Two hypotheses whose poses are this close verify to the same result: one tracking step.
constexpr double kSamePoseRad = 0.2 * kRadPerDeg;
constexpr double kSamePoseMm = 10.0;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Candidate points kept per wall, per beam end of the target (all walls' ends together).
constexpr int kPointsPerSpot = 2;

// Angle wrapped into (-pi/2, pi/2]: the difference of two undirected lines.
double wrap_half(double a) {
  a = std::remainder(a, kPi);
  return a <= -kPi / 2 ? a + kPi : a;
}

double pose_distance_rad(const Rigid3& a, const Rigid3& b) {
  return log_so3(a.rotation * b.rotation.transpose()).norm();
}

}  // namespace

// --- fans ---

void Associator::Impl::find_fans() {
  const double tol = options.fan_tolerance_mm;
  lines.clear();
  for (size_t i = 0; i < points.size(); ++i)
    for (size_t j = i + 1; j < points.size(); ++j) {
      if (points[i].wall == points[j].wall) continue;
      BeamLine l;
      l.a = static_cast<int>(i);
      l.b = static_cast<int>(j);
      const Vec3 d = points[j].point - points[i].point;
      l.length = d.norm();
      if (!(l.length > tol)) continue;
      l.direction = d / l.length;
      lines.push_back(l);
    }
  const size_t nl = lines.size();
  pair_covered.assign(nl * nl, 0);
  fan_count = 0;

  // Distance of line k from a centre and of its points from a plane; infinite when the centre
  // does not lie between its two wall points (a beam leaves its disk both ways).
  const auto line_error = [&](size_t k, const Vec3& c, const Vec3& n) {
    const BeamLine& l = lines[k];
    const Vec3& pa = points[static_cast<size_t>(l.a)].point;
    const Vec3& pb = points[static_cast<size_t>(l.b)].point;
    const double t = (c - pa).dot(l.direction);
    if (t <= 0.0 || t >= l.length) return kInf;
    const double off_line = ((c - pa) - t * l.direction).norm();
    return std::max({off_line, std::abs(n.dot(pa - c)), std::abs(n.dot(pb - c))});
  };

  for (size_t i = 0; i < nl; ++i) {
    for (size_t j = i + 1; j < nl; ++j) {
      if (pair_covered[i * nl + j]) continue;
      const BeamLine& li = lines[i];
      const BeamLine& lj = lines[j];
      if (li.a == lj.a || li.a == lj.b || li.b == lj.a || li.b == lj.b) continue;
      const auto r =
          closest_points({points[static_cast<size_t>(li.a)].point, li.direction},
                         {points[static_cast<size_t>(lj.a)].point, lj.direction}, min_beam_sin);
      if (!r || r->distance > tol) continue;
      Vec3 c = r->midpoint;
      Vec3 n = li.direction.cross(lj.direction).normalized();
      if (line_error(i, c, n) > tol || line_error(j, c, n) > tol) continue;

      if (static_cast<size_t>(fan_count) == fans.size()) fans.emplace_back();
      Fan& fan = fans[static_cast<size_t>(fan_count)];
      bool ok = true;
      // Grow from the seed, refit centre and plane to the support, and grow once more.
      for (int round = 0; round < 2 && ok; ++round) {
        support.clear();
        for (size_t k = 0; k < nl; ++k) {
          double e = line_error(k, c, n);
          if (round == 0 && (k == i || k == j)) e = -1.0;  // the seed stays in
          if (e <= tol) support.push_back({e, static_cast<int>(k)});
        }
        std::sort(support.begin(), support.end());
        point_used.assign(points.size(), 0);
        fan.lines.clear();
        fan.error_mm = 0.0;
        for (const auto& [e, k] : support) {
          const BeamLine& l = lines[static_cast<size_t>(k)];
          if (point_used[static_cast<size_t>(l.a)] || point_used[static_cast<size_t>(l.b)])
            continue;  // each spot belongs to one beam
          point_used[static_cast<size_t>(l.a)] = point_used[static_cast<size_t>(l.b)] = 1;
          fan.lines.push_back(k);
          fan.error_mm = std::max(fan.error_mm, e);
        }
        if (fan.lines.size() < 2) {
          ok = false;
          break;
        }
        fit_lines.clear();
        fit_points.clear();
        for (int k : fan.lines) {
          const BeamLine& l = lines[static_cast<size_t>(k)];
          fit_lines.push_back({points[static_cast<size_t>(l.a)].point, l.direction});
          fit_points.push_back(points[static_cast<size_t>(l.a)].point);
          fit_points.push_back(points[static_cast<size_t>(l.b)].point);
        }
        const auto centre = disk_center(fit_lines, CenterMethod::kLeastSquares);
        const auto plane = fit_plane_tls(fit_points, 1e-6);
        if (!centre || !plane) {
          ok = false;
          break;
        }
        c = *centre;
        n = plane->plane.normal;
      }
      if (!ok) continue;
      // Final support with the refit model, then the spots seen at one end only.
      std::sort(fan.lines.begin(), fan.lines.end());
      bool duplicate = false;
      for (int f = 0; f < fan_count && !duplicate; ++f)
        duplicate = fans[static_cast<size_t>(f)].lines == fan.lines;
      if (duplicate) continue;
      fan.center = c;
      fan.normal = n;
      fan.singles.clear();
      for (size_t p = 0; p < points.size(); ++p)
        if (!point_used[p] && std::abs(n.dot(points[p].point - c)) <= tol)
          fan.singles.push_back(static_cast<int>(p));
      for (size_t x = 0; x < fan.lines.size(); ++x)
        for (size_t y = 0; y < fan.lines.size(); ++y)
          pair_covered[static_cast<size_t>(fan.lines[x]) * nl + static_cast<size_t>(fan.lines[y])] =
              1;
      ++fan_count;
    }
  }

  // Spots of one fan can be re-paired into lines through another common point: on parallel
  // walls, evenly spaced beams i and i+1 give such lines, all in the fan's plane. A fan whose
  // spots all belong to a fan with more lines is such a re-pairing: it goes.
  int kept = 0;
  for (int f = 0; f < fan_count; ++f) {
    const Fan& fan = fans[static_cast<size_t>(f)];
    bool dominated = false;
    for (int g = 0; g < fan_count && !dominated; ++g) {
      const Fan& other = fans[static_cast<size_t>(g)];
      if (other.lines.size() <= fan.lines.size()) continue;
      point_used.assign(points.size(), 0);
      for (int k : other.lines)
        point_used[static_cast<size_t>(lines[static_cast<size_t>(k)].a)] =
            point_used[static_cast<size_t>(lines[static_cast<size_t>(k)].b)] = 1;
      dominated = true;
      for (int k : fan.lines)
        dominated = dominated && point_used[static_cast<size_t>(lines[static_cast<size_t>(k)].a)] &&
                    point_used[static_cast<size_t>(lines[static_cast<size_t>(k)].b)];
    }
    if (dominated) continue;
    if (kept != f) std::swap(fans[static_cast<size_t>(kept)], fans[static_cast<size_t>(f)]);
    ++kept;
  }
  fan_count = kept;
}

// The fan search costs the square of the candidate lines, each the product of two walls'
// points: a glare frame with hundreds of blobs would take seconds. Each wall keeps at most a
// few times the spots the target can leave on it, the best by signal-to-noise ratio.
void Associator::Impl::limit_points() {
  const size_t cap = static_cast<size_t>(kPointsPerSpot * std::max(1, slots));
  for (size_t w = 0; w < rig.walls.size(); ++w) {
    order.clear();
    for (size_t p = 0; p < points.size(); ++p)
      if (points[p].wall == static_cast<int>(w)) order.push_back(static_cast<int>(p));
    if (order.size() <= cap) continue;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return point_snr[static_cast<size_t>(a)] > point_snr[static_cast<size_t>(b)];
    });
    for (size_t k = cap; k < order.size(); ++k) points[static_cast<size_t>(order[k])].wall = -1;
  }
  size_t kept = 0;
  for (size_t p = 0; p < points.size(); ++p)
    if (points[p].wall >= 0) points[kept++] = points[p];
  points.resize(kept);
}

// --- labelling ---

void Associator::Impl::label_fan(int f, int d) {
  const Fan& fan = fans[static_cast<size_t>(f)];
  const DiskModel& model = disk_models[static_cast<size_t>(d)];
  const Vec3 e1 = in_plane(lines[static_cast<size_t>(fan.lines.front())].direction, fan.normal);
  const Vec3 e2 = fan.normal.cross(e1);
  const size_t nb = model.angles.size();
  const double tol = deg_to_rad(options.fan_angle_tolerance_deg);

  theta.clear();
  for (int k : fan.lines) {
    const Vec3& u = lines[static_cast<size_t>(k)].direction;
    theta.push_back(std::atan2(u.dot(e2), u.dot(e1)));
  }
  psi.clear();
  psi_tol.clear();
  for (int p : fan.singles) {
    const Vec3 v = points[static_cast<size_t>(p)].point - fan.center;
    psi.push_back(std::atan2(v.dot(e2), v.dot(e1)));
    // The centre is known to fan_tolerance_mm: so is a lone spot's direction from it.
    psi_tol.push_back(tol + options.fan_tolerance_mm / std::max(v.norm(), 1.0));
  }

  // Lines to beams (and then singles to the beams left) for one (reflection, offset mod pi):
  // greedy on the residual, one to one. Returns the lines matched.
  const auto match = [&](int s, double o) {
    line_beam.assign(theta.size(), -1);
    single_beam.assign(psi.size(), -1);
    beam_taken.assign(nb, 0);
    int matched = 0;
    for (;;) {
      double best = tol;
      int bi = -1, bk = -1;
      for (size_t i = 0; i < theta.size(); ++i) {
        if (line_beam[i] >= 0) continue;
        for (size_t k = 0; k < nb; ++k) {
          if (beam_taken[k]) continue;
          const double r = std::abs(wrap_half(theta[i] - s * model.angles[k] - o));
          if (r <= best) {
            best = r;
            bi = static_cast<int>(i);
            bk = static_cast<int>(k);
          }
        }
      }
      if (bi < 0) break;
      line_beam[static_cast<size_t>(bi)] = bk;
      beam_taken[static_cast<size_t>(bk)] = 1;
      ++matched;
    }
    for (size_t j = 0; j < psi.size(); ++j) {
      double best = psi_tol[j];
      int bk = -1;
      for (size_t k = 0; k < nb; ++k) {
        if (beam_taken[k]) continue;
        const double r = std::abs(wrap_half(psi[j] - s * model.angles[k] - o));
        if (r <= best) {
          best = r;
          bk = static_cast<int>(k);
        }
      }
      if (bk < 0) continue;
      single_beam[j] = bk;
      beam_taken[static_cast<size_t>(bk)] = 1;
    }
    return matched;
  };

  // Offsets that put some line on some beam; keep those matching the most lines.
  offsets.clear();
  int most = 2;  // a rotation in the plane needs two lines to be pinned
  for (int s : {+1, -1}) {
    for (size_t i = 0; i < theta.size(); ++i) {
      for (size_t k = 0; k < nb; ++k) {
        double o = wrap_half(theta[i] - s * model.angles[k]);
        if (match(s, o) < most) continue;
        // Refine the offset on the matched lines and match again.
        double sum = 0.0;
        int n = 0;
        for (size_t x = 0; x < theta.size(); ++x)
          if (line_beam[x] >= 0) {
            sum += wrap_half(theta[x] - s * model.angles[static_cast<size_t>(line_beam[x])] - o);
            ++n;
          }
        o = wrap_half(o + sum / n);
        const int m = match(s, o);
        if (m < most) continue;
        if (m > most) {
          most = m;
          offsets.clear();
        }
        bool seen = false;
        for (const auto& [s2, o2] : offsets)
          seen = seen || (s2 == s && std::abs(wrap_half(o2 - o)) < tol);
        if (!seen) offsets.push_back({s, o});
      }
    }
  }

  // Each offset mod pi is two rotations in the plane: they differ in which end of every beam
  // meets which wall.
  // Not a structured binding: clang 14 (the fuzz build) cannot capture one in the lambda below.
  for (const auto& offset : offsets) {
    const int s = offset.first;
    const double o = offset.second;
    match(s, o);
    for (double turn : {0.0, kPi}) {
      if (static_cast<size_t>(labelling_count) == labellings.size()) labellings.emplace_back();
      FanLabelling& l = labellings[static_cast<size_t>(labelling_count++)];
      l.fan = f;
      l.disk = d;
      l.reflection = s;
      l.offset = std::remainder(o + turn, 2.0 * kPi);
      l.matched_lines = 0;
      l.spots.clear();
      const auto world_dir = [&](int k) {
        const double a = s * model.angles[static_cast<size_t>(k)] + l.offset;
        return Vec3(std::cos(a) * e1 + std::sin(a) * e2);
      };
      for (size_t i = 0; i < theta.size(); ++i) {
        const int k = line_beam[i];
        if (k < 0) continue;
        const BeamLine& bl = lines[static_cast<size_t>(fan.lines[i])];
        const int end_b = world_dir(k).dot(bl.direction) > 0 ? +1 : -1;
        const DetectionOnWall& pa = points[static_cast<size_t>(bl.a)];
        const DetectionOnWall& pb = points[static_cast<size_t>(bl.b)];
        l.spots.push_back({{d, k, -end_b}, pa.wall, pa.point});
        l.spots.push_back({{d, k, end_b}, pb.wall, pb.point});
        ++l.matched_lines;
      }
      for (size_t j = 0; j < psi.size(); ++j) {
        const int k = single_beam[j];
        if (k < 0) continue;
        const DetectionOnWall& p = points[static_cast<size_t>(fan.singles[j])];
        const int end = world_dir(k).dot(p.point - fan.center) > 0 ? +1 : -1;
        l.spots.push_back({{d, k, end}, p.wall, p.point});
      }
      l.matched = static_cast<int>(l.spots.size());
      l.e1 = e1;
      l.e2 = e2;
    }
  }
}

// The pose one labelled fan fixes by itself: its plane, its centre and the rotation in the
// plane that its beams' angles give.
bool Associator::Impl::pose_from_fan(const FanLabelling& l, Rigid3* world_from_body) const {
  const Fan& fan = fans[static_cast<size_t>(l.fan)];
  const DiskModel& model = disk_models[static_cast<size_t>(l.disk)];
  const auto dir = [&](double a) { return Vec3(std::cos(a) * l.e1 + std::sin(a) * l.e2); };
  Mat3 world, body;
  world << dir(l.offset), dir(l.offset + l.reflection * kPi / 2), l.reflection * fan.normal;
  body << model.b1, model.b2, model.normal;
  world_from_body->rotation = project_to_so3(world * body.transpose());
  world_from_body->translation =
      fan.center -
      world_from_body->rotation * rig.target.disks[static_cast<size_t>(l.disk)].center_in_body;
  return world_from_body->translation.allFinite();
}

// --- the search ---

AssociationStatus Associator::reacquire(std::span<const DetectionResult> per_camera,
                                        const Rigid3& prior_world_from_body,
                                        AssociationResult* out) {
  Impl& m = *impl_;
  out->status = AssociationStatus::kLost;
  out->pose.status = PoseStatus::kInvalid;
  out->assigned.clear();
  out->detections = 0;
  out->dropped = 0;
  out->hypotheses = 0;
  out->rms_px = out->max_px = 0.0;

  // (1) Every detection back onto its wall.
  m.points.clear();
  m.point_snr.clear();
  m.camera_flat0.clear();
  int flat = 0;
  const size_t ncam = std::min(per_camera.size(), m.rig.cameras.size());
  for (size_t c = 0; c < per_camera.size(); ++c) {
    m.camera_flat0.push_back(flat);
    for (const Spot& s : per_camera[c].spots) {
      if (c < ncam)
        if (const auto w = pixel_to_world(m.rig, static_cast<int>(c), s.pixel)) {
          m.points.push_back({*w, m.rig.cameras[c].wall, flat});
          m.point_snr.push_back(s.snr);
        }
      ++flat;
    }
  }
  out->detections = flat;
  m.limit_points();
  m.explained.assign(static_cast<size_t>(flat), 0);

  // (2, 3) Candidate beam lines and the fans they form.
  m.find_fans();

  // (4) Name each fan's beams after each disk's.
  m.labelling_count = 0;
  for (int f = 0; f < m.fan_count; ++f)
    for (int d = 0; d < static_cast<int>(m.rig.target.disks.size()); ++d) m.label_fan(f, d);
  // Fans ranked by the most lines any labelling names, then by spots named.
  m.fan_score.assign(static_cast<size_t>(m.fan_count), 0);
  for (int i = 0; i < m.labelling_count; ++i) {
    const FanLabelling& l = m.labellings[static_cast<size_t>(i)];
    m.fan_score[static_cast<size_t>(l.fan)] =
        std::max(m.fan_score[static_cast<size_t>(l.fan)], 1000 * l.matched_lines + l.matched);
  }
  m.fan_order.resize(static_cast<size_t>(m.fan_count));
  std::iota(m.fan_order.begin(), m.fan_order.end(), 0);
  std::stable_sort(m.fan_order.begin(), m.fan_order.end(), [&](int a, int b) {
    const int sa = m.fan_score[static_cast<size_t>(a)], sb = m.fan_score[static_cast<size_t>(b)];
    if (sa != sb) return sa > sb;
    return m.fans[static_cast<size_t>(a)].error_mm < m.fans[static_cast<size_t>(b)].error_mm;
  });
  const int ndisks = static_cast<int>(m.rig.target.disks.size());
  int kept = 0;
  while (kept < std::min(m.fan_count, ndisks + kExtraFans) &&
         m.fan_score[static_cast<size_t>(m.fan_order[static_cast<size_t>(kept)])] > 0)
    ++kept;
  m.fan_rank.assign(static_cast<size_t>(m.fan_count), -1);
  for (int r = 0; r < kept; ++r)
    m.fan_rank[static_cast<size_t>(m.fan_order[static_cast<size_t>(r)])] = r;
  // Labellings of the kept fans, best fan first, most spots named first.
  m.labelling_order.clear();
  for (int i = 0; i < m.labelling_count; ++i)
    if (m.fan_rank[static_cast<size_t>(m.labellings[static_cast<size_t>(i)].fan)] >= 0)
      m.labelling_order.push_back(i);
  std::stable_sort(m.labelling_order.begin(), m.labelling_order.end(), [&](int a, int b) {
    const FanLabelling& la = m.labellings[static_cast<size_t>(a)];
    const FanLabelling& lb = m.labellings[static_cast<size_t>(b)];
    const int ra = m.fan_rank[static_cast<size_t>(la.fan)],
              rb = m.fan_rank[static_cast<size_t>(lb.fan)];
    if (ra != rb) return ra < rb;
    return la.matched > lb.matched;
  });

  // (5) Hypotheses: pairs of fans named after two different disks, solved by the PM; and
  // single fans, whose plane, centre and beam angles fix a pose by themselves (a disk seen
  // with fewer than two complete beams forms no fan). Pairs of the two best fans go first.
  m.tried.clear();
  bool have_best = false;
  double best_prior_rad = 0.0, best_prior_mm = 0.0;
  const auto try_pose = [&](const Rigid3& pose) {
    for (const Rigid3& t : m.tried)
      if (pose_distance_rad(t, pose) < kSamePoseRad &&
          (t.translation - pose.translation).norm() < kSamePoseMm)
        return;
    m.tried.push_back(pose);
    if (m.track_from(per_camera, pose, &m.trial) == AssociationStatus::kLost) return;
    m.trial_set.clear();
    for (const AssignedSpot& a : m.trial.assigned)
      m.trial_set.push_back((static_cast<int64_t>(a.camera) << 32) | a.index);
    std::sort(m.trial_set.begin(), m.trial_set.end());
    const double prior_rad = pose_distance_rad(m.trial.pose.world_from_body, prior_world_from_body);
    const double prior_mm =
        (m.trial.pose.world_from_body.translation - prior_world_from_body.translation).norm();
    bool better = !have_best;
    if (have_best) {
      if (m.trial.assigned.size() != out->assigned.size()) {
        better = m.trial.assigned.size() > out->assigned.size();
      } else if (m.trial_set == m.best_set) {
        // The same spots explained by another pose: the pattern is symmetric, and only the
        // motion since the last good pose can tell the poses apart.
        better = prior_rad < best_prior_rad - 1e-9 ||
                 (prior_rad <= best_prior_rad + 1e-9 && prior_mm < best_prior_mm);
      } else {
        better = m.trial.rms_px < out->rms_px;
      }
    }
    if (!better) return;
    have_best = true;
    best_prior_rad = prior_rad;
    best_prior_mm = prior_mm;
    std::swap(*out, m.trial);
    std::swap(m.best_set, m.trial_set);
    std::fill(m.explained.begin(), m.explained.end(), 0);
    for (const AssignedSpot& a : out->assigned)
      m.explained[static_cast<size_t>(m.camera_flat0[static_cast<size_t>(a.camera)] + a.index)] = 1;
  };
  // A fan made only of spots that the best pose so far explains can only lead back to that
  // pose, or to one that explains fewer.
  const auto explained = [&](int f) {
    for (int k : m.fans[static_cast<size_t>(f)].lines) {
      const BeamLine& l = m.lines[static_cast<size_t>(k)];
      if (!m.explained[static_cast<size_t>(m.points[static_cast<size_t>(l.a)].flat)] ||
          !m.explained[static_cast<size_t>(m.points[static_cast<size_t>(l.b)].flat)])
        return false;
    }
    return true;
  };
  int hypotheses = 0;
  const int max_h = m.options.max_hypotheses;
  const auto try_pair = [&](int a, int b) {
    const FanLabelling& la = m.labellings[static_cast<size_t>(a)];
    const FanLabelling& lb = m.labellings[static_cast<size_t>(b)];
    if (la.fan == lb.fan || la.disk == lb.disk) return;
    if (hypotheses >= max_h) return;
    ++hypotheses;
    m.world_spots.clear();
    m.world_spots.insert(m.world_spots.end(), la.spots.begin(), la.spots.end());
    m.world_spots.insert(m.world_spots.end(), lb.spots.begin(), lb.spots.end());
    const PoseSolution sol = m.pm.solve(m.world_spots, &prior_world_from_body);
    if (sol.status == PoseStatus::kInvalid) return;
    try_pose(sol.world_from_body);
  };
  const auto share_points = [&](int fa, int fb) {
    for (int x : m.fans[static_cast<size_t>(fa)].lines)
      for (int y : m.fans[static_cast<size_t>(fb)].lines) {
        const BeamLine& lx = m.lines[static_cast<size_t>(x)];
        const BeamLine& ly = m.lines[static_cast<size_t>(y)];
        if (lx.a == ly.a || lx.a == ly.b || lx.b == ly.a || lx.b == ly.b) return true;
      }
    return false;
  };
  const auto pairs_of = [&](int ra, int rb) {
    const int fa = m.fan_order[static_cast<size_t>(ra)], fb = m.fan_order[static_cast<size_t>(rb)];
    if (share_points(fa, fb)) return;
    for (int a : m.labelling_order)
      if (m.labellings[static_cast<size_t>(a)].fan == fa)
        for (int b : m.labelling_order)
          if (m.labellings[static_cast<size_t>(b)].fan == fb) try_pair(a, b);
  };
  if (kept >= 2) pairs_of(0, 1);
  for (int r = 0; r < kept; ++r) {
    const int f = m.fan_order[static_cast<size_t>(r)];
    if (explained(f)) continue;
    for (int a : m.labelling_order) {
      if (m.labellings[static_cast<size_t>(a)].fan != f) continue;
      if (hypotheses >= max_h) break;
      ++hypotheses;
      Rigid3 pose;
      if (m.pose_from_fan(m.labellings[static_cast<size_t>(a)], &pose)) try_pose(pose);
    }
  }
  // The other pairs only when neither the best pair nor any fan alone verified: every fan has
  // had its own hypotheses by now, so a true fan among them has already led to its pose.
  if (!have_best)
    for (int ra = 0; ra < kept; ++ra)
      for (int rb = ra + 1; rb < kept; ++rb)
        if (ra != 0 || rb != 1) pairs_of(ra, rb);

  out->hypotheses = hypotheses;
  if (!have_best) {
    out->status = AssociationStatus::kLost;
    out->pose.status = PoseStatus::kInvalid;
    out->assigned.clear();
    return out->status;
  }
  out->status = AssociationStatus::kReacquired;
  return out->status;
}

}  // namespace planepose
