// Angular and linear rates from the pose stream (issue 17): a causal Kalman filter with a
// constant-acceleration model per axis, on the rotation group for the attitude, whose process
// noise adapts to the motion so that the rates' covariance stays honest. Pure code over value
// types: the pipeline's output stage runs one filter over the poses in time order.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "planepose/core.hpp"
#include "planepose/options.hpp"

namespace planepose {

struct RateOptions {
  bool enabled = true;
  // White-jerk spectral densities the filter starts from, per ground axis: rotation in rad²/s⁵,
  // translation in mm²/s⁵ (docs/rates.md gives how to choose them).
  double angular_jerk_psd = 1e-3;
  double linear_jerk_psd = 1e3;
  // Residual-matched adaptation of the densities: each axis' log density moves by
  // adapt_gain x (normalised squared residual - 1) per pose, the residual of the pose's
  // prediction from the state five poses back; within adapt_range of its start (a factor either
  // way). Off: the densities stay as given.
  bool adapt = true;
  double adapt_gain = 0.1;
  double adapt_range = 1e4;
  // A step between poses longer than this many frame periods (or backwards in time) restarts
  // the filter.
  double max_gap_periods = 5.0;
  // Measurement sigmas for an OK pose without covariance (solver.method pm), per axis.
  double sigma_without_covariance_deg = 0.01;
  double sigma_without_covariance_mm = 0.5;
  std::string check() const;
};

// The `rates` section of the config (options.hpp).
const OptionSection<RateOptions>& rate_options_section();

struct RateEstimate {
  // false: no rates (NaN in pose_t): an INVALID pose, rates off, or fewer than three poses since
  // the filter (re)started.
  bool valid = false;
  Vec3 angular_velocity_in_body = Vec3::Zero();  // rad/s
  Vec3 velocity_in_ground = Vec3::Zero();        // mm/s
  // Of (angular_velocity_in_body rad/s, velocity_in_ground mm/s).
  Mat6 covariance = Mat6::Zero();
  int updates_since_reset = 0;  // poses the estimate rests on since the last restart
};

// What a pose brings to the filter.
enum class RateInput {
  kMeasurement,  // a pose with its 6x6 ground-frame covariance (rotation rad, translation mm)
  kUncovaried,   // a pose without covariance: RateOptions' sigmas stand in for it
  kPredictOnly,  // no pose worth updating with (DEGRADED without covariance): prediction only
  kNone,         // no pose (INVALID): nothing changes, no rates
};

class RateFilter {
 public:
  static constexpr int kStates = 18;  // (rotation error, position), their rates, accelerations
  using StateMat = Eigen::Matrix<double, kStates, kStates>;
  using StateVec = Eigen::Matrix<double, kStates, 1>;

  // frame_period_ns: the poses' nominal spacing (max_gap_periods is in its units).
  explicit RateFilter(const RateOptions& options = {}, int64_t frame_period_ns = 10'000'000);

  // The next pose in time order (t_ns: its mid-exposure instant). `covariance` is read for
  // kMeasurement only. Never allocates.
  RateEstimate update(int64_t t_ns, RateInput input, const Rigid3& ground_from_body,
                      const Mat6& covariance);
  void reset();  // forget the motion's state (the adapted densities are kept)

  // The current per-axis jerk densities: rotation x, y, z (rad²/s⁵), translation (mm²/s⁵).
  std::array<double, 6> jerk_psd() const;
  int64_t restarts() const { return restarts_; }

 private:
  void start(int64_t t_ns, const Rigid3& ground_from_body, const Mat6& r);
  void predict(double dt);
  bool correct(int64_t t_ns, const Rigid3& measured, const Mat6& r);
  void adapt(int64_t t_ns, const Rigid3& measured, const Mat6& r);
  RateEstimate estimate() const;

  RateOptions opt_;
  double max_gap_s_;
  bool started_ = false;
  int64_t t_ns_ = 0;
  Mat3 attitude_ = Mat3::Identity();  // the filter's ground_from_body rotation
  StateVec x_ = StateVec::Zero();     // x_.head<3>() is the rotation error, folded after a step
  StateMat p_ = StateMat::Zero();
  std::array<double, 6> log_q_{};
  std::array<double, 6> log_q_lo_{}, log_q_hi_{};
  int updates_ = 0;
  int64_t restarts_ = 0;
  // The last kAdaptLag posteriors since the start, for the adaptation's lagged residuals.
  static constexpr size_t kAdaptLag = 5;
  struct Snapshot {
    int64_t t_ns = 0;
    int updates = 0;  // the poses the state rested on
    Mat3 attitude = Mat3::Identity();
    StateVec x = StateVec::Zero();
    StateMat p = StateMat::Zero();
  };
  std::array<Snapshot, kAdaptLag> past_{};
  size_t past_next_ = 0, past_count_ = 0;
};

}  // namespace planepose
