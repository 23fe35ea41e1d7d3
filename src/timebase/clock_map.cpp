#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "planepose/timebase.hpp"

namespace planepose {

int64_t camera_ticks_to_ns(uint64_t ticks, uint64_t tick_hz) {
  if (tick_hz < 1) return 0;
  // Whole seconds and the remainder apart, as Aravis does, so that nothing overflows.
  const uint64_t s = ticks / tick_hz;
  const uint64_t rest = ((ticks % tick_hz) * 1'000'000'000ull) / tick_hz;
  return static_cast<int64_t>(s * 1'000'000'000ull + rest);
}

std::string ClockMapOptions::check() const {
  if (window < 2) return "window: expected at least 2 latches";
  if (max_round_trip_ns <= 0) return "max_round_trip_ns: expected > 0";
  if (!(slow_factor >= 1.0)) return "slow_factor: expected >= 1";
  if (slow_window < 1) return "slow_window: expected at least 1 latch";
  if (min_samples < 1 || min_samples > window) return "min_samples: expected 1..window";
  if (jump_ns <= 0) return "jump_ns: expected > 0";
  if (jumps_to_reset < 1) return "jumps_to_reset: expected >= 1";
  if (!(outlier_sigmas > 0.0)) return "outlier_sigmas: expected > 0";
  if (!(rate_prior_ppm > 0.0)) return "rate_prior_ppm: expected > 0";
  return {};
}

int64_t ClockFit::to_host_ns(int64_t camera_ns) const {
  const double dx = static_cast<double>(camera_ns - camera_ref_ns);
  return host_ref_ns + std::llround(rate * dx);
}

double ClockFit::sigma_ns(int64_t camera_ns) const {
  const double dx = static_cast<double>(camera_ns - camera_ref_ns) * rate_sigma;
  return std::sqrt(offset_sigma_ns * offset_sigma_ns + dx * dx + systematic_ns * systematic_ns);
}

const char* to_string(LatchVerdict v) {
  switch (v) {
    case LatchVerdict::kAccepted:
      return "accepted";
    case LatchVerdict::kSlow:
      return "slow";
    case LatchVerdict::kOutlier:
      return "outlier";
    case LatchVerdict::kJump:
      return "jump";
    case LatchVerdict::kReset:
      return "reset";
  }
  return "?";
}

namespace {

// A latch fell somewhere in its round trip, uniformly as far as we know: its variance, plus the
// host clock's own read noise.
double latch_variance(const LatchSample& s) {
  const double half = 0.5 * static_cast<double>(s.round_trip_ns());
  constexpr double kReadNoiseNs = 200.0;
  return half * half / 3.0 + kReadNoiseNs * kReadNoiseNs;
}

}  // namespace

ClockMap::ClockMap(const ClockMapOptions& options) : opt_(options) {
  const std::string why = opt_.check();
  if (!why.empty()) throw std::invalid_argument("clock map: " + why);
}

double ClockMap::uncertainty_ns(int64_t camera_ns) const {
  double sigma = fit_.sigma_ns(camera_ns);
  if (fit_.valid)
    for (const LatchSample& s : jumped_)
      sigma = std::max(
          sigma, std::abs(static_cast<double>(s.host_mid_ns() - fit_.to_host_ns(s.camera_ns))));
  return sigma;
}

void ClockMap::reset() {
  window_.clear();
  jumped_.clear();
  recent_rtt_.clear();
  fit_ = ClockFit{};
}

LatchVerdict ClockMap::add(const LatchSample& s) {
  const int64_t rtt = s.round_trip_ns();
  const bool settled = static_cast<int>(window_.size()) >= opt_.min_samples;
  int64_t typical = rtt;  // the median of the recent attempts
  if (!recent_rtt_.empty()) {
    sorted_rtt_.assign(recent_rtt_.begin(), recent_rtt_.end());
    const auto mid = sorted_rtt_.begin() + static_cast<std::ptrdiff_t>(sorted_rtt_.size() / 2);
    std::nth_element(sorted_rtt_.begin(), mid, sorted_rtt_.end());
    typical = *mid;
  }
  if (rtt >= 0) {
    recent_rtt_.push_back(rtt);
    while (static_cast<int>(recent_rtt_.size()) > opt_.slow_window) recent_rtt_.pop_front();
  }
  if (rtt < 0 || rtt > opt_.max_round_trip_ns ||
      (settled && static_cast<double>(rtt) > opt_.slow_factor * static_cast<double>(typical))) {
    ++counts_.slow;
    return LatchVerdict::kSlow;
  }
  if (fit_.valid) {
    const double r = static_cast<double>(s.host_mid_ns() - fit_.to_host_ns(s.camera_ns));
    if (std::abs(r) > static_cast<double>(opt_.jump_ns)) {
      ++counts_.jumps;
      jumped_.push_back(s);
      if (static_cast<int>(jumped_.size()) < opt_.jumps_to_reset) return LatchVerdict::kJump;
      // A clock that has jumped for good: start over from the latches since the jump.
      window_ = std::move(jumped_);
      jumped_.clear();
      refit();
      ++counts_.resets;
      return LatchVerdict::kReset;
    }
    jumped_.clear();
    const double pred = fit_.sigma_ns(s.camera_ns);
    if (settled && std::abs(r) > opt_.outlier_sigmas * std::sqrt(pred * pred + latch_variance(s))) {
      ++counts_.outliers;
      return LatchVerdict::kOutlier;
    }
  }
  window_.push_back(s);
  while (static_cast<int>(window_.size()) > opt_.window) window_.pop_front();
  refit();
  ++counts_.accepted;
  return LatchVerdict::kAccepted;
}

void ClockMap::refit() {
  ClockFit f;
  if (window_.empty()) {
    fit_ = f;
    return;
  }
  // Relative to the oldest latch, in double: camera times are up to ~1e18 ns, differences in a
  // window are seconds. y is host minus camera (the nominal 1:1 removed), so the slope d fitted
  // to it is the rate's deviation, and its prior is 0 +- rate_prior_ppm.
  const int64_t cam0 = window_.front().camera_ns;
  const int64_t host0 = window_.front().host_mid_ns();
  double sw = 0, swx = 0, swy = 0, swh = 0;
  f.fastest_round_trip_ns = window_.front().round_trip_ns();
  for (const LatchSample& s : window_) {
    const double w = 1.0 / latch_variance(s);
    swh += w * 0.5 * static_cast<double>(s.round_trip_ns());
    const double x = static_cast<double>(s.camera_ns - cam0);
    const double y = static_cast<double>(s.host_mid_ns() - host0) - x;
    sw += w;
    swx += w * x;
    swy += w * y;
    f.fastest_round_trip_ns = std::min(f.fastest_round_trip_ns, s.round_trip_ns());
  }
  const double xm = swx / sw, ym = swy / sw;
  double sxx = 0, sxy = 0;
  for (const LatchSample& s : window_) {
    const double w = 1.0 / latch_variance(s);
    const double x = static_cast<double>(s.camera_ns - cam0);
    const double y = static_cast<double>(s.host_mid_ns() - host0) - x;
    sxx += w * (x - xm) * (x - xm);
    sxy += w * (x - xm) * (y - ym);
  }
  const double prior = 1.0 / (opt_.rate_prior_ppm * 1e-6 * opt_.rate_prior_ppm * 1e-6);
  const double d = sxy / (sxx + prior);
  double chi2 = 0, sr2 = 0;
  for (const LatchSample& s : window_) {
    const double x = static_cast<double>(s.camera_ns - cam0);
    const double y = static_cast<double>(s.host_mid_ns() - host0) - x;
    const double r = y - (ym + d * (x - xm));
    chi2 += r * r / latch_variance(s);
    sr2 += r * r;
  }
  const int n = static_cast<int>(window_.size());
  const double scale = n > 2 ? std::max(1.0, chi2 / (n - 2)) : 1.0;
  f.valid = true;
  f.samples = n;
  f.rate = 1.0 + d;
  f.rate_sigma = std::sqrt(scale / (sxx + prior));
  f.offset_sigma_ns = std::sqrt(scale / sw);
  // Where inside their round trips the latches fell is not averaged away: a camera may latch
  // early (or late) in every one alike. The fit's offset is off by up to the weighted mean of
  // the half round trips, uniformly as far as we know.
  f.systematic_ns = swh / sw / std::sqrt(3.0);
  f.residual_rms_ns = std::sqrt(sr2 / n);
  // The reference on whole nanoseconds, the line moved onto it.
  const int64_t xr = std::llround(xm);
  f.camera_ref_ns = cam0 + xr;
  f.host_ref_ns = host0 + xr + std::llround(ym + d * (static_cast<double>(xr) - xm));
  f.last_latch_host_ns = window_.back().host_mid_ns();
  fit_ = f;
}

}  // namespace planepose
