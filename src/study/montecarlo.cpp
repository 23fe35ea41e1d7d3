#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>

#include "planepose/study.hpp"

namespace planepose {

const MethodResult* MonteCarloResult::find(const std::string& name) const {
  for (const MethodResult& m : methods)
    if (m.name == name) return &m;
  return nullptr;
}

const MethodResult& MonteCarloResult::method(const std::string& name) const {
  if (const MethodResult* m = find(name)) return *m;
  throw std::out_of_range("the study has no method " + name);
}

std::string MonteCarloOptions::check() const {
  if (trials < 1) return "--trials: expected a positive number of trials";
  if (!(rate_hz > 0)) return "--rate: expected a positive rate in Hz";
  if (!(duration_s > 0)) return "--duration: expected a positive duration in s";
  if (noise_3d_mm < 0 || noise_px < 0 || extrinsic_deg < 0 || extrinsic_mm < 0 ||
      straightness_deg < 0)
    return "noise levels must not be negative";
  return {};
}

double MonteCarloOptions::tm_noise_mm(double mm_per_px) const {
  return std::hypot(noise_3d_mm, noise_px * mm_per_px);
}

ErrorVector pose_error(const Rigid3& est, const Rigid3& truth) {
  const Euler a = euler_from_rotation(est.rotation);
  const Euler b = euler_from_rotation(truth.rotation);
  const Vec3 dp = est.translation - truth.translation;
  return {rad_to_deg(wrap_angle(a.pitch - b.pitch)),
          rad_to_deg(wrap_angle(a.yaw - b.yaw)),
          rad_to_deg(wrap_angle(a.roll - b.roll)),
          dp.x(),
          dp.y(),
          dp.z()};
}

Vec6 pose_error_vector(const Rigid3& est, const Rigid3& truth) {
  Vec6 e;
  e.head<3>() = log_so3(est.rotation * truth.rotation.transpose());
  e.tail<3>() = est.translation - truth.translation;
  return e;
}

ErrorVector error_variances(const Mat6& cov, const Rigid3& ground_from_body) {
  // R = Rz(a) Ry(b) Rx(g): a left rotation dtheta = E (da, db, dg) with the columns of E the
  // Euler axes in the ground frame: z, Rz(a) y, Rz(a) Ry(b) x. det E = cos b.
  const Euler eu = euler_from_rotation(ground_from_body.rotation);
  Mat3 e;
  e.col(0) = Vec3::UnitZ();
  e.col(1) = rot_z(eu.pitch) * Vec3::UnitY();
  e.col(2) = rot_z(eu.pitch) * rot_y(eu.yaw) * Vec3::UnitX();
  ErrorVector v{};
  const double inf = std::numeric_limits<double>::infinity();
  if (std::abs(std::cos(eu.yaw)) < kEulerSingularTolerance) {
    v[kAlphaDeg] = v[kBetaDeg] = v[kGammaDeg] = inf;
  } else {
    const Mat3 ei = e.inverse();
    const Mat3 ce = ei * cov.topLeftCorner<3, 3>() * ei.transpose();
    for (int k = 0; k < 3; ++k) v[kAlphaDeg + k] = ce(k, k) * kDegPerRad * kDegPerRad;
  }
  for (int k = 0; k < 3; ++k) v[kXmm + k] = cov(3 + k, 3 + k);
  return v;
}

namespace {

// The in-wall covariance of a spot whose centroid has pixel noise sigma_px per axis: the
// pixel covariance carried onto the wall by the inverse of d pixel / d wall point (from the
// two observation Jacobians: J_image = P J_wall, J_wall of full row rank).
std::optional<Mat2> image_noise_on_wall(const Rig& rig, const Observation& image_obs,
                                        const Rigid3& world_from_body, double sigma_px) {
  Observation wall_obs = image_obs;
  wall_obs.space = ObservationSpace::kWall;
  Vec2 p;
  Mat26 ji, jw;
  if (!predict_observation(rig, image_obs, world_from_body, &p, &ji) ||
      !predict_observation(rig, wall_obs, world_from_body, &p, &jw))
    return std::nullopt;
  const Mat2 pixel_from_wall = ji * jw.transpose() * (jw * jw.transpose()).inverse();
  const Mat2 a = pixel_from_wall.inverse();
  return Mat2(sigma_px * sigma_px * a * a.transpose());
}

// A spot seen by camera `camera` at `pixel` with pixel noise sigma_px per axis, from its wall
// observation: with in-wall noise too, the wall observation with the pixel noise carried onto
// the wall added (nullopt where it cannot be carried); without, the image observation alone.
std::optional<Observation> with_pixel_noise(const Rig& rig, const Observation& wall_obs, int camera,
                                            const Vec2& pixel, double sigma_px, bool wall_noise,
                                            const Rigid3& world_from_body) {
  Observation img = wall_obs;
  img.space = ObservationSpace::kImage;
  img.camera = camera;
  img.value = pixel;
  img.covariance = sigma_px * sigma_px * Mat2::Identity();
  if (!wall_noise) return img;
  const auto on_wall = image_noise_on_wall(rig, img, world_from_body, sigma_px);
  if (!on_wall) return std::nullopt;
  Observation o = wall_obs;
  o.covariance += *on_wall;
  return o;
}

// The camera that images a spot inside its sensor, and the pixel (rig calibration); -1 if none.
int imaging_camera(const Rig& rig, const PredictedSpot& s, Vec2* pixel) {
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const Camera& cam = rig.cameras[c];
    if (cam.wall != s.wall) continue;
    const auto px = project_wall_point(cam.model, s.point_in_wall);
    if (!px || !in_image(cam.model, *px)) continue;
    *pixel = *px;
    return static_cast<int>(c);
  }
  return -1;
}

}  // namespace

void nominal_observations(const Rig& rig, const Rigid3& world_from_body, const SpotNoise& noise,
                          std::vector<Observation>* out) {
  out->clear();
  const Mat2 wall_cov = noise.noise_3d_mm * noise.noise_3d_mm * Mat2::Identity();
  for (const PredictedSpot& s : predict_spots(rig, world_from_body)) {
    Observation o = wall_observation(s, wall_cov);
    if (noise.noise_px > 0) {
      Vec2 px;
      const int c = imaging_camera(rig, s, &px);
      if (c < 0) continue;
      const auto seen =
          with_pixel_noise(rig, o, c, px, noise.noise_px, noise.noise_3d_mm > 0, world_from_body);
      if (!seen) continue;
      o = *seen;
    }
    out->push_back(o);
  }
}

CrlbSummary poses_crlb(const Rig& rig, std::span<const Rigid3> poses, const SpotNoise& noise) {
  CrlbSummary out;
  ErrorVector sum{};
  std::vector<Observation> obs;
  for (const Rigid3& truth : poses) {
    const Rigid3 w = world_from_body(rig, truth);
    nominal_observations(rig, w, noise, &obs);
    const PoseCrlb b = pose_crlb(rig, w, obs);
    ++out.instants;
    if (!b.ok) {
      ++out.failures;
      continue;
    }
    const ErrorVector v = error_variances(covariance_in_ground(rig, b.covariance), truth);
    for (int k = 0; k < kNumErrorKeys; ++k) {
      sum[k] += v[k];
      out.worst[k] = std::max(out.worst[k], std::sqrt(v[k]));
    }
  }
  const int64_t good = out.instants - out.failures;
  for (int k = 0; k < kNumErrorKeys; ++k)
    out.rms[k] = good > 0 ? std::sqrt(sum[k] / static_cast<double>(good)) : 0.0;
  return out;
}

CrlbSummary trajectory_crlb(const Rig& rig, const Trajectory& trajectory, double rate_hz,
                            double duration_s, const SpotNoise& noise) {
  const int64_t instants = std::max<int64_t>(1, std::llround(duration_s * rate_hz));
  std::vector<Rigid3> poses;
  poses.reserve(static_cast<size_t>(instants));
  for (int64_t i = 0; i < instants; ++i)
    poses.push_back(trajectory.ground_from_body(static_cast<double>(i) / rate_hz));
  return poses_crlb(rig, poses, noise);
}

const char* to_string(SpotLoss l) {
  switch (l) {
    case SpotLoss::kXMin:
      return "x_min";
    case SpotLoss::kXMax:
      return "x_max";
    case SpotLoss::kYMin:
      return "y_min";
    case SpotLoss::kYMax:
      return "y_max";
    case SpotLoss::kNoWall:
      return "no-wall";
    case SpotLoss::kNoCamera:
      return "no-camera";
  }
  return "?";
}

DesignResult design_study(const Rig& rig, std::span<const Rigid3> poses, const SpotNoise& noise) {
  DesignResult out;
  out.crlb = poses_crlb(rig, poses, noise);
  out.poses = static_cast<int64_t>(poses.size());
  for (size_t d = 0; d < rig.target.disks.size(); ++d)
    for (size_t b = 0; b < rig.target.disks[d].beam_directions_in_body.size(); ++b)
      for (int end : {+1, -1})
        out.spots.push_back({{static_cast<int>(d), static_cast<int>(b), end}, 0, {}});
  const auto note = [](SpotCoverage& c, SpotLoss loss, int wall, double beyond) {
    ++c.lost;
    for (SpotCoverage::Where& w : c.where)
      if (w.loss == loss && w.wall == wall) {
        ++w.poses;
        w.beyond_mm = std::max(w.beyond_mm, beyond);
        return;
      }
    c.where.push_back({loss, wall, 1, beyond});
  };
  // The rig with unbounded walls: where a ray that leaves its wall's rectangle meets the plane.
  Rig unbounded = rig;
  for (Wall& wall : unbounded.walls) {
    wall.x_min_mm = wall.y_min_mm = -std::numeric_limits<double>::infinity();
    wall.x_max_mm = wall.y_max_mm = std::numeric_limits<double>::infinity();
  }
  for (const Rigid3& ground : poses) {
    const Rigid3 w = world_from_body(rig, ground);
    bool all = true;
    for (SpotCoverage& c : out.spots) {
      const Line3 beam =
          beam_in_world(rig.target.disks[static_cast<size_t>(c.label.disk)], c.label.beam, w);
      const Vec3 dir = c.label.end > 0 ? beam.direction : Vec3(-beam.direction);
      const auto hit = first_wall_hit(unbounded, beam.point, dir);
      if (!hit) {
        note(c, SpotLoss::kNoWall, -1, 0.0);
        all = false;
        continue;
      }
      const Wall& wall = rig.walls[static_cast<size_t>(hit->wall)];
      const Vec3& p = hit->point_in_wall;
      if (!wall.contains(p)) {
        // The edge it is furthest beyond names the loss.
        const double over[4] = {wall.x_min_mm - p.x(), p.x() - wall.x_max_mm, wall.y_min_mm - p.y(),
                                p.y() - wall.y_max_mm};
        const int side = static_cast<int>(std::max_element(over, over + 4) - over);
        note(c, static_cast<SpotLoss>(side), hit->wall, over[side]);
        all = false;
        continue;
      }
      Vec2 px;
      if (!rig.cameras.empty() &&
          imaging_camera(rig, {c.label, hit->wall, p, Vec3::Zero()}, &px) < 0) {
        note(c, SpotLoss::kNoCamera, hit->wall, 0.0);
        all = false;
      }
    }
    if (all) ++out.all_spots_poses;
  }
  for (SpotCoverage& c : out.spots)
    std::stable_sort(c.where.begin(), c.where.end(),
                     [](const SpotCoverage::Where& a, const SpotCoverage::Where& b) {
                       return a.poses > b.poses;
                     });
  return out;
}

double mean_mm_per_px(const Rig& rig) {
  double sum = 0.0;
  int n = 0;
  for (const Camera& cam : rig.cameras) {
    const Intrinsics& k = cam.model.intrinsics;
    const auto a = backproject_to_wall(cam.model, Vec2(k.cx, k.cy));
    const auto b = backproject_to_wall(cam.model, Vec2(k.cx + 1.0, k.cy));
    if (!a || !b) continue;
    sum += (*a - *b).norm();
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

namespace {

// Every perturbation of one instant is one coordinate of a vector xi with its own standard
// deviation: the trials draw xi, the first-order prediction differentiates through it. Both use
// the same measurement function, so they cannot disagree by construction of the model.
class PerturbationModel {
 public:
  PerturbationModel(const Rig& rig, const MonteCarloOptions& opt) : rig_(rig), opt_(opt) {
    int beams = 0;
    for (const Disk& d : rig.target.disks) {
      beam_offset_.push_back(beams);
      beams += static_cast<int>(d.beam_directions_in_body.size());
    }
    slots_ = 2 * beams;
    spot3d_ = 0;
    spotpx_ = spot3d_ + 2 * slots_;
    cam_ = spotpx_ + 2 * slots_;
    beam_ = cam_ + 6 * static_cast<int>(rig.cameras.size());
    total_ = beam_ + 2 * beams;
    sigma_.assign(static_cast<size_t>(total_), 0.0);
    for (int i = 0; i < 2 * slots_; ++i) {
      sigma_[static_cast<size_t>(spot3d_ + i)] = opt.noise_3d_mm;
      sigma_[static_cast<size_t>(spotpx_ + i)] = opt.noise_px;
    }
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      for (int i = 0; i < 3; ++i) {
        sigma_[static_cast<size_t>(cam_) + 6 * c + i] = deg_to_rad(opt.extrinsic_deg);
        sigma_[static_cast<size_t>(cam_) + 6 * c + 3 + i] = opt.extrinsic_mm;
      }
    }
    for (int i = 0; i < 2 * beams; ++i)
      sigma_[static_cast<size_t>(beam_ + i)] = deg_to_rad(opt.straightness_deg);
    image_path_ = opt.noise_px > 0 || opt.extrinsic_deg > 0 || opt.extrinsic_mm > 0;
    truth_ = rig;
  }

  int size() const { return total_; }
  const std::vector<double>& sigma() const { return sigma_; }
  bool is_per_trial(int i) const { return i >= cam_; }

  // The rig as it really is for this xi: cameras off their calibration, beams bent.
  void update_truth(const std::vector<double>& xi) {
    for (size_t c = 0; c < rig_.cameras.size(); ++c) {
      const double* x = &xi[static_cast<size_t>(cam_) + 6 * c];
      const Rigid3& nominal = rig_.cameras[c].model.camera_from_wall;
      Rigid3& t = truth_.cameras[c].model.camera_from_wall;
      t.rotation = exp_so3(Vec3(x[0], x[1], x[2])) * nominal.rotation;
      t.translation = nominal.translation + Vec3(x[3], x[4], x[5]);
    }
    for (size_t d = 0; d < rig_.target.disks.size(); ++d) {
      const Disk& nominal = rig_.target.disks[d];
      Disk& t = truth_.target.disks[d];
      for (size_t b = 0; b < nominal.beam_directions_in_body.size(); ++b) {
        const size_t i = static_cast<size_t>(beam_ + 2 * (beam_offset_[d] + static_cast<int>(b)));
        const Vec3& dir = nominal.beam_directions_in_body[b];
        const Vec3 out_axis = nominal.normal_in_body.cross(dir).normalized();
        // Horizontal straightness turns the beam in its fan plane, vertical tilts it out.
        t.beam_directions_in_body[b] =
            exp_so3(xi[i] * nominal.normal_in_body + xi[i + 1] * out_axis) * dir;
      }
    }
  }

  // Spots of one instant as the solvers receive them.
  // With `ml`, the same spots as the ML solver's observations: the noisy centroids when the
  // noise is in the image only, else the noisy points on their walls, each with the covariance
  // of the noise model (the image noise carried onto the wall at first order).
  void observe(const Rigid3& world_from_body, const std::vector<double>& xi,
               std::vector<WorldSpot>& out, std::vector<Observation>* ml = nullptr) const {
    out.clear();
    if (ml) ml->clear();
    for (const PredictedSpot& s : predict_spots(truth_, world_from_body)) {
      const int slot = 2 * (beam_offset_[static_cast<size_t>(s.label.disk)] + s.label.beam) +
                       (s.label.end > 0 ? 0 : 1);
      Vec3 p = s.point_in_world;
      Observation o = wall_observation(s, opt_.noise_3d_mm * opt_.noise_3d_mm * Mat2::Identity());
      if (image_path_) {
        bool seen = false;
        for (size_t c = 0; c < truth_.cameras.size() && !seen; ++c) {
          const Camera& cam = truth_.cameras[c];
          if (cam.wall != s.wall) continue;
          const auto px = project_wall_point(cam.model, s.point_in_wall);
          if (!px || !in_image(cam.model, *px)) continue;
          const Vec2 noisy = *px + Vec2(xi[static_cast<size_t>(spotpx_ + 2 * slot)],
                                        xi[static_cast<size_t>(spotpx_ + 2 * slot + 1)]);
          // Back-projected with the calibration the system believes, not the true one.
          const auto q = pixel_to_world(rig_, static_cast<int>(c), noisy);
          if (!q) continue;
          p = *q;
          seen = true;
          if (ml && opt_.noise_px > 0) {
            // Where the pixel noise cannot be carried onto the wall, the wall noise alone.
            if (const auto with_px =
                    with_pixel_noise(rig_, o, static_cast<int>(c), noisy, opt_.noise_px,
                                     opt_.noise_3d_mm > 0, world_from_body))
              o = *with_px;
          }
        }
        if (!seen) continue;
      }
      const Mat3& wall_rotation = rig_.walls[static_cast<size_t>(s.wall)].world_from_wall.rotation;
      p += xi[static_cast<size_t>(spot3d_ + 2 * slot)] * wall_rotation.col(0) +
           xi[static_cast<size_t>(spot3d_ + 2 * slot + 1)] * wall_rotation.col(1);
      out.push_back({s.label, s.wall, p});
      if (ml) {
        if (o.space == ObservationSpace::kWall) {
          const Rigid3& wall = rig_.walls[static_cast<size_t>(s.wall)].world_from_wall;
          o.value = (wall.rotation.transpose() * (p - wall.translation)).head<2>();
        }
        ml->push_back(o);
      }
    }
  }

 private:
  const Rig& rig_;
  MonteCarloOptions opt_;
  Rig truth_;
  std::vector<int> beam_offset_;
  int slots_ = 0, spot3d_ = 0, spotpx_ = 0, cam_ = 0, beam_ = 0, total_ = 0;
  std::vector<double> sigma_;
  bool image_path_ = false;
};

// One method of the study: a function from (instant truth, perturbation) to a pose error.
struct PmMethod {
  PmSolver solver;
  const PoseSolution* last = nullptr;  // the solver's buffer: the last solve's pose
  std::optional<ErrorVector> error(const Rig& rig, const std::vector<WorldSpot>& spots,
                                   const Rigid3& truth_ground_from_body) {
    const PoseSolution& sol = solver.solve(spots, &rig.world_from_ground);
    last = &sol;
    if (sol.status == PoseStatus::kInvalid) return std::nullopt;
    return pose_error(ground_from_body(rig, sol.world_from_body), truth_ground_from_body);
  }
};

// ML from PM-LS's pose, with the NEES and 3-sigma containment of its covariance.
struct MlMethod {
  MlSolver solver;
  double nees_sum = 0.0;
  ErrorVector inside{};
  std::optional<ErrorVector> error(const Rig& rig, const std::vector<Observation>& obs,
                                   const PoseSolution& start,
                                   const Rigid3& truth_ground_from_body) {
    if (start.status == PoseStatus::kInvalid) return std::nullopt;
    const MlSolution& sol = solver.solve(obs, start.world_from_body);
    if (sol.status == MlStatus::kFailed) return std::nullopt;
    const Rigid3 est = ground_from_body(rig, sol.world_from_body);
    const Mat6 cov = covariance_in_ground(rig, sol.covariance_world);
    const Vec6 e6 = pose_error_vector(est, truth_ground_from_body);
    nees_sum += e6.dot(cov.ldlt().solve(e6));
    const ErrorVector e = pose_error(est, truth_ground_from_body);
    const ErrorVector var = error_variances(cov, est);
    for (int k = 0; k < kNumErrorKeys; ++k)
      if (std::abs(e[k]) <= 3.0 * std::sqrt(var[k])) inside[k] += 1.0;
    return e;
  }
};

std::optional<ErrorVector> tm_error(const Rig& rig, const Rigid3& world_from_body,
                                    const std::vector<double>& xi, std::vector<Vec3>& points,
                                    const Rigid3& truth_ground_from_body) {
  const auto& model = rig.target.tm_points_in_body;
  points.resize(model.size());
  for (size_t i = 0; i < model.size(); ++i)
    points[i] = world_from_body * model[i] + Vec3(xi[3 * i], xi[3 * i + 1], xi[3 * i + 2]);
  const auto est = solve_tm(rig.target, points);
  if (!est) return std::nullopt;
  return pose_error(ground_from_body(rig, *est), truth_ground_from_body);
}

// Var[e_k] = sum_j (de_k / dxi_j)^2 sigma_j^2 by central differences at xi = 0.
template <typename ErrorFn>
void accumulate_prediction(const std::vector<double>& sigma, ErrorFn&& fn, ErrorVector& var,
                           int64_t& count) {
  std::vector<double> xi(sigma.size(), 0.0);
  ErrorVector v{};
  for (size_t j = 0; j < sigma.size(); ++j) {
    if (sigma[j] <= 0) continue;
    const double h = 1e-3 * sigma[j];
    xi[j] = h;
    const auto ep = fn(xi);
    xi[j] = -h;
    const auto em = fn(xi);
    xi[j] = 0.0;
    if (!ep || !em) continue;
    for (int k = 0; k < kNumErrorKeys; ++k) {
      const double dk = ((*ep)[k] - (*em)[k]) / (2 * h);
      v[k] += dk * dk * sigma[j] * sigma[j];
    }
  }
  for (int k = 0; k < kNumErrorKeys; ++k) var[k] += v[k];
  ++count;
}

}  // namespace

MonteCarloResult run_montecarlo(const Rig& rig, const SolverOptions& solver,
                                const MonteCarloOptions& opt) {
  MonteCarloResult result;
  result.options = opt;
  const int64_t instants = std::max<int64_t>(1, std::llround(opt.duration_s * opt.rate_hz));
  result.instants = instants;
  result.tm_noise_mm = opt.tm_noise_mm(mean_mm_per_px(rig));

  SolverOptions paper = solver, ls = solver;
  paper.center = CenterMethod::kPaper;
  ls.center = CenterMethod::kLeastSquares;
  PmMethod pm{PmSolver(rig.target, paper)};
  PmMethod pmls{PmSolver(rig.target, ls)};
  MlMethod ml{MlSolver(rig, solver)};
  // ML needs a noise model to weigh the spots by; calibration or beam errors alone give none.
  const bool has_ml = opt.noise_3d_mm > 0 || opt.noise_px > 0;
  const SpotNoise noise{opt.noise_3d_mm, opt.noise_px};
  const bool has_tm = rig.target.tm_points_in_body.size() >= 3;

  PerturbationModel model(rig, opt);
  const std::vector<double>& sigma = model.sigma();
  std::vector<double> tm_sigma(3 * rig.target.tm_points_in_body.size(), result.tm_noise_mm);

  ErrorAccumulator acc_pm, acc_ls, acc_tm, acc_ml;
  std::vector<double> xi(sigma.size(), 0.0), xi_tm(tm_sigma.size(), 0.0);
  std::vector<WorldSpot> spots;
  std::vector<Observation> observations;
  std::vector<Vec3> tm_points;
  std::normal_distribution<double> gauss(0.0, 1.0);

  auto truth_at = [&](int64_t i) {
    return opt.trajectory.ground_from_body(static_cast<double>(i) / opt.rate_hz);
  };

  for (int trial = 0; trial < opt.trials; ++trial) {
    // One stream per trial, so a trial's numbers do not depend on how many came before.
    std::mt19937_64 rng(opt.seed * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(trial));
    for (int j = 0; j < model.size(); ++j)
      if (model.is_per_trial(j))
        xi[static_cast<size_t>(j)] = sigma[static_cast<size_t>(j)] * gauss(rng);
    model.update_truth(xi);
    for (int64_t i = 0; i < instants; ++i) {
      for (int j = 0; j < model.size(); ++j)
        if (!model.is_per_trial(j))
          xi[static_cast<size_t>(j)] = sigma[static_cast<size_t>(j)] * gauss(rng);
      const Rigid3 truth = truth_at(i);
      const Rigid3 w = world_from_body(rig, truth);
      model.observe(w, xi, spots, has_ml ? &observations : nullptr);
      for (auto [method, acc] : {std::pair{&pm, &acc_pm}, std::pair{&pmls, &acc_ls}}) {
        const auto e = method->error(rig, spots, truth);
        if (e)
          acc->add(*e);
        else
          acc->add_failure();
      }
      if (has_ml) {
        // PM-LS's pose of this instant is the start.
        const auto e = ml.error(rig, observations, *pmls.last, truth);
        if (e)
          acc_ml.add(*e);
        else
          acc_ml.add_failure();
      }
      if (has_tm) {
        for (size_t j = 0; j < xi_tm.size(); ++j) xi_tm[j] = tm_sigma[j] * gauss(rng);
        const auto e = tm_error(rig, w, xi_tm, tm_points, truth);
        if (e)
          acc_tm.add(*e);
        else
          acc_tm.add_failure();
      }
    }
  }

  ErrorVector var_pm{}, var_ls{}, var_tm{};
  int64_t n_pm = 0, n_ls = 0, n_tm = 0;
  if (opt.predict) {
    std::vector<double> zero(sigma.size(), 0.0);
    for (int64_t i = 0; i < instants; ++i) {
      const Rigid3 truth = truth_at(i);
      const Rigid3 w = world_from_body(rig, truth);
      for (auto [method, var, n] :
           {std::tuple{&pm, &var_pm, &n_pm}, std::tuple{&pmls, &var_ls, &n_ls}}) {
        accumulate_prediction(
            sigma,
            [&, method = method](const std::vector<double>& x) {
              model.update_truth(x);
              model.observe(w, x, spots);
              return method->error(rig, spots, truth);
            },
            *var, *n);
      }
      if (has_tm) {
        accumulate_prediction(
            tm_sigma,
            [&](const std::vector<double>& x) { return tm_error(rig, w, x, tm_points, truth); },
            var_tm, n_tm);
      }
    }
  }

  auto make = [&](const char* name, const ErrorAccumulator& acc, const ErrorVector& var,
                  int64_t n) {
    MethodResult m;
    m.name = name;
    m.errors = acc.stats();
    m.has_prediction = opt.predict && n > 0;
    for (int k = 0; k < kNumErrorKeys; ++k)
      m.predicted_rms[k] = n > 0 ? std::sqrt(var[k] / static_cast<double>(n)) : 0.0;
    return m;
  };
  result.methods.push_back(make("PM", acc_pm, var_pm, n_pm));
  result.methods.push_back(make("PM-LS", acc_ls, var_ls, n_ls));
  if (has_ml) {
    // No first-order prediction for ML: the Cramer-Rao bound below is its prediction.
    MethodResult m = make("ML", acc_ml, ErrorVector{}, 0);
    m.has_covariance = acc_ml.samples() > 0;
    if (acc_ml.samples() > 0) {
      m.nees_mean = ml.nees_sum / static_cast<double>(acc_ml.samples());
      for (int k = 0; k < kNumErrorKeys; ++k)
        m.within_3sigma[k] = ml.inside[k] / static_cast<double>(acc_ml.samples());
    }
    result.methods.push_back(m);
    const CrlbSummary b = trajectory_crlb(rig, opt.trajectory, opt.rate_hz, opt.duration_s, noise);
    result.has_crlb = b.failures < b.instants;
    result.crlb_rms = b.rms;
  }
  if (has_tm) result.methods.push_back(make("TM", acc_tm, var_tm, n_tm));
  return result;
}

}  // namespace planepose
