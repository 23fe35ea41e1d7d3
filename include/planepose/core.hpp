// Core math of planepose: rigid transforms, rotations, quaternions and the Euler convention of
// docs/frames.md. Pure value types and functions; no I/O, no threads.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <time.h>

#include <cstdint>
#include <string>

// The sanitizer a translation unit is built with, 1 or 0: GCC says so with __SANITIZE_ADDRESS__
// and __SANITIZE_THREAD__, clang (the ASan+UBSan build's compiler) only through __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define PLANEPOSE_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PLANEPOSE_ASAN 1
#endif
#endif
#ifndef PLANEPOSE_ASAN
#define PLANEPOSE_ASAN 0
#endif
#if defined(__SANITIZE_THREAD__)
#define PLANEPOSE_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define PLANEPOSE_TSAN 1
#endif
#endif
#ifndef PLANEPOSE_TSAN
#define PLANEPOSE_TSAN 0
#endif

namespace planepose {

// A host clock in int64 ns (CLOCK_REALTIME for frame and pose times, docs/frames.md; the monotonic
// and CPU-time clocks for intervals and CPU use).
inline int64_t clock_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
inline int64_t realtime_ns() {
  return clock_ns(CLOCK_REALTIME);
}

// For a thread of a library built without -fsanitize=thread (Aravis' stream receive thread),
// called on that thread from its start to its end: ThreadSanitizer does not check its memory
// accesses, which it cannot order against ours (the library hands memory over through futexes
// TSan does not see). It still sees the thread's synchronisation; our own threads stay fully
// checked. No-ops in other builds.
#if PLANEPOSE_TSAN
extern "C" void __tsan_ignore_thread_begin();
extern "C" void __tsan_ignore_thread_end();
inline void tsan_ignore_this_thread() {
  __tsan_ignore_thread_begin();
}
inline void tsan_check_this_thread() {
  __tsan_ignore_thread_end();
}
#else
inline void tsan_ignore_this_thread() {}
inline void tsan_check_this_thread() {}
#endif

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegPerRad = 180.0 / kPi;
constexpr double kRadPerDeg = kPi / 180.0;

inline double deg_to_rad(double deg) {
  return deg * kRadPerDeg;
}
inline double rad_to_deg(double rad) {
  return rad * kDegPerRad;
}

// A rigid transform named by what it maps: p_target = target_from_source * p_source.
// Rotation kept as a matrix (exact composition, cheap application); quaternion on request.
struct Rigid3 {
  Mat3 rotation = Mat3::Identity();
  Vec3 translation = Vec3::Zero();

  static Rigid3 identity() { return {}; }
  Vec3 operator*(const Vec3& p) const { return rotation * p + translation; }
  Rigid3 operator*(const Rigid3& other) const {
    return {rotation * other.rotation, rotation * other.translation + translation};
  }
  Rigid3 inverse() const {
    const Mat3 rt = rotation.transpose();
    return {rt, -rt * translation};
  }
  Quat quaternion() const;  // unit, w >= 0
};

// Closest rotation to m in the Frobenius norm (SVD, det forced to +1): the "project onto SO(3)"
// step the paper's D_w D_m^-1 needs under noise.
Mat3 project_to_so3(const Mat3& m);

// Deviation of m from a rotation: max(|m^T m - I|_max, |det m - 1|).
double orthonormality_error(const Mat3& m);

// Rotation matrices about the axes (right-handed, angle in rad).
Mat3 rot_x(double angle);
Mat3 rot_y(double angle);
Mat3 rot_z(double angle);

// The paper's (section 5.1) Euler angles: pitch alpha about Z, yaw beta about Y, roll gamma
// about X, R = Rz(alpha) * Ry(beta) * Rx(gamma). Angles in rad.
struct Euler {
  double pitch = 0.0;  // alpha
  double yaw = 0.0;    // beta
  double roll = 0.0;   // gamma
  // True when |yaw| is within kEulerSingularTolerance of 90 deg: pitch and roll are then not
  // separable (only their sum or difference is); the quaternion stays valid.
  bool singular = false;
};
constexpr double kEulerSingularTolerance = 1e-6;  // rad, on cos(yaw)

Mat3 rotation_from_euler(const Euler& e);
Euler euler_from_rotation(const Mat3& r);

// Wraps an angle difference into (-pi, pi].
double wrap_angle(double a);

// Small-angle rotation vector (axis * angle, rad) and back.
Vec3 log_so3(const Mat3& r);
Mat3 exp_so3(const Vec3& w);

Mat3 skew(const Vec3& v);

// The one number format of planepose's configuration, messages and tables: the shortest text
// that reads back as the same double. Exponents get a decimal point in the mantissa ("2.0e-04")
// or are avoided, because YAML 1.1 readers (PyYAML) take "2e-04" for a string.
std::string format_number(double v);

// Messages of the options' check() functions: "KEY: expected WHAT, found V" with the key as the
// config spells it ("section.key"), so that the loader can point at its line; empty when the
// value passes. Non-finite values never pass.
std::string expect_positive(const std::string& key, double v);
std::string expect_non_negative(const std::string& key, double v);
std::string expect_finite(const std::string& key, double v);
std::string expect_fraction(const std::string& key, double v);  // in [0, 1]
std::string expect_at_least(const std::string& key, double v, double lo, const std::string& what);
std::string expect_int_in(const std::string& key, long long v, long long lo, long long hi);
// The same with the section and key apart.
std::string check_positive(const char* section, const char* key, double v);
std::string check_at_least(const char* section, const char* key, double v, double lo,
                           const std::string& what);

// Status of a measured pose (docs/lcm.md; the values also go into pose_t).
enum class PoseStatus : int8_t { kOk = 0, kDegraded = 1, kInvalid = 2 };
const char* to_string(PoseStatus s);

}  // namespace planepose
