#include "planepose/core.hpp"

#include <Eigen/SVD>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#if PLANEPOSE_TSAN
#include <sanitizer/common_interface_defs.h>
#endif

namespace planepose {

#if PLANEPOSE_TSAN
namespace {
// ThreadSanitizer builds only. TSan symbolises every report, the suppressed ones too (races
// inside the uninstrumented GLib, GIO and Aravis, tests/tsan.supp), on the thread that made the
// access, and the first symbolisation of a process loads the debug info: 200-300 ms. A
// software-trigger thread whose TriggerSoftware met the first such report (GIO's recv on the
// socket it shares with Aravis's heartbeat) stalled that long and its camera missed 3-8
// instants in most TSan runs. Loading it here, before any thread runs, costs the same 200 ms
// once at start-up instead.
struct WarmSymbolizer {
  WarmSymbolizer() {
    char text[128];
    __sanitizer_symbolize_pc(__builtin_return_address(0), "%F", text, sizeof text);
  }
} warm_symbolizer;
}  // namespace
#endif

Quat Rigid3::quaternion() const {
  Quat q(rotation);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

Mat3 project_to_so3(const Mat3& m) {
  Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 u = svd.matrixU();
  const Mat3 v = svd.matrixV();
  Mat3 d = Mat3::Identity();
  d(2, 2) = (u * v.transpose()).determinant() < 0 ? -1.0 : 1.0;
  return u * d * v.transpose();
}

double orthonormality_error(const Mat3& m) {
  const double ortho = (m.transpose() * m - Mat3::Identity()).cwiseAbs().maxCoeff();
  return std::max(ortho, std::abs(m.determinant() - 1.0));
}

Mat3 rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 r;
  r << 1, 0, 0, 0, c, -s, 0, s, c;
  return r;
}

Mat3 rot_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 r;
  r << c, 0, s, 0, 1, 0, -s, 0, c;
  return r;
}

Mat3 rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 r;
  r << c, -s, 0, s, c, 0, 0, 0, 1;
  return r;
}

Mat3 rotation_from_euler(const Euler& e) {
  return rot_z(e.pitch) * rot_y(e.yaw) * rot_x(e.roll);
}

Euler euler_from_rotation(const Mat3& r) {
  // R = Rz(a) Ry(b) Rx(g):  R20 = -sin b, R21 = cos b sin g, R22 = cos b cos g,
  //                          R10 = sin a cos b, R00 = cos a cos b.
  Euler e;
  const double cb = std::hypot(r(0, 0), r(1, 0));
  e.yaw = std::atan2(-r(2, 0), cb);
  if (cb > kEulerSingularTolerance) {
    e.pitch = std::atan2(r(1, 0), r(0, 0));
    e.roll = std::atan2(r(2, 1), r(2, 2));
  } else {
    // Gimbal lock: only pitch -/+ roll is observable; report it all as pitch, roll = 0.
    e.singular = true;
    e.roll = 0.0;
    e.pitch = std::atan2(-r(0, 1), r(1, 1));
  }
  return e;
}

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0) a += 2.0 * kPi;
  return a - kPi;
}

Vec3 log_so3(const Mat3& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.axis() * aa.angle();
}

Mat3 exp_so3(const Vec3& w) {
  const double angle = w.norm();
  if (angle < 1e-300) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Mat3 skew(const Vec3& v) {
  Mat3 s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

const char* to_string(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk:
      return "OK";
    case PoseStatus::kDegraded:
      return "DEGRADED";
    case PoseStatus::kInvalid:
      return "INVALID";
  }
  return "?";
}

std::string format_number(double v) {
  char buf[400];  // fixed notation of the largest double
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, r.ptr);
  const auto e = s.find('e');
  if (e == std::string::npos) return s;
  const auto f = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed);
  if (f.ec == std::errc() && f.ptr - buf <= 24) return std::string(buf, f.ptr);
  if (s.find('.') == std::string::npos) s.insert(e, ".0");
  return s;
}

std::string expect_at_least(const std::string& key, double v, double lo, const std::string& what) {
  if (std::isfinite(v) && v >= lo) return {};
  return key + ": expected " + what + ", found " + format_number(v);
}
std::string expect_positive(const std::string& key, double v) {
  if (std::isfinite(v) && v > 0.0) return {};
  return key + ": expected a number > 0, found " + format_number(v);
}
std::string expect_non_negative(const std::string& key, double v) {
  return expect_at_least(key, v, 0.0, "a number >= 0");
}
std::string expect_finite(const std::string& key, double v) {
  if (std::isfinite(v)) return {};
  return key + ": expected a finite number, found " + format_number(v);
}
std::string expect_fraction(const std::string& key, double v) {
  if (v >= 0.0 && v <= 1.0) return {};
  return key + ": expected a number in [0, 1], found " + format_number(v);
}
std::string expect_int_in(const std::string& key, long long v, long long lo, long long hi) {
  if (v >= lo && v <= hi) return {};
  return key + ": expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
         "], found " + std::to_string(v);
}

std::string check_positive(const char* section, const char* key, double v) {
  return expect_positive(std::string(section) + "." + key, v);
}
std::string check_at_least(const char* section, const char* key, double v, double lo,
                           const std::string& what) {
  return expect_at_least(std::string(section) + "." + key, v, lo, what);
}

}  // namespace planepose
