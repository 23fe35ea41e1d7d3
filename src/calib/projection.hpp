// Internal to the calib library: the camera model of geometry.hpp (OpenCV's five distortion
// coefficients) templated for Ceres' automatic derivatives, and the adjustments' solver settings.
#pragma once

#include <ceres/ceres.h>

namespace planepose::calib_detail {

// Calibration runs once, offline: tight tolerances, quiet.
inline ceres::Solver::Options solver_options(ceres::LinearSolverType linear) {
  ceres::Solver::Options so;
  so.linear_solver_type = linear;
  so.max_num_iterations = 200;
  so.function_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  return so;
}

// intr: fx, fy, cx, cy, k1, k2, p1, p2, k3; p: a point in the camera frame -> pixel uv.
template <class T>
void pixel_of(const T* intr, const T* p, T* uv) {
  const T xn = p[0] / p[2], yn = p[1] / p[2];
  const T r2 = xn * xn + yn * yn;
  const T radial = T(1) + intr[4] * r2 + intr[5] * r2 * r2 + intr[8] * r2 * r2 * r2;
  const T xd = xn * radial + T(2) * intr[6] * xn * yn + intr[7] * (r2 + T(2) * xn * xn);
  const T yd = yn * radial + intr[6] * (r2 + T(2) * yn * yn) + T(2) * intr[7] * xn * yn;
  uv[0] = intr[0] * xd + intr[2];
  uv[1] = intr[1] * yd + intr[3];
}

}  // namespace planepose::calib_detail
