#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <cmath>
#include <limits>

#include "planepose/geometry.hpp"

namespace planepose {

std::optional<PlaneFit> fit_plane_tls(std::span<const Vec3> points, double min_conditioning) {
  if (points.size() < 3) return std::nullopt;
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  // The scatter matrix's eigenvectors are the right singular vectors of the centred points;
  // a 3x3 symmetric eigen-solve avoids an n x 3 SVD and allocates nothing. The iterative
  // solver, not computeDirect(): the closed form loses the smallest eigenvector's accuracy
  // when the spots span metres.
  Mat3 scatter = Mat3::Zero();
  for (const Vec3& p : points) {
    const Vec3 q = p - centroid;
    scatter.noalias() += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(scatter);
  if (eig.info() != Eigen::Success) return std::nullopt;
  const Vec3 ev = eig.eigenvalues().cwiseMax(0.0);  // ascending
  if (ev(2) <= 0.0) return std::nullopt;
  PlaneFit fit;
  fit.conditioning = std::sqrt(ev(1) / ev(2));
  if (fit.conditioning < min_conditioning) return std::nullopt;
  fit.plane.normal = eig.eigenvectors().col(0).normalized();
  fit.plane.offset = fit.plane.normal.dot(centroid);
  fit.centroid = centroid;
  double sum_sq = 0.0;
  for (const Vec3& p : points) {
    const double r = fit.plane.signed_distance(p);
    sum_sq += r * r;
  }
  fit.rms_residual = std::sqrt(sum_sq / static_cast<double>(points.size()));
  return fit;
}

std::optional<PlaneAbc> fit_plane_paper_abc(std::span<const Vec3> points) {
  if (points.size() < 3) return std::nullopt;
  // [A L] with rows (x, y, 1, z); X_TLS = -V12 / V22 from the last right singular vector.
  Eigen::MatrixXd al(points.size(), 4);
  for (size_t i = 0; i < points.size(); ++i) {
    al.row(static_cast<Eigen::Index>(i)) << points[i].x(), points[i].y(), 1.0, points[i].z();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(al, Eigen::ComputeFullV);
  const Eigen::Vector4d v = svd.matrixV().col(3);
  if (std::abs(v(3)) < 1e-12 * v.norm()) return std::nullopt;
  return PlaneAbc{-v(0) / v(3), -v(1) / v(3), -v(2) / v(3)};
}

std::optional<SkewLinesResult> closest_points(const Line3& a, const Line3& b, double min_sin) {
  const Vec3& da = a.direction;
  const Vec3& db = b.direction;
  const Vec3 n = da.cross(db);
  const double s = n.norm();
  if (s < min_sin) return std::nullopt;
  // Solve a.p + t da + (-u db) for the pair joined by n (unit directions assumed).
  const Vec3 w = b.point - a.point;
  const double s2 = s * s;
  const double t = w.cross(db).dot(n) / s2;
  const double u = w.cross(da).dot(n) / s2;
  SkewLinesResult r;
  r.closest_on_a = a.point + t * da;
  r.closest_on_b = b.point + u * db;
  r.midpoint = 0.5 * (r.closest_on_a + r.closest_on_b);
  r.distance = (r.closest_on_a - r.closest_on_b).norm();
  r.sin_angle = s;
  return r;
}

std::optional<Vec3> intersect(const Line3& line, const Plane& plane, double min_cos) {
  const double c = plane.normal.dot(line.direction);
  if (std::abs(c) < min_cos) return std::nullopt;
  const double t = -plane.signed_distance(line.point) / c;
  return line.point + t * line.direction;
}

const char* to_string(CenterMethod m) {
  return m == CenterMethod::kPaper ? "paper" : "least-squares";
}

std::optional<Vec3> disk_center(std::span<const Line3> beams, CenterMethod method) {
  if (beams.size() < 2) return std::nullopt;
  if (method == CenterMethod::kPaper) {
    // Eq. 26-27: each pairwise intersection N_ij weighted by 1/d_ij, the skew distance; the
    // paper gives coplanar pairs (d = 0) weight 1.
    Vec3 sum = Vec3::Zero();
    double weights = 0.0;
    for (size_t i = 0; i < beams.size(); ++i) {
      for (size_t j = i + 1; j < beams.size(); ++j) {
        const auto r = closest_points(beams[i], beams[j]);
        if (!r) continue;
        const double w = r->distance > 0.0 ? 1.0 / r->distance : 1.0;
        sum += w * r->midpoint;
        weights += w;
      }
    }
    if (weights <= 0.0) return std::nullopt;
    return Vec3(sum / weights);
  }
  // sum_i (I - d d^T) x = sum_i (I - d d^T) p_i.
  Mat3 a = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  for (const Line3& l : beams) {
    const Mat3 proj = Mat3::Identity() - l.direction * l.direction.transpose();
    a += proj;
    b += proj * l.point;
  }
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(a, Eigen::EigenvaluesOnly);
  // All beams parallel leaves a singular system: no centre.
  if (eig.eigenvalues()(0) < 1e-9 * eig.eigenvalues()(2)) return std::nullopt;
  return Vec3(a.ldlt().solve(b));
}

std::optional<Rigid3> absolute_orientation(std::span<const Vec3> src, std::span<const Vec3> dst) {
  if (src.size() != dst.size() || src.size() < 3) return std::nullopt;
  Vec3 cs = Vec3::Zero(), cd = Vec3::Zero();
  for (size_t i = 0; i < src.size(); ++i) {
    cs += src[i];
    cd += dst[i];
  }
  cs /= static_cast<double>(src.size());
  cd /= static_cast<double>(dst.size());
  Mat3 h = Mat3::Zero();
  for (size_t i = 0; i < src.size(); ++i) h += (dst[i] - cd) * (src[i] - cs).transpose();
  Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 sv = svd.singularValues();
  if (sv(1) < 1e-9 * std::max(sv(0), std::numeric_limits<double>::min())) return std::nullopt;
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  Rigid3 t;
  t.rotation = svd.matrixU() * d * svd.matrixV().transpose();
  t.translation = cd - t.rotation * cs;
  return t;
}

}  // namespace planepose
