// planepose::client: the attitude and position at the consumer's own instants, from the pose
// stream (issue 17). Header-only C++17 with no dependency beyond the generated planepose types
// (planepose/pose_t.hpp): a consumer copies nothing else. Single-threaded: feed it the poses
// and ask it from one thread, or guard it with your own lock.
//
//   planepose::client::PoseBuffer buffer;              // Options: docs/client.md
//   buffer.add(pose);                                  // every pose_t, in arrival order
//   planepose::client::Answer a = buffer.at(utime);    // any instant, microseconds (Unix)
//   if (a.status == planepose::client::Answer::OK) use(a.orientation, a.position_mm);
//
// An answer is interpolated between the two poses around the instant (slerp for the attitude,
// linear for the position), or extrapolated past the newest pose with its rates for up to
// max_extrapolation_ms, its covariance grown with the horizon. It is OK only when every pose it
// rests on is OK, there is no gap between them, and the horizon is within the limit; otherwise
// DEGRADED (still the best estimate, with `why`) or INVALID (no estimate: NaN).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "planepose/pose_t.hpp"

namespace planepose {
namespace client {

struct Options {
  // How far past the newest pose an answer may be extrapolated and still be OK, ms. A consumer
  // that asks for "now" is past the newest pose by its latency (mid-exposure to arrival:
  // exposure / 2, the frame's transfer and the processing, 5-15 ms on the simulated rig) plus up
  // to a frame period until the next one: 30 ms covers both at 100 Hz with room for a late one.
  double max_extrapolation_ms = 30.0;
  // Poses whose seq are not consecutive (seq counts frame periods), or with an INVALID pose
  // between them, have a gap between them: an answer between them is DEGRADED. So do poses
  // further apart than max_step_ms, when it is above 0 (0: seq alone decides).
  double max_step_ms = 0.0;
  // Poses kept; older ones are forgotten (an instant before the oldest is INVALID).
  size_t capacity = 256;
};

struct Answer {
  enum Status : int8_t { OK = 0, DEGRADED = 1, INVALID = 2 };
  enum Kind : int8_t {
    NONE = 0,          // no estimate (INVALID)
    INTERPOLATED = 1,  // between two poses
    EXTRAPOLATED = 2,  // past the newest pose, with its rates
    HELD = 3,          // past the newest pose, which has no rates: that pose, held
  };
  Status status = INVALID;
  Kind kind = NONE;
  const char* why = "no pose";  // "" when OK; else why not
  int64_t utime = 0;            // the instant asked for
  double horizon_ms = 0.0;      // extrapolated or held: from the newest pose; else 0
  // ground_from_body as pose_t carries it: unit quaternion w, x, y, z and the body origin, mm.
  double orientation[4];
  double position_mm[3];
  // The rates at the instant (body rad/s, ground mm/s), NaN when the poses carry none.
  double angular_velocity[3];
  double velocity_mm_s[3];
  // 6x6 covariance of the answer, row-major, pose_t's convention (ground-frame small-angle
  // rotation, rad, then position, mm); zero when the poses carry none.
  double covariance[36];

  Answer() {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    for (double& v : orientation) v = nan;
    for (double& v : position_mm) v = nan;
    for (double& v : angular_velocity) v = nan;
    for (double& v : velocity_mm_s) v = nan;
    for (double& v : covariance) v = 0.0;
  }
};

namespace detail {

struct Q {  // unit quaternion w, x, y, z
  double w = 1, x = 0, y = 0, z = 0;
};

inline Q mul(const Q& a, const Q& b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

inline Q normalized(const Q& q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

// exp of a rotation vector (rad).
inline Q exp_rv(const double v[3]) {
  const double a = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  const double s = a < 1e-12 ? 0.5 : std::sin(0.5 * a) / a;
  return {std::cos(0.5 * a), v[0] * s, v[1] * s, v[2] * s};
}

// v rotated by q.
inline void rotate(const Q& q, const double v[3], double out[3]) {
  const Q p = mul(mul(q, Q{0, v[0], v[1], v[2]}), Q{q.w, -q.x, -q.y, -q.z});
  out[0] = p.x;
  out[1] = p.y;
  out[2] = p.z;
}

inline Q slerp(Q a, Q b, double f) {
  double d = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
  if (d < 0) {  // the shorter way
    b = {-b.w, -b.x, -b.y, -b.z};
    d = -d;
  }
  if (d > 0.9999995) {  // nearly the same: linear, then normalised
    return normalized({a.w + f * (b.w - a.w), a.x + f * (b.x - a.x), a.y + f * (b.y - a.y),
                       a.z + f * (b.z - a.z)});
  }
  const double t = std::acos(d), s = std::sin(t);
  const double ka = std::sin((1 - f) * t) / s, kb = std::sin(f * t) / s;
  return {ka * a.w + kb * b.w, ka * a.x + kb * b.x, ka * a.y + kb * b.y, ka * a.z + kb * b.z};
}

struct Stored {
  int64_t utime = 0, seq = 0;
  int8_t status = pose_t::INVALID;
  Q q;
  double p[3] = {0, 0, 0};
  bool rates = false;
  double w[3] = {0, 0, 0}, v[3] = {0, 0, 0};
  double cov[36] = {};
  double rates_cov[36] = {};
};

}  // namespace detail

class PoseBuffer {
 public:
  explicit PoseBuffer(const Options& options = Options()) : opt_(options) {
    ring_.resize(opt_.capacity > 1 ? opt_.capacity : 2);
    gap_before_.assign(ring_.size(), false);
  }

  // Takes a pose in arrival order. An INVALID pose (no pose) is not kept, but it marks a gap;
  // a pose not newer than the newest kept is ignored (returns false).
  bool add(const pose_t& m) {
    if (n_ > 0 && m.utime <= newest().utime) return false;
    if (m.status == pose_t::INVALID || !std::isfinite(m.orientation[0]) ||
        !std::isfinite(m.position_mm[0])) {
      gap_after_newest_ = n_ > 0;
      return true;
    }
    detail::Stored s;
    s.utime = m.utime;
    s.seq = m.seq;
    s.status = m.status;
    s.q = detail::normalized(
        {m.orientation[0], m.orientation[1], m.orientation[2], m.orientation[3]});
    for (int i = 0; i < 3; ++i) s.p[i] = m.position_mm[i];
    s.rates = std::isfinite(m.angular_velocity[0]) && std::isfinite(m.velocity_mm_s[0]);
    for (int i = 0; i < 3; ++i) {
      s.w[i] = s.rates ? m.angular_velocity[i] : 0.0;
      s.v[i] = s.rates ? m.velocity_mm_s[i] : 0.0;
    }
    for (int i = 0; i < 36; ++i) {
      s.cov[i] = m.covariance[i];
      s.rates_cov[i] = s.rates ? m.rates_covariance[i] : 0.0;
    }
    const bool too_far = opt_.max_step_ms > 0 &&
                         static_cast<double>(s.utime - newest().utime) > 1e3 * opt_.max_step_ms;
    const bool gap = n_ > 0 && (gap_after_newest_ || s.seq != newest().seq + 1 || too_far);
    head_ = (head_ + 1) % ring_.size();
    ring_[head_] = s;
    gap_before_[head_] = gap;
    if (n_ < ring_.size()) ++n_;
    gap_after_newest_ = false;
    return true;
  }

  size_t size() const { return n_; }
  void clear() { n_ = 0, gap_after_newest_ = false; }

  // The attitude and position at `utime` (microseconds, the poses' clock).
  Answer at(int64_t utime) const {
    Answer a;
    a.utime = utime;
    if (n_ == 0) return a;
    const detail::Stored& last = newest();
    if (utime >= last.utime) return extrapolate(last, utime, a);
    // The newest pose at or before utime, searching back (consumers ask near the present).
    size_t k = 0;  // age index: 0 is the newest
    while (k + 1 < n_ && at_age(k + 1).utime > utime) ++k;
    if (k + 1 >= n_) {
      a.why = "before the oldest pose kept";
      return a;
    }
    const detail::Stored& b = at_age(k);
    const detail::Stored& s = at_age(k + 1);
    const double f = static_cast<double>(utime - s.utime) / static_cast<double>(b.utime - s.utime);
    const detail::Q q = detail::slerp(s.q, b.q, f);
    a.orientation[0] = q.w, a.orientation[1] = q.x, a.orientation[2] = q.y, a.orientation[3] = q.z;
    for (int i = 0; i < 3; ++i) a.position_mm[i] = s.p[i] + f * (b.p[i] - s.p[i]);
    for (int i = 0; i < 36; ++i) a.covariance[i] = (1 - f) * s.cov[i] + f * b.cov[i];
    if (s.rates && b.rates)
      for (int i = 0; i < 3; ++i) {
        a.angular_velocity[i] = (1 - f) * s.w[i] + f * b.w[i];
        a.velocity_mm_s[i] = (1 - f) * s.v[i] + f * b.v[i];
      }
    a.kind = Answer::INTERPOLATED;
    if (gap_before_[index_of_age(k)])
      return finish(a, "a gap between the poses around the instant");
    if (s.status != pose_t::OK || b.status != pose_t::OK) return finish(a, "from a DEGRADED pose");
    return finish(a, nullptr);
  }

 private:
  const detail::Stored& newest() const { return ring_[head_]; }
  size_t index_of_age(size_t k) const { return (head_ + ring_.size() - k) % ring_.size(); }
  const detail::Stored& at_age(size_t k) const { return ring_[index_of_age(k)]; }

  Answer extrapolate(const detail::Stored& s, int64_t utime, Answer a) const {
    const double h = static_cast<double>(utime - s.utime) * 1e-6;  // s
    a.horizon_ms = h * 1e3;
    for (int i = 0; i < 36; ++i) a.covariance[i] = s.cov[i];
    detail::Q q = s.q;
    double p[3] = {s.p[0], s.p[1], s.p[2]};
    if (s.rates && h > 0) {
      // Constant rates over the horizon: the body turns by w h about its own axes, the origin
      // moves by v h. The covariance grows by the rates' (ground-frame rotation: R C_w R^T).
      const double turn[3] = {s.w[0] * h, s.w[1] * h, s.w[2] * h};
      q = detail::normalized(detail::mul(s.q, detail::exp_rv(turn)));
      for (int i = 0; i < 3; ++i) p[i] += s.v[i] * h;
      double r[3][3];  // R, column j = R e_j
      for (int j = 0; j < 3; ++j) {
        const double e[3] = {j == 0 ? 1.0 : 0.0, j == 1 ? 1.0 : 0.0, j == 2 ? 1.0 : 0.0};
        double c[3];
        detail::rotate(s.q, e, c);
        for (int i = 0; i < 3; ++i) r[i][j] = c[i];
      }
      double j6[6][6] = {};  // blockdiag(R, I) h
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) j6[i][j] = r[i][j] * h;
      for (int i = 3; i < 6; ++i) j6[i][i] = h;
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) {
          double acc = 0;
          for (int k = 0; k < 6; ++k)
            for (int l = 0; l < 6; ++l) acc += j6[i][k] * s.rates_cov[6 * k + l] * j6[j][l];
          a.covariance[6 * i + j] += acc;
        }
    }
    a.orientation[0] = q.w, a.orientation[1] = q.x, a.orientation[2] = q.y, a.orientation[3] = q.z;
    for (int i = 0; i < 3; ++i) a.position_mm[i] = p[i];
    if (s.rates)
      for (int i = 0; i < 3; ++i) {
        a.angular_velocity[i] = s.w[i];
        a.velocity_mm_s[i] = s.v[i];
      }
    a.kind = s.rates ? Answer::EXTRAPOLATED : Answer::HELD;
    if (!s.rates) return finish(a, "the newest pose has no rates: held");
    if (a.horizon_ms > opt_.max_extrapolation_ms)
      return finish(a, "beyond max_extrapolation_ms past the newest pose");
    if (gap_after_newest_) return finish(a, "an INVALID pose came after the newest pose");
    if (s.status != pose_t::OK) return finish(a, "from a DEGRADED pose");
    return finish(a, nullptr);
  }

  // An answer with an estimate: OK when nothing is wrong (why null), else DEGRADED for why.
  static Answer finish(Answer a, const char* why) {
    a.status = why ? Answer::DEGRADED : Answer::OK;
    a.why = why ? why : "";
    return a;
  }

  Options opt_;
  std::vector<detail::Stored> ring_;
  std::vector<bool> gap_before_;  // per ring slot: a gap between its pose and the one before
  size_t head_ = 0, n_ = 0;
  bool gap_after_newest_ = false;
};

}  // namespace client
}  // namespace planepose
