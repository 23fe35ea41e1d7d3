// Tracking association: project every beam end from a predicted pose, assign each camera's
// detections to the projections by a gated minimum-cost assignment, solve the pose from the
// assigned spots and verify it against every one of them, dropping the worst until the rest
// agree. A second pass from the verified pose picks up the spots the prediction missed.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "associator_impl.hpp"

namespace planepose {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The second pass searches this many verify_max_px around the spots of the verified pose: a
// spot further out would fail the verification anyway, and the margin covers the pose moving
// when the new spots join the solve.
constexpr double kSecondPassGate = 2.0;

int label_slot(const std::vector<int>& disk_slot, const SpotLabel& l) {
  return disk_slot[static_cast<size_t>(l.disk)] + 2 * l.beam + (l.end > 0 ? 0 : 1);
}

}  // namespace

Associator::Impl::Impl(const Rig& r, const SolverOptions& s, const AssociationOptions& o)
    : rig(r), options(o), pm(rig.target, s) {
  double min_angle = kPi / 2;
  for (const Disk& d : rig.target.disks) {
    disk_slot.push_back(slots);
    slots += 2 * static_cast<int>(d.beam_directions_in_body.size());
    DiskModel m;
    m.normal = d.normal_in_body.normalized();
    m.b1 = in_plane(d.beam_directions_in_body.front(), m.normal);
    m.b2 = m.normal.cross(m.b1);
    for (const Vec3& b : d.beam_directions_in_body)
      m.angles.push_back(std::atan2(b.dot(m.b2), b.dot(m.b1)));
    disk_models.push_back(m);
    for (size_t i = 0; i < d.beam_directions_in_body.size(); ++i)
      for (size_t j = i + 1; j < d.beam_directions_in_body.size(); ++j) {
        const double c = std::abs(d.beam_directions_in_body[i].normalized().dot(
            d.beam_directions_in_body[j].normalized()));
        min_angle = std::min(min_angle, std::acos(std::min(1.0, c)));
      }
  }
  min_beam_sin = std::sin(0.5 * min_angle);
  const size_t n = static_cast<size_t>(slots);
  predicted.reserve(n * std::max<size_t>(1, rig.cameras.size()));
  rows.reserve(predicted.capacity());
  row_to_col.reserve(predicted.capacity());
  world_spots.reserve(n);
  slot_sum.resize(n);
  slot_count.resize(n);
  slot_wall.resize(n);
  for (Pass* p : {&first, &second}) p->candidates.reserve(predicted.capacity());
  // Buffers that scale with the detections: sized for a detector's default capacity per camera
  // up front, so that a busy frame late in a run does not allocate.
  const size_t per_camera = static_cast<size_t>(DetectorOptions{}.max_spots);
  ever_assigned.reserve(per_camera * rig.cameras.size());
  cost.reserve(n * per_camera);
  for (auto* v : {&assignment.u, &assignment.v, &assignment.shortest})
    v->reserve(n + per_camera + 1);
  for (auto* v : {&assignment.path, &assignment.col_to_row}) v->reserve(n + per_camera + 1);
  assignment.seen_cols.reserve(n + per_camera + 1);
}

double Associator::Impl::residual(const Candidate& c, const Rigid3& world_from_body,
                                  Vec2* reprojected) const {
  const Disk& disk = rig.target.disks[static_cast<size_t>(c.label.disk)];
  const Line3 beam = beam_in_world(disk, c.label.beam, world_from_body);
  const auto hit = first_wall_hit(rig, beam.point, c.label.end * beam.direction);
  if (!hit || hit->wall != c.wall) return kInf;
  const auto px =
      project_wall_point(rig.cameras[static_cast<size_t>(c.camera)].model, hit->point_in_wall);
  if (!px) return kInf;
  *reprojected = *px;
  return (*px - c.pixel).norm();
}

bool Associator::Impl::verify(const Rigid3& prior, Pass* pass) {
  auto& cands = pass->candidates;
  for (;;) {
    // One world spot per beam end: cameras that share a wall may both see it.
    std::fill(slot_count.begin(), slot_count.end(), 0);
    for (const Candidate& c : cands) {
      if (!c.active) continue;
      const size_t s = static_cast<size_t>(label_slot(disk_slot, c.label));
      if (slot_count[s]++ == 0) {
        slot_sum[s] = c.world;
        slot_wall[s] = c.wall;
      } else {
        slot_sum[s] += c.world;
      }
    }
    world_spots.clear();
    for (size_t d = 0; d < rig.target.disks.size(); ++d) {
      const int beams = static_cast<int>(rig.target.disks[d].beam_directions_in_body.size());
      for (int b = 0; b < beams; ++b)
        for (int e = 0; e < 2; ++e) {
          const size_t s = static_cast<size_t>(disk_slot[d] + 2 * b + e);
          if (slot_count[s] == 0) continue;
          world_spots.push_back({{static_cast<int>(d), b, e == 0 ? +1 : -1},
                                 slot_wall[s],
                                 slot_sum[s] / static_cast<double>(slot_count[s])});
        }
    }
    if (static_cast<int>(world_spots.size()) < options.min_spots) return false;
    pass->solution = pm.solve(world_spots, &prior);
    if (pass->solution.status == PoseStatus::kInvalid) return false;

    double sum2 = 0.0, worst = -1.0;
    int worst_at = -1, n = 0;
    for (size_t i = 0; i < cands.size(); ++i) {
      Candidate& c = cands[i];
      if (!c.active) continue;
      c.residual_px = residual(c, pass->solution.world_from_body, &c.reprojected);
      sum2 += c.residual_px * c.residual_px;
      ++n;
      if (c.residual_px > worst) {
        worst = c.residual_px;
        worst_at = static_cast<int>(i);
      }
    }
    pass->verified = n;
    pass->max_px = worst;
    pass->rms_px = std::sqrt(sum2 / n);
    if (worst <= options.verify_max_px && pass->rms_px <= options.verify_rms_px) return true;
    cands[static_cast<size_t>(worst_at)].active = false;
  }
}

bool Associator::Impl::assign_and_verify(std::span<const DetectionResult> per_camera,
                                         const Rigid3& pose, double gate_px, Pass* pass) {
  predict_pixels(rig, pose, &predicted);
  auto& cands = pass->candidates;
  cands.clear();
  pass->verified = 0;
  int flat0 = 0;
  const size_t ncam = std::min(per_camera.size(), rig.cameras.size());
  for (size_t c = 0; c < ncam; ++c) {
    const auto& spots = per_camera[c].spots;
    const int cols = static_cast<int>(spots.size());
    rows.clear();
    for (size_t p = 0; p < predicted.size(); ++p)
      if (predicted[p].camera == static_cast<int>(c)) rows.push_back(static_cast<int>(p));
    const int nrows = static_cast<int>(rows.size());
    if (nrows > 0 && cols > 0) {
      cost.resize(static_cast<size_t>(nrows) * static_cast<size_t>(cols));
      for (int r = 0; r < nrows; ++r) {
        const Vec2& at = predicted[static_cast<size_t>(rows[static_cast<size_t>(r)])].pixel;
        for (int k = 0; k < cols; ++k)
          cost[static_cast<size_t>(r) * cols + k] =
              (spots[static_cast<size_t>(k)].pixel - at).squaredNorm();
      }
      solve_assignment(cost, nrows, cols, gate_px * gate_px, &row_to_col, &assignment);
      const int wall = rig.cameras[c].wall;
      for (int r = 0; r < nrows; ++r) {
        const int k = row_to_col[static_cast<size_t>(r)];
        if (k < 0) continue;
        const Vec2& px = spots[static_cast<size_t>(k)].pixel;
        const auto w = pixel_to_world(rig, static_cast<int>(c), px);
        if (!w) continue;
        Candidate cand;
        cand.label = predicted[static_cast<size_t>(rows[static_cast<size_t>(r)])].spot.label;
        cand.camera = static_cast<int>(c);
        cand.wall = wall;
        cand.index = k;
        cand.flat = flat0 + k;
        cand.pixel = px;
        cand.world = *w;
        cands.push_back(cand);
        ever_assigned[static_cast<size_t>(cand.flat)] = 1;
      }
    }
    flat0 += cols;
  }
  return verify(pose, pass);
}

bool Associator::Impl::explains_all_predicted(const Pass& pass) {
  // Every spot the verified pose predicts already verified: a second pass would find the same.
  if (pass.verified < static_cast<int>(pass.candidates.size())) return false;
  predict_pixels(rig, pass.solution.world_from_body, &predicted);
  if (predicted.size() != pass.candidates.size()) return false;
  for (const PredictedPixel& p : predicted) {
    bool found = false;
    for (const Candidate& c : pass.candidates)
      if (c.camera == p.camera && c.label == p.spot.label) {
        found = true;
        break;
      }
    if (!found) return false;
  }
  return true;
}

AssociationStatus Associator::Impl::track_from(std::span<const DetectionResult> per_camera,
                                               const Rigid3& pose, AssociationResult* out) {
  out->status = AssociationStatus::kLost;
  out->pose.status = PoseStatus::kInvalid;
  out->assigned.clear();
  out->detections = 0;
  out->dropped = 0;
  out->rms_px = out->max_px = 0.0;
  for (const DetectionResult& d : per_camera) out->detections += static_cast<int>(d.spots.size());
  ever_assigned.assign(static_cast<size_t>(out->detections), 0);

  if (!assign_and_verify(per_camera, pose, options.gate_px, &first)) return out->status;
  const Pass* best = &first;
  if (!explains_all_predicted(first)) {
    const double tight = std::min(options.gate_px, kSecondPassGate * options.verify_max_px);
    if (assign_and_verify(per_camera, first.solution.world_from_body, tight, &second) &&
        second.verified >= first.verified)
      best = &second;
  }

  out->status = AssociationStatus::kTracked;
  out->pose = best->solution;
  out->rms_px = best->rms_px;
  out->max_px = best->max_px;
  for (const Candidate& c : best->candidates) {
    if (!c.active) continue;
    out->assigned.push_back({.label = c.label,
                             .camera = c.camera,
                             .wall = c.wall,
                             .index = c.index,
                             .pixel = c.pixel,
                             .predicted_pixel = c.reprojected,
                             .residual_px = c.residual_px});
  }
  int ever = 0;
  for (char e : ever_assigned) ever += e;
  out->dropped = ever - static_cast<int>(out->assigned.size());
  return out->status;
}

Associator::Associator(const Rig& rig, const SolverOptions& solver,
                       const AssociationOptions& options) {
  if (const std::string e = options.check(); !e.empty()) throw std::invalid_argument(e);
  if (const std::string e = solver.check(); !e.empty()) throw std::invalid_argument(e);
  if (rig.target.disks.size() < 2)
    throw std::invalid_argument("association: the target needs at least two disks, found " +
                                std::to_string(rig.target.disks.size()));
  for (const Disk& d : rig.target.disks)
    if (d.beam_directions_in_body.size() < 2)
      throw std::invalid_argument("association: disk '" + d.id + "' has " +
                                  std::to_string(d.beam_directions_in_body.size()) +
                                  " beams; a fan needs at least 2");
  impl_ = std::make_unique<Impl>(rig, solver, options);
}

Associator::~Associator() = default;
Associator::Associator(Associator&&) noexcept = default;
Associator& Associator::operator=(Associator&&) noexcept = default;

const AssociationOptions& Associator::options() const {
  return impl_->options;
}

AssociationStatus Associator::track(std::span<const DetectionResult> per_camera,
                                    const Rigid3& predicted_world_from_body,
                                    AssociationResult* out) {
  out->hypotheses = 0;
  return impl_->track_from(per_camera, predicted_world_from_body, out);
}

}  // namespace planepose
