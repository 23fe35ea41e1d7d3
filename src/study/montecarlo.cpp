#include <algorithm>
#include <cmath>
#include <random>

#include "planepose/study.hpp"

namespace planepose {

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
  void observe(const Rigid3& world_from_body, const std::vector<double>& xi,
               std::vector<WorldSpot>& out) const {
    out.clear();
    for (const PredictedSpot& s : predict_spots(truth_, world_from_body)) {
      const int slot = 2 * (beam_offset_[static_cast<size_t>(s.label.disk)] + s.label.beam) +
                       (s.label.end > 0 ? 0 : 1);
      Vec3 p = s.point_in_world;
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
        }
        if (!seen) continue;
      }
      const Mat3& wall_rotation = rig_.walls[static_cast<size_t>(s.wall)].world_from_wall.rotation;
      p += xi[static_cast<size_t>(spot3d_ + 2 * slot)] * wall_rotation.col(0) +
           xi[static_cast<size_t>(spot3d_ + 2 * slot + 1)] * wall_rotation.col(1);
      out.push_back({s.label, s.wall, p});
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

struct Accumulator {
  ErrorVector sum{}, sumsq{}, maxabs{};
  int64_t n = 0, failures = 0;
  void add(const ErrorVector& e) {
    for (int k = 0; k < kNumErrorKeys; ++k) {
      sum[k] += e[k];
      sumsq[k] += e[k] * e[k];
      maxabs[k] = std::max(maxabs[k], std::abs(e[k]));
    }
    ++n;
  }
  ErrorStats stats() const {
    ErrorStats s;
    s.samples = n;
    s.failures = failures;
    if (n == 0) return s;
    for (int k = 0; k < kNumErrorKeys; ++k) {
      s.max[k] = maxabs[k];
      s.mean[k] = sum[k] / static_cast<double>(n);
      s.rms[k] = std::sqrt(sumsq[k] / static_cast<double>(n));
      const double var = sumsq[k] / static_cast<double>(n) - s.mean[k] * s.mean[k];
      s.std[k] =
          n > 1
              ? std::sqrt(std::max(0.0, var) * static_cast<double>(n) / static_cast<double>(n - 1))
              : 0.0;
    }
    return s;
  }
};

// One method of the study: a function from (instant truth, perturbation) to a pose error.
struct PmMethod {
  PmSolver solver;
  std::optional<ErrorVector> error(const Rig& rig, const std::vector<WorldSpot>& spots,
                                   const Rigid3& truth_ground_from_body) {
    const PoseSolution sol = solver.solve(spots, &rig.world_from_ground);
    if (sol.status == PoseStatus::kInvalid) return std::nullopt;
    return pose_error(ground_from_body(rig, sol.world_from_body), truth_ground_from_body);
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
  const bool has_tm = rig.target.tm_points_in_body.size() >= 3;

  PerturbationModel model(rig, opt);
  const std::vector<double>& sigma = model.sigma();
  std::vector<double> tm_sigma(3 * rig.target.tm_points_in_body.size(), result.tm_noise_mm);

  Accumulator acc_pm, acc_ls, acc_tm;
  std::vector<double> xi(sigma.size(), 0.0), xi_tm(tm_sigma.size(), 0.0);
  std::vector<WorldSpot> spots;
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
      model.observe(w, xi, spots);
      for (auto [method, acc] : {std::pair{&pm, &acc_pm}, std::pair{&pmls, &acc_ls}}) {
        const auto e = method->error(rig, spots, truth);
        if (e)
          acc->add(*e);
        else
          ++acc->failures;
      }
      if (has_tm) {
        for (size_t j = 0; j < xi_tm.size(); ++j) xi_tm[j] = tm_sigma[j] * gauss(rng);
        const auto e = tm_error(rig, w, xi_tm, tm_points, truth);
        if (e)
          acc_tm.add(*e);
        else
          ++acc_tm.failures;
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

  auto make = [&](const char* name, const Accumulator& acc, const ErrorVector& var, int64_t n) {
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
  if (has_tm) result.methods.push_back(make("TM", acc_tm, var_tm, n_tm));
  return result;
}

}  // namespace planepose
