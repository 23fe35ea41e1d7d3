// camera_from_wall and intrinsics from matched calibration marks: OpenCV for the start, a Ceres
// bundle adjustment with the marks' surveyed positions under their survey noise, outlier
// rejection and the covariance of the result.
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "planepose/calib.hpp"
#include "projection.hpp"

namespace planepose {

namespace {

std::string fmt(const char* f, double a = 0, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c);
  return buf;
}

// Intrinsics block: fx, fy, cx, cy, k1, k2, p1, p2, k3 (geometry.hpp's OpenCV model).
constexpr int kIntr = 9;

// Pose of a view: R = exp(w) * R0, t; w starts at zero so that its covariance is the small-angle
// vector of the rotation in the camera frame.
struct ViewPose {
  Mat3 r0 = Mat3::Identity();
  double w_t[6] = {0, 0, 0, 0, 0, 0};
  Rigid3 rigid() const {
    Rigid3 r;
    r.rotation = exp_so3(Vec3(w_t[0], w_t[1], w_t[2])) * r0;
    r.translation = Vec3(w_t[3], w_t[4], w_t[5]);
    return r;
  }
};

template <class T>
void project_mark(const T* intr, const T* wt, const double* r0, const T* x, T* uv) {
  T q[3];
  for (int i = 0; i < 3; ++i) q[i] = r0[3 * i] * x[0] + r0[3 * i + 1] * x[1] + r0[3 * i + 2] * x[2];
  T p[3];
  ceres::AngleAxisRotatePoint(wt, q, p);
  for (int i = 0; i < 3; ++i) p[i] += wt[3 + i];
  calib_detail::pixel_of(intr, p, uv);
}

struct Reprojection {
  Vec2 observed;
  const double* r0;
  double inv_sigma;
  template <class T>
  bool operator()(const T* intr, const T* wt, const T* x, T* res) const {
    T uv[2];
    project_mark(intr, wt, r0, x, uv);
    res[0] = (uv[0] - T(observed.x())) * T(inv_sigma);
    res[1] = (uv[1] - T(observed.y())) * T(inv_sigma);
    return true;
  }
};

struct SurveyPrior {
  Vec3 surveyed;
  double inv_sigma;
  template <class T>
  bool operator()(const T* x, T* res) const {
    for (int i = 0; i < 3; ++i) res[i] = (x[i] - T(surveyed[i])) * T(inv_sigma);
    return true;
  }
};

struct Obs {
  int view, mark, detection;
  Vec2 pixel;
  bool rejected = false;
};

}  // namespace

std::string CameraCalibOptions::check() const {
  if (min_views_for_intrinsics < 1) return "camera.min_views_for_intrinsics: expected >= 1";
  if (min_marks < 4) return "camera.min_marks: expected an integer >= 4";
  if (min_marks_intrinsics < min_marks)
    return "camera.min_marks_intrinsics: expected an integer >= min_marks";
  for (const auto& [k, v] : {std::pair<const char*, double>{"survey_sigma_mm", survey_sigma_mm},
                             {"outlier_sigmas", outlier_sigmas},
                             {"max_rms_px", max_rms_px}})
    if (auto e = check_positive("camera", k, v); !e.empty()) return e;
  if (!(min_spread >= 0 && min_spread < 1)) return "camera.min_spread: expected [0, 1)";
  if (!(min_coverage >= 0 && min_coverage < 1)) return "camera.min_coverage: expected [0, 1)";
  if (auto e = detector.check(); !e.empty()) return e;
  return match.check();
}

CameraCalibration calibrate_camera(const std::vector<MarkView>& views,
                                   const std::vector<SurveyedPoint>& marks,
                                   const CameraModel& prior, const CameraCalibOptions& o) {
  if (const std::string e = o.check(); !e.empty()) throw std::invalid_argument(e);
  if (views.empty()) throw CalibInputError("", 0, "no images", "give at least one image");
  if (o.estimate_intrinsics && static_cast<int>(views.size()) < o.min_views_for_intrinsics)
    throw CalibInputError("", 0,
                          "intrinsics need at least " + std::to_string(o.min_views_for_intrinsics) +
                              " views, found " + std::to_string(views.size()),
                          "give more images of the wall taken from different camera poses, or "
                          "leave the intrinsics at their configured values");
  const int need = o.estimate_intrinsics ? o.min_marks_intrinsics : o.min_marks;
  CameraCalibration out;
  out.views = static_cast<int>(views.size());
  const double image_area = static_cast<double>(prior.width) * prior.height;
  std::vector<Obs> obs;
  for (size_t v = 0; v < views.size(); ++v) {
    const MarkView& mv = views[v];
    out.marks_detected += static_cast<int>(mv.detections.size());
    if (mv.detections.empty())
      throw CalibInputError(mv.source, 0, "no calibration marks found in the image",
                            "light the wall evenly and check that the marks are dark discs of "
                            "2 to 40 px radius with enough contrast (--min-contrast)");
    if (static_cast<int>(std::min(mv.detections.size(), marks.size())) < need)
      throw CalibInputError(mv.source, 0,
                            "too few marks: " + std::to_string(mv.detections.size()) +
                                " detected in the image, " + std::to_string(marks.size()) +
                                " in the CSV, expected at least " + std::to_string(need),
                            "put more surveyed marks in the camera's view");
    // Fewer than half of what was detected (and of the marks) in a consistent pattern: the CSV
    // is not the survey of what the image shows.
    const size_t expect = std::min(mv.detections.size(), marks.size());
    if (mv.matches.size() < 4 || 2 * mv.matches.size() < expect)
      throw CalibInputError(
          mv.source, 0,
          "the marks CSV does not match the image: " + std::to_string(mv.matches.size()) + " of " +
              std::to_string(marks.size()) + " surveyed marks matched " +
              std::to_string(mv.detections.size()) + " detected ones",
          "check that the CSV is the survey of this camera's wall (ids, coordinates in its wall "
          "frame, mm) and that the configured camera_from_wall is within --search-px");
    // Collinear or clustered marks determine no pose.
    std::vector<Vec3> wp;
    std::vector<cv::Point2f> px;
    for (const MarkMatch& m : mv.matches) {
      wp.push_back(marks[static_cast<size_t>(m.mark)].position_mm);
      const Vec2& p = mv.detections[static_cast<size_t>(m.detection)].pixel;
      px.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      obs.push_back({static_cast<int>(v), m.mark, m.detection, p});
    }
    Eigen::Matrix2d s = Eigen::Matrix2d::Zero();
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const Vec3& p : wp) mean += p.head<2>();
    mean /= static_cast<double>(wp.size());
    for (const Vec3& p : wp) s += (p.head<2>() - mean) * (p.head<2>() - mean).transpose();
    const Eigen::Vector2d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(s).eigenvalues();
    const double spread = std::sqrt(std::max(0.0, ev(0)) / std::max(ev(1), 1e-12));
    std::vector<cv::Point2f> hull;
    cv::convexHull(px, hull);
    const double coverage = image_area > 0 ? cv::contourArea(hull) / image_area : 0.0;
    if (v == 0) out.spread = spread, out.coverage = coverage;
    if (spread < o.min_spread)
      throw CalibInputError(mv.source, 0,
                            fmt("the matched marks are nearly collinear (spread %.3f, expected "
                                ">= %.3f)",
                                spread, o.min_spread),
                            "survey marks spread in both directions over the wall");
    if (coverage < o.min_coverage)
      throw CalibInputError(mv.source, 0,
                            fmt("the matched marks cover %.1f%% of the image, expected >= %.1f%%",
                                100 * coverage, 100 * o.min_coverage),
                            "spread the marks over the camera's whole field of view");
    if (static_cast<int>(mv.matches.size()) < need)
      throw CalibInputError(
          mv.source, 0,
          "only " + std::to_string(mv.matches.size()) + " of " + std::to_string(marks.size()) +
              " surveyed marks matched (" + std::to_string(mv.detections.size()) +
              " detected), expected at least " + std::to_string(need),
          "put more marks in the camera's view (or loosen --gate-px if marks were missed)");
  }

  // Start: OpenCV.
  cv::Matx33d K(prior.intrinsics.fx, 0, prior.intrinsics.cx, 0, prior.intrinsics.fy,
                prior.intrinsics.cy, 0, 0, 1);
  const Distortion& d0 = prior.distortion;
  cv::Mat dist = (cv::Mat_<double>(1, 5) << d0.k1, d0.k2, d0.p1, d0.p2, d0.k3);
  std::vector<std::vector<cv::Point3f>> obj(views.size());
  std::vector<std::vector<cv::Point2f>> img(views.size());
  for (const Obs& ob : obs) {
    const Vec3& p = marks[static_cast<size_t>(ob.mark)].position_mm;
    obj[static_cast<size_t>(ob.view)].emplace_back(
        static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    img[static_cast<size_t>(ob.view)].emplace_back(static_cast<float>(ob.pixel.x()),
                                                   static_cast<float>(ob.pixel.y()));
  }
  std::vector<cv::Mat> rvecs(views.size()), tvecs(views.size());
  cv::Mat Km(K);
  if (o.estimate_intrinsics) {
    cv::calibrateCamera(obj, img, cv::Size(prior.width, prior.height), Km, dist, rvecs, tvecs,
                        cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3);
  } else {
    for (size_t v = 0; v < views.size(); ++v)
      cv::solvePnP(obj[v], img[v], Km, dist, rvecs[v], tvecs[v], false, cv::SOLVEPNP_ITERATIVE);
  }
  double intr[kIntr] = {Km.at<double>(0, 0), Km.at<double>(1, 1), Km.at<double>(0, 2),
                        Km.at<double>(1, 2), dist.at<double>(0),  dist.at<double>(1),
                        dist.at<double>(2),  dist.at<double>(3),  dist.at<double>(4)};
  std::vector<ViewPose> poses(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    cv::Mat r;
    cv::Rodrigues(rvecs[v], r);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) poses[v].r0(i, j) = r.at<double>(i, j);
      poses[v].w_t[3 + i] = tvecs[v].at<double>(i);
    }
  }
  std::vector<std::array<double, 9>> r0_rows(views.size());
  for (size_t v = 0; v < views.size(); ++v)
    for (int i = 0; i < 9; ++i) r0_rows[v][static_cast<size_t>(i)] = poses[v].r0(i / 3, i % 3);
  // Mark positions as parameters (surveyed values to start), one block per mark used.
  std::map<int, std::array<double, 3>> mark_pos;
  for (const Obs& ob : obs) {
    const Vec3& p = marks[static_cast<size_t>(ob.mark)].position_mm;
    mark_pos[ob.mark] = {p.x(), p.y(), p.z()};
  }

  const int pose_params = 6 * static_cast<int>(views.size()) + (o.estimate_intrinsics ? 8 : 0);
  double sigma_px = 0.1;
  ceres::Covariance::Options cov_options;
  auto solve = [&]() {
    ceres::Problem problem;
    problem.AddParameterBlock(intr, kIntr);
    for (auto& pv : poses) problem.AddParameterBlock(pv.w_t, 6);
    for (const Obs& ob : obs) {
      if (ob.rejected) continue;
      auto* cost = new ceres::AutoDiffCostFunction<Reprojection, 2, kIntr, 6, 3>(
          new Reprojection{ob.pixel, r0_rows[static_cast<size_t>(ob.view)].data(), 1.0 / sigma_px});
      problem.AddResidualBlock(cost, nullptr, intr, poses[static_cast<size_t>(ob.view)].w_t,
                               mark_pos[ob.mark].data());
    }
    for (auto& [id, pos] : mark_pos) {
      const Vec3& p = marks[static_cast<size_t>(id)].position_mm;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SurveyPrior, 3, 3>(
                                   new SurveyPrior{p, 1.0 / o.survey_sigma_mm}),
                               nullptr, pos.data());
    }
    if (o.estimate_intrinsics)
      problem.SetManifold(intr, new ceres::SubsetManifold(kIntr, {8}));  // k3 stays
    else
      problem.SetParameterBlockConstant(intr);
    const ceres::Solver::Options so = calib_detail::solver_options(ceres::DENSE_SCHUR);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    // Covariance of view 0's pose and of the intrinsics.
    ceres::Covariance cov(cov_options);
    std::vector<std::pair<const double*, const double*>> blocks = {{poses[0].w_t, poses[0].w_t}};
    if (o.estimate_intrinsics) blocks.emplace_back(intr, intr);
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> cp =
        Eigen::Matrix<double, 6, 6, Eigen::RowMajor>::Zero();
    Eigen::Matrix<double, kIntr, kIntr, Eigen::RowMajor> ci =
        Eigen::Matrix<double, kIntr, kIntr, Eigen::RowMajor>::Zero();
    bool ok = cov.Compute(blocks, &problem);
    if (ok) {
      cov.GetCovarianceBlock(poses[0].w_t, poses[0].w_t, cp.data());
      if (o.estimate_intrinsics) cov.GetCovarianceBlock(intr, intr, ci.data());
    }
    return std::make_tuple(summary.IsSolutionUsable(), ok, Eigen::Matrix<double, 6, 6>(cp),
                           Eigen::Matrix<double, kIntr, kIntr>(ci));
  };
  auto residual_of = [&](const Obs& ob) {
    Vec2 uv;
    project_mark(intr, poses[static_cast<size_t>(ob.view)].w_t,
                 r0_rows[static_cast<size_t>(ob.view)].data(), mark_pos[ob.mark].data(), uv.data());
    return Vec2(ob.pixel - uv);
  };
  // Residual of the surveyed (not the adjusted) mark: what a survey blunder shows in.
  auto surveyed_residual = [&](const Obs& ob) {
    Vec2 uv;
    const Vec3& p = marks[static_cast<size_t>(ob.mark)].position_mm;
    project_mark(intr, poses[static_cast<size_t>(ob.view)].w_t,
                 r0_rows[static_cast<size_t>(ob.view)].data(), p.data(), uv.data());
    return Vec2(ob.pixel - uv);
  };
  auto rms_of = [&](int* used) {
    double ss = 0;
    int n = 0;
    for (const Obs& ob : obs)
      if (!ob.rejected) ss += surveyed_residual(ob).squaredNorm(), ++n;
    *used = n;
    return n ? std::sqrt(ss / (2.0 * n)) : 0.0;  // per coordinate
  };
  // Pixel noise from the adjustment's own residuals: the chi-square of the image residuals is
  // what the degrees of freedom leave after the survey priors' share (their sigma is given).
  auto pixel_sigma = [&]() {
    double img = 0, prior = 0;
    int n = 0;
    for (const Obs& ob : obs)
      if (!ob.rejected) img += residual_of(ob).squaredNorm(), ++n;
    for (const auto& [id, pos] : mark_pos)
      prior += (Vec3(pos[0], pos[1], pos[2]) - marks[static_cast<size_t>(id)].position_mm)
                   .squaredNorm() /
               (o.survey_sigma_mm * o.survey_sigma_mm);
    const double dof = 2.0 * n - pose_params;
    const double left = std::max(0.1 * dof, dof - prior);
    return std::max(1e-3, std::sqrt(img / std::max(1.0, left)));
  };

  auto result = solve();
  // Reject the worst mark while it stands out from the others (its surveyed position against
  // the image, RMS of the rest), then weight by the residuals' own scale.
  const int max_reject = std::max(1, static_cast<int>(obs.size()) / 5);
  for (int r = 0; r < max_reject; ++r) {
    int worst = -1;
    double worst_e = 0, ss = 0;
    int n = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      if (obs[i].rejected) continue;
      const double e = surveyed_residual(obs[i]).norm() / std::sqrt(2.0);
      ss += e * e;
      ++n;
      if (e > worst_e) worst_e = e, worst = static_cast<int>(i);
    }
    if (worst < 0 || n < 3) break;
    const double rest = std::sqrt((ss - worst_e * worst_e) / (n - 1));
    if (worst_e <= std::max(0.5, o.outlier_sigmas * rest)) break;
    obs[static_cast<size_t>(worst)].rejected = true;
    result = solve();
  }
  for (int round = 0; round < 3; ++round) {
    sigma_px = pixel_sigma();
    result = solve();
  }
  const auto& [usable, cov_ok, cov_pose, cov_intr] = result;
  if (!usable) out.problems.push_back("the bundle adjustment did not converge");

  int used = 0;
  out.rms_px = rms_of(&used);
  out.marks_used = used;
  for (int v = 0; v < static_cast<int>(views.size()); ++v) {
    int nv = 0;
    for (const Obs& ob : obs) nv += (ob.view == v && !ob.rejected);
    if (nv < need)
      throw CalibInputError(views[static_cast<size_t>(v)].source, 0,
                            "only " + std::to_string(nv) + " marks left after rejecting " +
                                "outliers, expected at least " + std::to_string(need),
                            "check the survey of the rejected marks (see the report) or add marks");
  }
  for (const Obs& ob : obs) {
    MarkResidual m;
    m.id = marks[static_cast<size_t>(ob.mark)].id;
    m.view = ob.view;
    m.pixel = ob.pixel;
    m.residual = surveyed_residual(ob);
    m.rejected = ob.rejected;
    out.residuals.push_back(m);
  }
  out.model = prior;
  out.model.intrinsics = {intr[0], intr[1], intr[2], intr[3]};
  out.model.distortion = {intr[4], intr[5], intr[6], intr[7], intr[8]};
  for (const ViewPose& p : poses) out.camera_from_wall_views.push_back(p.rigid());
  out.model.camera_from_wall = out.camera_from_wall_views[0];
  if (cov_ok) {
    for (int i = 0; i < 3; ++i) out.rotation_sigma_deg[i] = rad_to_deg(std::sqrt(cov_pose(i, i)));
    // Centre C = -R^T t: its covariance through the Jacobian, by central differences.
    Eigen::Matrix<double, 3, 6> J;
    for (int j = 0; j < 6; ++j) {
      ViewPose a = poses[0], b = poses[0];
      const double h = j < 3 ? 1e-7 : 1e-4;
      a.w_t[j] += h;
      b.w_t[j] -= h;
      J.col(j) = (a.rigid().inverse().translation - b.rigid().inverse().translation) / (2 * h);
    }
    const Mat3 cc = J * cov_pose * J.transpose();
    for (int i = 0; i < 3; ++i) out.centre_sigma_mm[i] = std::sqrt(cc(i, i));
    if (o.estimate_intrinsics)
      for (int i = 0; i < kIntr; ++i) out.intrinsics_sigma.push_back(std::sqrt(cov_intr(i, i)));
  } else {
    out.problems.push_back(
        "the covariance could not be computed (the marks do not determine "
        "every parameter)");
  }
  if (out.rms_px > o.max_rms_px)
    out.problems.push_back(
        fmt("reprojection RMS %.3f px exceeds %.3f px", out.rms_px, o.max_rms_px));
  out.passed = out.problems.empty();
  return out;
}

}  // namespace planepose
