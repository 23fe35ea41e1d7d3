// Maximum-likelihood refinement of the 6-DoF pose (Ceres), its covariance and the Cramer-Rao
// bound: one forward model with its analytic Jacobian (predict_observation) serves all three,
// so the bound, the covariance and the estimator cannot disagree about the geometry.
#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "planepose/solver.hpp"

namespace planepose {

const char* to_string(MlStatus s) {
  switch (s) {
    case MlStatus::kOk:
      return "ok";
    case MlStatus::kOutliers:
      return "outliers";
    case MlStatus::kInconsistent:
      return "inconsistent";
    case MlStatus::kFailed:
      return "failed";
  }
  return "?";
}

Observation image_observation(const Spot& spot, const SpotLabel& label, int camera, int wall) {
  Observation o;
  o.label = label;
  o.wall = wall;
  o.camera = camera;
  o.space = ObservationSpace::kImage;
  o.value = spot.pixel;
  o.covariance << spot.sigma_u_px * spot.sigma_u_px, spot.cov_uv_px2, spot.cov_uv_px2,
      spot.sigma_v_px * spot.sigma_v_px;
  return o;
}

Observation wall_observation(const PredictedSpot& spot, const Mat2& covariance) {
  Observation o;
  o.label = spot.label;
  o.wall = spot.wall;
  o.space = ObservationSpace::kWall;
  o.value = spot.point_in_wall.head<2>();
  o.covariance = covariance;
  return o;
}

namespace {

// d distort / d xn (OpenCV's five-coefficient model).
Mat2 distortion_jacobian(const Distortion& d, const Vec2& xn) {
  const double u = xn.x(), v = xn.y();
  const double r2 = u * u + v * v;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double dradial = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3);  // d radial / d r2
  Mat2 j;
  j(0, 0) = radial + 2.0 * u * u * dradial + 2.0 * d.p1 * v + 6.0 * d.p2 * u;
  j(0, 1) = 2.0 * u * v * dradial + 2.0 * d.p1 * u + 2.0 * d.p2 * v;
  j(1, 0) = j(0, 1);
  j(1, 1) = radial + 2.0 * v * v * dradial + 6.0 * d.p1 * v + 2.0 * d.p2 * u;
  return j;
}

// Left Jacobian of SO(3): exp(w + dw) = exp(J_l(w) dw) exp(w) to first order.
Mat3 left_jacobian(const Vec3& w) {
  const double t2 = w.squaredNorm();
  const Mat3 k = skew(w);
  if (t2 < 1e-12) return Mat3::Identity() + 0.5 * k;
  const double t = std::sqrt(t2);
  return Mat3::Identity() + (1.0 - std::cos(t)) / t2 * k + (t - std::sin(t)) / (t2 * t) * k * k;
}

// W with W^T W = C^-1: whitens a residual of covariance C. False for a covariance that is not
// positive definite.
bool whitening(const Mat2& c, Mat2* w) {
  Eigen::LLT<Mat2> llt(c);  // C = L L^T -> W = L^-1
  if (llt.info() != Eigen::Success || !(c.determinant() > 0)) return false;
  *w = llt.matrixL().solve(Mat2::Identity());
  return true;
}

}  // namespace

bool predict_observation(const Rig& rig, const Observation& obs, const Rigid3& world_from_body,
                         Vec2* predicted, Mat26* jacobian) {
  const SpotLabel& l = obs.label;
  if (l.disk < 0 || l.disk >= static_cast<int>(rig.target.disks.size())) return false;
  const Disk& disk = rig.target.disks[static_cast<size_t>(l.disk)];
  if (l.beam < 0 || l.beam >= static_cast<int>(disk.beam_directions_in_body.size())) return false;
  if (obs.wall < 0 || obs.wall >= static_cast<int>(rig.walls.size())) return false;
  const Rigid3& world_from_wall = rig.walls[static_cast<size_t>(obs.wall)].world_from_wall;
  const Mat3 wall_from_world = world_from_wall.rotation.transpose();

  const Vec3 rc = world_from_body.rotation * disk.center_in_body;
  const Vec3 dir =
      (l.end > 0 ? 1.0 : -1.0) *
      (world_from_body.rotation * disk.beam_directions_in_body[static_cast<size_t>(l.beam)]);
  const Vec3 o = wall_from_world * (rc + world_from_body.translation - world_from_wall.translation);
  const Vec3 d = wall_from_world * dir;
  if (std::abs(d.z()) < 1e-12) return false;
  const double lambda = -o.z() / d.z();
  if (!(lambda > 0.0)) return false;
  Vec3 p = o + lambda * d;
  p.z() = 0.0;

  Eigen::Matrix<double, 2, 6> jw;  // d p.xy / d (dtheta, dt)
  if (jacobian) {
    // Left perturbation: d(R c) = -[R c]x dtheta, d(dir) = -[dir]x dtheta, d(origin) += dt.
    Eigen::Matrix<double, 3, 6> dof, ddf;
    dof.leftCols<3>() = -wall_from_world * skew(rc);
    dof.rightCols<3>() = wall_from_world;
    ddf.leftCols<3>() = -wall_from_world * skew(dir);
    ddf.rightCols<3>().setZero();
    const Eigen::Matrix<double, 1, 6> dl = -(dof.row(2) + lambda * ddf.row(2)) / d.z();
    const Eigen::Matrix<double, 3, 6> dp = dof + lambda * ddf + d * dl;
    jw = dp.topRows<2>();
  }

  if (obs.space == ObservationSpace::kWall) {
    *predicted = p.head<2>();
    if (jacobian) *jacobian = jw;
    return true;
  }
  if (obs.camera < 0 || obs.camera >= static_cast<int>(rig.cameras.size())) return false;
  const Camera& cam = rig.cameras[static_cast<size_t>(obs.camera)];
  if (cam.wall != obs.wall) return false;
  const CameraModel& m = cam.model;
  const Vec3 pc = m.camera_from_wall * p;
  if (!(pc.z() > 0.0)) return false;
  const Vec2 xn(pc.x() / pc.z(), pc.y() / pc.z());
  const Vec2 xd = distort(m.distortion, xn);
  const Intrinsics& k = m.intrinsics;
  *predicted = Vec2(k.fx * xd.x() + k.cx, k.fy * xd.y() + k.cy);
  if (jacobian) {
    Eigen::Matrix<double, 2, 3> dxn;
    const double iz = 1.0 / pc.z();
    dxn << iz, 0.0, -xn.x() * iz, 0.0, iz, -xn.y() * iz;
    const Mat2 dpix_dxd = Eigen::Vector2d(k.fx, k.fy).asDiagonal();
    *jacobian = dpix_dxd * distortion_jacobian(m.distortion, xn) * dxn *
                m.camera_from_wall.rotation.leftCols<2>() * jw;
  }
  return true;
}

PoseCrlb pose_crlb(const Rig& rig, const Rigid3& world_from_body,
                   std::span<const Observation> observations) {
  PoseCrlb out;
  for (const Observation& o : observations) {
    Vec2 pred;
    Mat26 j;
    Mat2 w;
    if (!predict_observation(rig, o, world_from_body, &pred, &j) || !whitening(o.covariance, &w))
      return out;
    const Mat26 wj = w * j;
    out.information.noalias() += wj.transpose() * wj;
  }
  Eigen::LDLT<Mat6> ldlt(out.information);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return out;
  // Reject a numerically singular information (an unobservable direction): its smallest
  // pivot relative to the largest.
  const auto dvec = ldlt.vectorD();
  if (!(dvec.minCoeff() > 1e-12 * dvec.maxCoeff())) return out;
  out.covariance = ldlt.solve(Mat6::Identity());
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose()).eval();
  out.ok = true;
  return out;
}

Mat6 covariance_in_ground(const Rig& rig, const Mat6& covariance_world) {
  // ground_from_body = ground_from_world * world_from_body: a world-frame left perturbation
  // (dtheta, dt) becomes (G dtheta, G dt) with G the rotation of ground_from_world.
  Mat6 b = Mat6::Zero();
  b.topLeftCorner<3, 3>() = rig.world_from_ground.rotation.transpose();
  b.bottomRightCorner<3, 3>() = b.topLeftCorner<3, 3>();
  return b * covariance_world * b.transpose();
}

double chi2_upper_tail(double x, int dof) {
  if (dof <= 0) return 1.0;
  if (!(x > 0.0)) return 1.0;
  // Regularised upper incomplete gamma Q(a, z), a = dof/2, z = x/2: the series for P below
  // a + 1, the continued fraction (modified Lentz) above.
  const double a = 0.5 * dof, z = 0.5 * x;
  const double log_prefix = a * std::log(z) - z - std::lgamma(a);
  if (z < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 500; ++n) {
      term *= z / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-15) break;
    }
    return std::clamp(1.0 - sum * std::exp(log_prefix), 0.0, 1.0);
  }
  constexpr double tiny = 1e-300;
  double b = z + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 500; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < 1e-15) break;
  }
  return std::clamp(std::exp(log_prefix) * h, 0.0, 1.0);
}

namespace {

// The whitened residual of one observation; parameters (w, t) with world_from_body =
// (exp(w) R0, t), R0 the rotation of the start (the solve stays within a few sigma of it, far
// from the rotation vector's singularity at pi).
class SpotCost final : public ceres::SizedCostFunction<2, 6> {
 public:
  SpotCost(const Rig* rig, const Mat3* r0) : rig_(rig), r0_(r0) {}
  void set(const Observation* obs, const Mat2& whiten) {
    obs_ = obs;
    whiten_ = whiten;
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* x = parameters[0];
    const Vec3 w(x[0], x[1], x[2]);
    const Rigid3 pose{exp_so3(w) * *r0_, Vec3(x[3], x[4], x[5])};
    Vec2 pred;
    Mat26 j;
    const bool want_j = jacobians && jacobians[0];
    if (!predict_observation(*rig_, *obs_, pose, &pred, want_j ? &j : nullptr)) return false;
    Eigen::Map<Vec2> r(residuals);
    r = whiten_ * (pred - obs_->value);
    if (want_j) {
      Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> out(jacobians[0]);
      const Mat26 wj = whiten_ * j;
      out.leftCols<3>() = wj.leftCols<3>() * left_jacobian(w);
      out.rightCols<3>() = wj.rightCols<3>();
    }
    return true;
  }

 private:
  const Rig* rig_;
  const Mat3* r0_;
  const Observation* obs_ = nullptr;
  Mat2 whiten_ = Mat2::Identity();
};

}  // namespace

struct MlSolver::Impl {
  const Rig& rig;
  SolverOptions options;
  Mat3 r0 = Mat3::Identity();
  double x[6] = {0, 0, 0, 0, 0, 0};
  std::vector<std::unique_ptr<SpotCost>> costs;  // one per observation slot, reused
  std::vector<Mat2> whiten;
  std::vector<char> usable;
  ceres::HuberLoss huber;
  ceres::Solver::Options solver_options;
  MlSolution solution;

  Impl(const Rig& r, const SolverOptions& o) : rig(r), options(o), huber(o.ml_robust_sigma) {
    solver_options.linear_solver_type = ceres::DENSE_QR;
    solver_options.max_num_iterations = options.ml_max_iterations;
    solver_options.num_threads = 1;
    solver_options.logging_type = ceres::SILENT;
    solver_options.minimizer_progress_to_stdout = false;
    // Converged once a step changes the pose far below its noise (mm, rad).
    solver_options.function_tolerance = 1e-10;
    solver_options.parameter_tolerance = 1e-10;
    solver_options.gradient_tolerance = 1e-12;
    const size_t slots = static_cast<size_t>(std::max(rig.spots_expected(), 1));
    reserve(slots);
  }

  void reserve(size_t n) {
    while (costs.size() < n) costs.push_back(std::make_unique<SpotCost>(&rig, &r0));
    whiten.resize(std::max(whiten.size(), n));
    solution.outlier.reserve(n);
    solution.normalized_residual.reserve(n);
    usable.reserve(n);
  }

  Rigid3 pose() const { return {exp_so3(Vec3(x[0], x[1], x[2])) * r0, Vec3(x[3], x[4], x[5])}; }

  // One Ceres solve over the observations not flagged; robust or plain least squares.
  bool run(std::span<const Observation> obs, bool robust) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.enable_fast_removal = false;
    ceres::Problem problem(po);
    int n = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      if (!usable[i] || solution.outlier[i]) continue;
      costs[i]->set(&obs[i], whiten[i]);
      problem.AddResidualBlock(costs[i].get(), robust ? &huber : nullptr, x);
      ++n;
    }
    if (2 * n < 6) return false;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    solution.iterations += static_cast<int>(summary.iterations.size());
    return summary.IsSolutionUsable();
  }

  // Re-expresses the parameters around the current rotation (keeps w small).
  void recentre() {
    r0 = pose().rotation;
    x[0] = x[1] = x[2] = 0.0;
  }

  const MlSolution& solve(std::span<const Observation> obs, const Rigid3& initial) {
    MlSolution& s = solution;
    reserve(obs.size());
    s.status = MlStatus::kFailed;
    s.world_from_body = initial;
    s.covariance_world.setZero();
    s.outlier.assign(obs.size(), 0);
    s.normalized_residual.assign(obs.size(), 0.0);
    s.chi2 = 0.0;
    s.dof = 0;
    s.p_value = 1.0;
    s.rms = 0.0;
    s.used = 0;
    s.iterations = 0;
    usable.assign(obs.size(), 0);
    for (size_t i = 0; i < obs.size(); ++i) usable[i] = whitening(obs[i].covariance, &whiten[i]);

    r0 = initial.rotation;
    x[0] = x[1] = x[2] = 0.0;
    x[3] = initial.translation.x();
    x[4] = initial.translation.y();
    x[5] = initial.translation.z();
    if (!run(obs, true)) return s;
    recentre();

    // Flag what the chi-square test (2 dof: P(r^2 >= q) = exp(-q/2)) rejects; re-solve plain
    // least squares without it, or where a spot sat in Huber's linear part.
    const double outlier_q = -2.0 * std::log(options.ml_outlier_p);
    const double huber_q = options.ml_robust_sigma * options.ml_robust_sigma;
    bool refit = false;
    Rigid3 p = pose();
    for (size_t i = 0; i < obs.size(); ++i) {
      Vec2 pred;
      if (!usable[i] || !predict_observation(rig, obs[i], p, &pred)) {
        refit = refit || usable[i];
        s.outlier[i] = 1;
        continue;
      }
      const double r2 = (whiten[i] * (pred - obs[i].value)).squaredNorm();
      if (r2 > outlier_q) s.outlier[i] = 1;
      if (r2 > huber_q || s.outlier[i]) refit = true;
    }
    if (refit) {
      if (!run(obs, false)) return s;
      recentre();
      p = pose();
    }

    // Covariance (J^T J)^-1 and the chi-square of the inliers at the solution.
    Mat6 info = Mat6::Zero();
    double sum_sq_units = 0.0;
    for (size_t i = 0; i < obs.size(); ++i) {
      Vec2 pred;
      Mat26 j;
      if (!usable[i] || !predict_observation(rig, obs[i], p, &pred, &j)) {
        s.outlier[i] = 1;
        continue;
      }
      const Vec2 r = whiten[i] * (pred - obs[i].value);
      s.normalized_residual[i] = r.norm();
      if (s.outlier[i]) continue;
      const Mat26 wj = whiten[i] * j;
      info.noalias() += wj.transpose() * wj;
      s.chi2 += r.squaredNorm();
      sum_sq_units += (pred - obs[i].value).squaredNorm();
      ++s.used;
    }
    s.world_from_body = p;
    s.dof = 2 * s.used - 6;
    if (s.dof < 0) return s;
    Eigen::LDLT<Mat6> ldlt(info);
    const auto dvec = ldlt.vectorD();
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive() ||
        !(dvec.minCoeff() > 1e-12 * dvec.maxCoeff()))
      return s;
    s.covariance_world = ldlt.solve(Mat6::Identity());
    s.covariance_world = 0.5 * (s.covariance_world + s.covariance_world.transpose()).eval();
    s.rms = std::sqrt(sum_sq_units / s.used);
    s.p_value = chi2_upper_tail(s.chi2, s.dof);
    const int outliers = static_cast<int>(obs.size()) - s.used;
    // Many "outliers" at once are not outliers: the assignment or the noise model is wrong.
    if ((s.dof > 0 && s.p_value < options.ml_consistency_p) ||
        outliers > std::max<int>(1, static_cast<int>(obs.size()) / 4))
      s.status = MlStatus::kInconsistent;
    else
      s.status = outliers > 0 ? MlStatus::kOutliers : MlStatus::kOk;
    return s;
  }
};

MlSolver::MlSolver(const Rig& rig, const SolverOptions& options)
    : impl_(std::make_unique<Impl>(rig, options)) {}
MlSolver::~MlSolver() = default;
MlSolver::MlSolver(MlSolver&&) noexcept = default;
MlSolver& MlSolver::operator=(MlSolver&&) noexcept = default;

const MlSolution& MlSolver::solve(std::span<const Observation> observations,
                                  const Rigid3& initial_world_from_body) {
  return impl_->solve(observations, initial_world_from_body);
}

const SolverOptions& MlSolver::options() const {
  return impl_->options;
}

}  // namespace planepose
