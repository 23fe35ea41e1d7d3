// The rate filter (rates.hpp). The state is, per ground axis, a constant-acceleration triple:
// x = (dtheta, p | omega, v | alpha, a), dtheta the rotation error as a left perturbation of the
// filter's attitude in the ground frame (the pose covariance's convention, docs/lcm.md), folded
// into the attitude after every step so that it is zero between steps.
#include "planepose/rates.hpp"

#include <algorithm>
#include <cmath>

namespace planepose {

namespace {

constexpr int kN = RateFilter::kStates;
// The prior of a restart: rates and accelerations are unknown (diffuse), so that the first
// poses determine them and the covariance says so.
constexpr double kPriorAngularRate = 1.0;         // rad/s
constexpr double kPriorAngularAcceleration = 10;  // rad/s²
constexpr double kPriorLinearRate = 1e3;          // mm/s
constexpr double kPriorLinearAcceleration = 1e4;  // mm/s²
// Three poses fix a constant acceleration: from then on the state rests on the data, the rates
// are published and the densities adapt. Before, a rate would be a guess (the first pose's is
// the prior's zero) that only its covariance would flag.
constexpr int kMinUpdates = 3;
// The poses a state must rest on before its predictions take part in the adaptation.
constexpr int kAdaptFromUpdates = 20;

}  // namespace

const OptionSection<RateOptions>& rate_options_section() {
  using O = RateOptions;
  static const OptionSection<O> section{
      "rates",
      {
          option<O>("enabled", &O::enabled, any_value(),
                    "estimate angular and linear rates for every pose (`pose_t` "
                    "`angular_velocity`, `velocity_mm_s`); false: they are NaN"),
          option<O>("angular_jerk_psd", &O::angular_jerk_psd, positive(),
                    "white angular-jerk spectral density the filter starts from, per ground axis, "
                    "rad²/s⁵"),
          option<O>("linear_jerk_psd", &O::linear_jerk_psd, positive(),
                    "white linear-jerk spectral density the filter starts from, per ground axis, "
                    "mm²/s⁵"),
          option<O>("adapt", &O::adapt, any_value(),
                    "adapt the jerk densities to the motion, so that the rates' covariance stays "
                    "honest (docs/rates.md)"),
          option<O>("adapt_gain", &O::adapt_gain, in_range(0.0, 1.0, "(]"),
                    "step of each axis' log density per pose, times (normalised squared residual "
                    "of the pose's prediction from five poses back - 1)"),
          option<O>("adapt_range", &O::adapt_range, at_least(1.0),
                    "the densities stay within this factor of their start, either way"),
          option<O>("max_gap_periods", &O::max_gap_periods, positive(),
                    "a step between poses longer than this many frame periods (or one back in "
                    "time) restarts the filter"),
          option<O>("sigma_without_covariance_deg", &O::sigma_without_covariance_deg, positive(),
                    "the attitude sigma per axis, in degrees, of an OK pose without covariance (PM "
                    "solver)"),
          option<O>("sigma_without_covariance_mm", &O::sigma_without_covariance_mm, positive(),
                    "the position sigma per axis, in mm, of an OK pose without covariance (PM "
                    "solver)"),
      }};
  return section;
}

std::string RateOptions::check() const {
  return check_options(rate_options_section(), *this);
}

RateFilter::RateFilter(const RateOptions& options, int64_t frame_period_ns)
    : opt_(options),
      max_gap_s_(options.max_gap_periods * static_cast<double>(frame_period_ns) * 1e-9) {
  for (int i = 0; i < 6; ++i) {
    const double q0 = i < 3 ? opt_.angular_jerk_psd : opt_.linear_jerk_psd;
    log_q_[static_cast<size_t>(i)] = std::log(q0);
    log_q_lo_[static_cast<size_t>(i)] = std::log(q0 / opt_.adapt_range);
    log_q_hi_[static_cast<size_t>(i)] = std::log(q0 * opt_.adapt_range);
  }
}

void RateFilter::reset() {
  started_ = false;
  updates_ = 0;
}

std::array<double, 6> RateFilter::jerk_psd() const {
  std::array<double, 6> q{};
  for (size_t i = 0; i < 6; ++i) q[i] = std::exp(log_q_[i]);
  return q;
}

void RateFilter::start(int64_t t_ns, const Rigid3& g, const Mat6& r) {
  started_ = true;
  t_ns_ = t_ns;
  attitude_ = g.rotation;
  x_.setZero();
  x_.segment<3>(3) = g.translation;
  p_.setZero();
  p_.topLeftCorner<6, 6>() = r;
  for (int i = 0; i < 3; ++i) {
    p_(6 + i, 6 + i) = kPriorAngularRate * kPriorAngularRate;
    p_(9 + i, 9 + i) = kPriorLinearRate * kPriorLinearRate;
    p_(12 + i, 12 + i) = kPriorAngularAcceleration * kPriorAngularAcceleration;
    p_(15 + i, 15 + i) = kPriorLinearAcceleration * kPriorLinearAcceleration;
  }
  updates_ = 1;
  past_[0] = {t_ns, updates_, attitude_, x_, p_};
  past_next_ = 1;
  past_count_ = 1;
}

void RateFilter::predict(double dt) {
  // x <- F x, P <- F P F^T + Q with F = [I dt I dt²/2 I; 0 I dt I; 0 0 I] (6x6 blocks) and Q the
  // integrated white jerk of each axis.
  StateMat f = StateMat::Identity();
  for (int i = 0; i < 12; ++i) f(i, i + 6) = dt;
  for (int i = 0; i < 6; ++i) f(i, i + 12) = 0.5 * dt * dt;
  x_ = f * x_;
  p_ = f * p_ * f.transpose();
  const double d2 = dt * dt, d3 = d2 * dt, d4 = d3 * dt, d5 = d4 * dt;
  for (int i = 0; i < 6; ++i) {
    const double q = std::exp(log_q_[static_cast<size_t>(i)]);
    const int a = i, b = i + 6, c = i + 12;
    p_(a, a) += q * d5 / 20;
    p_(a, b) += q * d4 / 8;
    p_(b, a) += q * d4 / 8;
    p_(a, c) += q * d3 / 6;
    p_(c, a) += q * d3 / 6;
    p_(b, b) += q * d3 / 3;
    p_(b, c) += q * d2 / 2;
    p_(c, b) += q * d2 / 2;
    p_(c, c) += q * dt;
  }
  attitude_ = exp_so3(x_.head<3>()) * attitude_;
  x_.head<3>().setZero();
}

bool RateFilter::correct(int64_t t_ns, const Rigid3& measured, const Mat6& r) {
  Vec6 nu;
  nu.head<3>() = log_so3(measured.rotation * attitude_.transpose());
  nu.tail<3>() = measured.translation - x_.segment<3>(3);
  const Mat6 s = p_.topLeftCorner<6, 6>() + r;
  const Eigen::LDLT<Mat6> ldlt(s);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive() || !nu.allFinite()) return false;
  if (opt_.adapt) adapt(t_ns, measured, r);
  // K = P H^T S^-1 with H = [I 0 0]; Joseph form, which keeps P symmetric and positive.
  const Eigen::Matrix<double, kN, 6> k = ldlt.solve(p_.leftCols<6>().transpose()).transpose();
  x_ += k * nu;
  StateMat a = StateMat::Identity();
  a.leftCols<6>() -= k;
  p_ = a * p_ * a.transpose() + k * r * k.transpose();
  attitude_ = exp_so3(x_.head<3>()) * attitude_;
  x_.head<3>().setZero();
  ++updates_;
  Snapshot& snap = past_[past_next_];
  snap = {t_ns, updates_, attitude_, x_, p_};
  past_next_ = (past_next_ + 1) % past_.size();
  past_count_ = std::min(past_count_ + 1, past_.size());
  return true;
}

void RateFilter::adapt(int64_t t_ns, const Rigid3& measured, const Mat6& r) {
  // The prediction of this pose from the state kAdaptLag poses back, which rests on that
  // state's rates: its residual, normalised by the variance the filter gives it, is what a
  // too-large or too-small jerk density shows (a one-step innovation is mostly measurement
  // noise and hardly tells them apart).
  if (past_count_ < past_.size()) return;
  const Snapshot& old = past_[past_next_];  // the oldest
  // A state that rests on few poses still carries the start's diffuse prior and its
  // covariance the start's transient, which the residuals do not follow: they would push the
  // densities down at each restart. Only states past the transient take part.
  if (old.updates < kAdaptFromUpdates) return;
  const double tau = static_cast<double>(t_ns - old.t_ns) * 1e-9;
  const Vec3 turn = old.x.segment<3>(6) * tau + old.x.segment<3>(12) * (0.5 * tau * tau);
  Vec6 nu;
  nu.head<3>() = log_so3(measured.rotation * (exp_so3(turn) * old.attitude).transpose());
  nu.tail<3>() = measured.translation - (old.x.segment<3>(3) + old.x.segment<3>(9) * tau +
                                         old.x.segment<3>(15) * (0.5 * tau * tau));
  if (!nu.allFinite()) return;
  const Eigen::Vector3d h(1.0, tau, 0.5 * tau * tau);
  const double tau5 = tau * tau * tau * tau * tau;
  for (int i = 0; i < 6; ++i) {
    const auto k = static_cast<size_t>(i);
    const int idx[3] = {i, i + 6, i + 12};
    double var = r(i, i) + std::exp(log_q_[k]) * tau5 / 20;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) var += h[a] * old.p(idx[a], idx[b]) * h[b];
    if (!(var > 0.0)) continue;
    const double nis = nu[i] * nu[i] / var;
    log_q_[k] = std::clamp(log_q_[k] + opt_.adapt_gain * (nis - 1.0), log_q_lo_[k], log_q_hi_[k]);
  }
}

RateEstimate RateFilter::estimate() const {
  RateEstimate e;
  e.updates_since_reset = updates_;
  if (updates_ < kMinUpdates) return e;
  e.valid = true;
  e.angular_velocity_in_body = attitude_.transpose() * x_.segment<3>(6);
  e.velocity_in_ground = x_.segment<3>(9);
  Mat6 j = Mat6::Identity();
  j.topLeftCorner<3, 3>() = attitude_.transpose();
  e.covariance = j * p_.block<6, 6>(6, 6) * j.transpose();
  return e;
}

RateEstimate RateFilter::update(int64_t t_ns, RateInput input, const Rigid3& g,
                                const Mat6& covariance) {
  if (!opt_.enabled || input == RateInput::kNone) return {};
  Mat6 r = covariance;
  if (input == RateInput::kUncovaried) {
    const double sa = deg_to_rad(opt_.sigma_without_covariance_deg);
    const double sp = opt_.sigma_without_covariance_mm;
    r.setZero();
    r.diagonal() << sa * sa, sa * sa, sa * sa, sp * sp, sp * sp, sp * sp;
  }
  const bool measures = input != RateInput::kPredictOnly;
  const double dt = static_cast<double>(t_ns - t_ns_) * 1e-9;
  if (started_ && (dt <= 0.0 || dt > max_gap_s_)) {
    started_ = false;
    ++restarts_;
  }
  if (!started_) {
    if (!measures || !r.allFinite()) return {};
    start(t_ns, g, r);
    return estimate();
  }
  predict(dt);
  t_ns_ = t_ns;
  if (measures && !correct(t_ns, g, r)) {
    // A measurement the filter cannot take (a covariance that is not positive): start again
    // from it rather than carry a state that no longer means anything.
    ++restarts_;
    if (!r.allFinite()) {
      started_ = false;
      return {};
    }
    start(t_ns, g, r);
  }
  return estimate();
}

}  // namespace planepose
