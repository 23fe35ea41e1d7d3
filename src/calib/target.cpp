// The target's geometry from spots at known attitudes: a joint adjustment of the disk centres
// and the beam ends' directions in the body frame, then each beam's straightness and its angle
// from the disk plane with their uncertainty.
#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>

#include <array>
#include <cmath>
#include <cstdio>
#include <map>

#include "planepose/calib.hpp"
#include "projection.hpp"

namespace planepose {

namespace {

constexpr double kArcsec = 180.0 / kPi * 3600.0;

// A spot's pixel from the beam end: centre c and direction d in body, through the pose to the
// camera's wall plane (z_wall = 0), then into the camera.
struct SpotResidual {
  Mat3 wall_from_body_r;  // rotation
  Vec3 wall_from_body_t;
  Mat3 camera_from_wall_r;
  Vec3 camera_from_wall_t;
  std::array<double, 9> intr;
  Vec2 observed;
  double inv_sigma;
  template <class T>
  bool operator()(const T* c, const T* d, T* res) const {
    T o[3], v[3];
    for (int i = 0; i < 3; ++i) {
      o[i] = T(wall_from_body_t[i]);
      v[i] = T(0);
      for (int j = 0; j < 3; ++j) {
        o[i] += T(wall_from_body_r(i, j)) * c[j];
        v[i] += T(wall_from_body_r(i, j)) * d[j];
      }
    }
    if (v[2] == T(0)) return false;
    const T t = -o[2] / v[2];
    const T w[3] = {o[0] + t * v[0], o[1] + t * v[1], T(0)};
    T p[3];
    for (int i = 0; i < 3; ++i) {
      p[i] = T(camera_from_wall_t[i]);
      for (int j = 0; j < 2; ++j) p[i] += T(camera_from_wall_r(i, j)) * w[j];
    }
    T in[9];
    for (int i = 0; i < 9; ++i) in[i] = T(intr[static_cast<size_t>(i)]);
    T uv[2];
    calib_detail::pixel_of(in, p, uv);
    res[0] = (uv[0] - T(observed.x())) * T(inv_sigma);
    res[1] = (uv[1] - T(observed.y())) * T(inv_sigma);
    return true;
  }
};

double angle_between(const Vec3& a, const Vec3& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

std::string TargetCalibOptions::check() const {
  if (auto e = check_positive("target", "pixel_sigma_px", pixel_sigma_px); !e.empty()) return e;
  if (min_poses < 2) return "target.min_poses: expected an integer >= 2";
  if (min_spots_per_end < 2) return "target.min_spots_per_end: expected an integer >= 2";
  if (auto e = check_positive("target", "bent_sigmas", bent_sigmas); !e.empty()) return e;
  return check_positive("target", "max_rms_px", max_rms_px);
}

TargetCalibration calibrate_target(const Rig& rig, const std::vector<Rigid3>& world_from_body,
                                   const std::vector<TargetObservation>& obs,
                                   const TargetCalibOptions& o) {
  if (const std::string e = o.check(); !e.empty()) throw std::invalid_argument(e);
  if (static_cast<int>(world_from_body.size()) < o.min_poses)
    throw CalibInputError("", 0,
                          std::to_string(world_from_body.size()) +
                              " attitudes, expected at least " + std::to_string(o.min_poses),
                          "record the target at more attitudes spread over the motion range");
  const auto& disks = rig.target.disks;
  // Parameters: centres per disk, a direction per beam end (index disk, beam, end).
  std::vector<std::array<double, 3>> centre(disks.size());
  std::map<std::array<int, 3>, std::array<double, 3>> dir;
  std::map<std::array<int, 3>, int> count;
  for (size_t k = 0; k < disks.size(); ++k) {
    for (int i = 0; i < 3; ++i) centre[k][static_cast<size_t>(i)] = disks[k].center_in_body[i];
    for (size_t b = 0; b < disks[k].beam_directions_in_body.size(); ++b)
      for (int end : {+1, -1}) {
        const Vec3 d = end * disks[k].beam_directions_in_body[b];
        dir[{static_cast<int>(k), static_cast<int>(b), end}] = {d.x(), d.y(), d.z()};
      }
  }
  for (const TargetObservation& ob : obs) {
    if (ob.pose < 0 || ob.pose >= static_cast<int>(world_from_body.size()) || ob.camera < 0 ||
        ob.camera >= static_cast<int>(rig.cameras.size()) ||
        !dir.count({ob.label.disk, ob.label.beam, ob.label.end}))
      throw CalibInputError("", 0, "an observation names a pose, camera or beam the rig lacks",
                            "label spots with the rig's disks, beams and ends (+1/-1)");
    ++count[{ob.label.disk, ob.label.beam, ob.label.end}];
  }
  double sigma = o.pixel_sigma_px;
  TargetCalibration out;
  // The problem outlives the solve: Ceres' covariance reads through it.
  auto build_and_solve = [&](ceres::Problem& problem, bool covariance, ceres::Covariance* cov) {
    for (auto& c : centre) problem.AddParameterBlock(c.data(), 3);
    for (auto& [key, d] : dir) {
      problem.AddParameterBlock(d.data(), 3, new ceres::SphereManifold<3>());
      if (count[key] == 0) problem.SetParameterBlockConstant(d.data());
    }
    for (const TargetObservation& ob : obs) {
      const Camera& cam = rig.cameras[static_cast<size_t>(ob.camera)];
      const Wall& wall = rig.walls[static_cast<size_t>(cam.wall)];
      const Rigid3 wall_from_body =
          wall.world_from_wall.inverse() * world_from_body[static_cast<size_t>(ob.pose)];
      const Intrinsics& k = cam.model.intrinsics;
      const Distortion& ds = cam.model.distortion;
      auto* r = new SpotResidual{wall_from_body.rotation,
                                 wall_from_body.translation,
                                 cam.model.camera_from_wall.rotation,
                                 cam.model.camera_from_wall.translation,
                                 {k.fx, k.fy, k.cx, k.cy, ds.k1, ds.k2, ds.p1, ds.p2, ds.k3},
                                 ob.pixel,
                                 1.0 / sigma};
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SpotResidual, 2, 3, 3>(r), nullptr,
                               centre[static_cast<size_t>(ob.label.disk)].data(),
                               dir[{ob.label.disk, ob.label.beam, ob.label.end}].data());
    }
    const ceres::Solver::Options so = calib_detail::solver_options(ceres::DENSE_QR);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    bool ok = summary.IsSolutionUsable();
    if (covariance && ok) {
      std::vector<std::pair<const double*, const double*>> blocks;
      for (auto& c : centre) blocks.emplace_back(c.data(), c.data());
      for (size_t k = 0; k < disks.size(); ++k)
        for (size_t b = 0; b < disks[k].beam_directions_in_body.size(); ++b) {
          double* p = dir[{static_cast<int>(k), static_cast<int>(b), +1}].data();
          double* m = dir[{static_cast<int>(k), static_cast<int>(b), -1}].data();
          blocks.emplace_back(p, p);
          blocks.emplace_back(m, m);
          blocks.emplace_back(p, m);
        }
      ok = cov->Compute(blocks, &problem);
    }
    // RMS of the pixel residuals (per coordinate).
    double ss = 0;
    for (const TargetObservation& ob : obs) {
      const Camera& cam = rig.cameras[static_cast<size_t>(ob.camera)];
      const Rigid3 wfb = rig.walls[static_cast<size_t>(cam.wall)].world_from_wall.inverse() *
                         world_from_body[static_cast<size_t>(ob.pose)];
      const auto& c = centre[static_cast<size_t>(ob.label.disk)];
      const auto& d = dir[{ob.label.disk, ob.label.beam, ob.label.end}];
      const Vec3 og = wfb * Vec3(c[0], c[1], c[2]);
      const Vec3 v = wfb.rotation * Vec3(d[0], d[1], d[2]);
      const auto px = project_wall_point(cam.model, og - og.z() / v.z() * v);
      ss += px ? (*px - ob.pixel).squaredNorm() : 1e6;
    }
    out.rms_px = obs.empty() ? 0 : std::sqrt(ss / (2.0 * obs.size()));
    return ok;
  };
  for (const auto& [key, n] : count)
    if (n < o.min_spots_per_end)
      throw CalibInputError("", 0,
                            "beam end " + disks[static_cast<size_t>(key[0])].id +
                                std::to_string(key[1] + 1) + (key[2] > 0 ? "+" : "-") + " has " +
                                std::to_string(n) + " spots, expected at least " +
                                std::to_string(o.min_spots_per_end),
                            "use attitudes where that beam's spot stays on a wall in view");
  ceres::Covariance::Options co;
  ceres::Covariance cov0(co);
  {
    ceres::Problem first;
    build_and_solve(first, false, &cov0);
  }
  // Weight by the residuals' own scale where it is larger than the stated centroid noise.
  const int params = 3 * static_cast<int>(disks.size()) + 2 * static_cast<int>(count.size());
  const double dof = std::max(1.0, 2.0 * obs.size() - params);
  sigma = std::max(o.pixel_sigma_px, out.rms_px * std::sqrt(2.0 * obs.size() / dof));
  ceres::Covariance cov(co);
  ceres::Problem problem;
  const bool cov_ok = build_and_solve(problem, true, &cov);
  if (!cov_ok) out.problems.push_back("the covariance could not be computed");
  out.observations = static_cast<int>(obs.size());

  out.target = rig.target;
  for (size_t k = 0; k < disks.size(); ++k) {
    DiskCalib dc;
    const auto& c = centre[k];
    dc.center_in_body = Vec3(c[0], c[1], c[2]);
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> cc;
    if (cov_ok && cov.GetCovarianceBlock(c.data(), c.data(), cc.data()))
      dc.center_sigma_mm = cc.diagonal().cwiseMax(0).cwiseSqrt();
    // Fan plane: the TLS plane through the centre of every end's direction.
    Mat3 s = Mat3::Zero();
    const size_t nb = disks[k].beam_directions_in_body.size();
    for (size_t b = 0; b < nb; ++b)
      for (int end : {+1, -1}) {
        const auto& d = dir[{static_cast<int>(k), static_cast<int>(b), end}];
        const Vec3 u(d[0], d[1], d[2]);
        s += u * u.transpose();
      }
    Vec3 n = Eigen::SelfAdjointEigenSolver<Mat3>(s).eigenvectors().col(0);
    if (n.dot(disks[k].normal_in_body) < 0) n = -n;
    dc.normal_in_body = n;
    out.target.disks[k].center_in_body = dc.center_in_body;
    out.target.disks[k].normal_in_body = n;
    out.disks.push_back(dc);
    for (size_t b = 0; b < nb; ++b) {
      BeamCalib bc;
      bc.disk = static_cast<int>(k);
      bc.beam = static_cast<int>(b);
      auto& dp = dir[{bc.disk, bc.beam, +1}];
      auto& dm = dir[{bc.disk, bc.beam, -1}];
      bc.plus_in_body = Vec3(dp[0], dp[1], dp[2]);
      bc.minus_in_body = Vec3(dm[0], dm[1], dm[2]);
      bc.spots = count[{bc.disk, bc.beam, +1}] + count[{bc.disk, bc.beam, -1}];
      const Vec3 mean = (bc.plus_in_body - bc.minus_in_body).normalized();
      bc.line_in_body = mean;
      out.target.disks[k].beam_directions_in_body[b] = mean;
      bc.straightness_arcsec = angle_between(bc.plus_in_body, -bc.minus_in_body) * kArcsec;
      bc.off_plane_arcsec = std::asin(std::clamp(n.dot(mean), -1.0, 1.0)) * kArcsec;
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> cpp, cmm, cpm;
      if (cov_ok && cov.GetCovarianceBlock(dp.data(), dp.data(), cpp.data()) &&
          cov.GetCovarianceBlock(dm.data(), dm.data(), cmm.data()) &&
          cov.GetCovarianceBlock(dp.data(), dm.data(), cpm.data())) {
        bc.direction_sigma_arcsec = cpp.diagonal().cwiseMax(0).cwiseSqrt() * kArcsec;
        Eigen::Matrix<double, 6, 6> c6;
        c6 << cpp, cpm, cpm.transpose(), cmm;
        // Straightness: its spread is that of (plus + minus) across the beam (a vector, so its
        // norm's sigma is taken as the RMS of the two transverse components).
        const Vec3 e1 = mean.cross(n).normalized(), e2 = n;
        Eigen::Matrix<double, 2, 6> J;
        J << e1.transpose(), e1.transpose(), e2.transpose(), e2.transpose();
        const Eigen::Matrix2d cs = J * c6 * J.transpose();
        bc.straightness_sigma_arcsec = std::sqrt(0.5 * cs.trace()) * kArcsec;
        // The beam's line (mean of the ends): a centre offset tilts both ends alike, so the
        // line is far better determined than either end.
        Eigen::Matrix<double, 2, 6> Jl;
        Jl << 0.5 * e1.transpose(), -0.5 * e1.transpose(), 0.5 * e2.transpose(),
            -0.5 * e2.transpose();
        const Eigen::Matrix2d cl = Jl * c6 * Jl.transpose();
        bc.line_sigma_arcsec = std::sqrt(cl.trace()) * kArcsec;
        // Off-plane: the mean line's component along the normal.
        Eigen::Matrix<double, 1, 6> Jn;
        Jn << 0.5 * n.transpose(), -0.5 * n.transpose();
        bc.off_plane_sigma_arcsec = std::sqrt((Jn * c6 * Jn.transpose())(0, 0)) * kArcsec;
      }
      bc.bent = bc.straightness_sigma_arcsec > 0 &&
                bc.straightness_arcsec > o.bent_sigmas * bc.straightness_sigma_arcsec;
      out.beams.push_back(bc);
    }
  }
  if (out.rms_px > o.max_rms_px) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "spot residual RMS %.3f px exceeds %.3f px", out.rms_px,
                  o.max_rms_px);
    out.problems.push_back(buf);
  }
  out.passed = out.problems.empty();
  return out;
}

}  // namespace planepose
