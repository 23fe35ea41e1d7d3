// The ground frame (paper 3.1: body and ground frames coincide at the zero instant): from prisms
// on the vehicle surveyed at its zero pose, or from poses measured while it stood there.
#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>

#include "planepose/calib.hpp"

namespace planepose {

namespace {

constexpr double kArcsecPerRad = 180.0 / kPi * 3600.0;

std::string fmt(const char* f, double a, double b) {
  char buf[200];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

}  // namespace

ZeroCalibration zero_from_prisms(const std::vector<SurveyedPoint>& in_body,
                                 const std::vector<SurveyedPoint>& in_world, double max_rms_mm,
                                 const std::string& source) {
  std::vector<Vec3> a, b;
  ZeroCalibration out;
  for (const SurveyedPoint& w : in_world)
    for (const SurveyedPoint& p : in_body)
      if (p.id == w.id) {
        a.push_back(p.position_mm);
        b.push_back(w.position_mm);
        out.ids.push_back(p.id);
      }
  if (a.size() < 3)
    throw CalibInputError(source, 0,
                          std::to_string(a.size()) +
                              " prisms have both body coordinates and a "
                              "measurement, expected at least 3",
                          "the two files must use the same prism ids");
  check_extent_mm(a, 50.0, source, "the prisms' body coordinates");
  check_extent_mm(b, 50.0, source, "the measured prisms");
  const auto t = absolute_orientation(a, b);
  if (!t)
    throw CalibInputError(source, 0, "the prisms are collinear",
                          "use at least 3 prisms that are not on one line");
  out.world_from_ground = *t;
  out.samples = static_cast<int>(a.size());
  double ss = 0;
  Mat3 scatter = Mat3::Zero();
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : a) centroid += p;
  centroid /= static_cast<double>(a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    const double r = (*t * a[i] - b[i]).norm();
    out.residuals_mm.push_back(r);
    ss += r * r;
    scatter += (a[i] - centroid) * (a[i] - centroid).transpose();
  }
  const double n = static_cast<double>(a.size());
  out.rms_mm = std::sqrt(ss / n);
  // Uncertainty from the residuals: per-coordinate sigma, rotation through the prisms' lever arms
  // (linearised least squares of a rigid fit).
  const double dof = std::max(1.0, 3.0 * n - 6.0);
  const double sigma = std::sqrt(ss / dof);
  const Mat3 inertia = scatter.trace() * Mat3::Identity() - scatter;
  const Mat3 cov_rot = sigma * sigma * inertia.inverse();
  for (int i = 0; i < 3; ++i) {
    out.rotation_sigma_arcsec[i] = std::sqrt(std::max(0.0, cov_rot(i, i))) * kArcsecPerRad;
    out.position_sigma_mm[i] = sigma / std::sqrt(n);  // at the prisms' centroid
  }
  if (a.size() == 3) out.problems.push_back("3 prisms leave no redundancy: a blunder goes unseen");
  if (out.rms_mm > max_rms_mm)
    out.problems.push_back(
        fmt("prism residual RMS %.3f mm exceeds %.3f mm (a prism moved or "
            "was misidentified?)",
            out.rms_mm, max_rms_mm));
  out.passed = out.problems.empty();
  return out;
}

ZeroCalibration zero_from_poses(const std::vector<Rigid3>& poses, const Rigid3& configured,
                                double max_spread_mm, double max_spread_arcsec) {
  ZeroCalibration out;
  if (poses.size() < 2)
    throw CalibInputError("", 0, std::to_string(poses.size()) + " valid poses, expected at least 2",
                          "record the vehicle at its zero pose for a while (OK poses)");
  // Mean rotation: the principal eigenvector of sum q q^T (sign-free quaternion average).
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  Vec3 mean_t = Vec3::Zero();
  for (const Rigid3& p : poses) {
    const Quat q = p.quaternion();
    const Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
    m += v * v.transpose();
    mean_t += p.translation;
  }
  const double n = static_cast<double>(poses.size());
  mean_t /= n;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(m);
  const Eigen::Vector4d v = eig.eigenvectors().col(3);
  const Mat3 mean_r = Quat(v(0), v(1), v(2), v(3)).normalized().toRotationMatrix();
  Vec3 var_t = Vec3::Zero(), var_r = Vec3::Zero();
  for (const Rigid3& p : poses) {
    var_t += (p.translation - mean_t).cwiseAbs2();
    var_r += log_so3(mean_r.transpose() * p.rotation).cwiseAbs2();
  }
  out.samples = static_cast<int>(poses.size());
  out.position_sigma_mm = (var_t / (n - 1)).cwiseSqrt();
  out.rotation_sigma_arcsec = (var_r / (n - 1)).cwiseSqrt() * kArcsecPerRad;
  // The poses are ground_from_body under the configured ground: the vehicle's real zero pose in
  // world is configured * mean.
  out.world_from_ground = configured * Rigid3{mean_r, mean_t};
  if (out.position_sigma_mm.maxCoeff() > max_spread_mm)
    out.problems.push_back(fmt("position spread %.3f mm exceeds %.3f mm (did the vehicle move?)",
                               out.position_sigma_mm.maxCoeff(), max_spread_mm));
  if (out.rotation_sigma_arcsec.maxCoeff() > max_spread_arcsec)
    out.problems.push_back(fmt("attitude spread %.1f arcsec exceeds %.1f arcsec",
                               out.rotation_sigma_arcsec.maxCoeff(), max_spread_arcsec));
  out.passed = out.problems.empty();
  return out;
}

}  // namespace planepose
