// ListenStats (pure figures of `planepose listen`) and PoseListener (its LCM subscriptions).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <type_traits>

#include "lcmio_internal.hpp"
#include "planepose/lcmio.hpp"

namespace planepose {

// --- LatencyHistogram ---

namespace {

// Poses kept for poses_before_truth until the first truth comes (a listener told to pair with a
// truth that never comes must not grow without bound).
constexpr size_t kMaxPosesBeforeTruth = 100'000;

// Bin layout: [0, 10 ms) by 1 us, [10, 100 ms) by 10 us, [0.1, 1 s) by 100 us, [1, 10 s) by 1 ms,
// then one overflow bin.
constexpr int64_t kEdge1 = 10'000, kEdge2 = 100'000, kEdge3 = 1'000'000, kEdge4 = 10'000'000;
constexpr size_t kBins1 = kEdge1;
constexpr size_t kBins2 = kBins1 + (kEdge2 - kEdge1) / 10;
constexpr size_t kBins3 = kBins2 + (kEdge3 - kEdge2) / 100;
constexpr size_t kBins4 = kBins3 + (kEdge4 - kEdge3) / 1000;
constexpr size_t kNumBins = kBins4 + 1;

size_t bin_of(int64_t us) {
  if (us < 0) return 0;
  if (us < kEdge1) return static_cast<size_t>(us);
  if (us < kEdge2) return kBins1 + static_cast<size_t>((us - kEdge1) / 10);
  if (us < kEdge3) return kBins2 + static_cast<size_t>((us - kEdge2) / 100);
  if (us < kEdge4) return kBins3 + static_cast<size_t>((us - kEdge3) / 1000);
  return kBins4;
}

int64_t lower_edge(size_t bin) {
  if (bin < kBins1) return static_cast<int64_t>(bin);
  if (bin < kBins2) return kEdge1 + static_cast<int64_t>(bin - kBins1) * 10;
  if (bin < kBins3) return kEdge2 + static_cast<int64_t>(bin - kBins2) * 100;
  if (bin < kBins4) return kEdge3 + static_cast<int64_t>(bin - kBins3) * 1000;
  return kEdge4;
}

// Nearest-rank percentile of a small sample (sorted in place).
double sample_percentile(std::vector<int64_t>* v, double p) {
  if (v->empty()) return 0.0;
  std::sort(v->begin(), v->end());
  const double rank = std::ceil(std::clamp(p, 0.0, 1.0) * static_cast<double>(v->size()));
  const size_t i = rank < 1.0 ? 0 : static_cast<size_t>(rank) - 1;
  return static_cast<double>((*v)[std::min(i, v->size() - 1)]);
}

double wrap_deg(double d) {
  if (d > -180.0 && d <= 180.0) return d;  // exact where no wrap is needed
  d = std::fmod(d + 180.0, 360.0);
  if (d <= 0) d += 360.0;
  return d - 180.0;
}

ErrorVector error_of(const std::array<double, 3>& est_euler, const std::array<double, 3>& est_pos,
                     const std::array<double, 3>& true_euler,
                     const std::array<double, 3>& true_pos) {
  return {wrap_deg(est_euler[0] - true_euler[0]),
          wrap_deg(est_euler[1] - true_euler[1]),
          wrap_deg(est_euler[2] - true_euler[2]),
          est_pos[0] - true_pos[0],
          est_pos[1] - true_pos[1],
          est_pos[2] - true_pos[2]};
}

std::array<double, 3> arr3(const double (&a)[3]) {
  return {a[0], a[1], a[2]};
}

}  // namespace

LatencyHistogram::LatencyHistogram() : bins_(kNumBins, 0) {}

void LatencyHistogram::add(int64_t us) {
  ++bins_[bin_of(us)];
  max_ = count_ == 0 ? us : std::max(max_, us);
  ++count_;
}

void LatencyHistogram::clear() {
  std::fill(bins_.begin(), bins_.end(), 0);
  count_ = 0;
  max_ = 0;
}

double LatencyHistogram::percentile_us(double p) const {
  if (count_ == 0) return 0.0;
  const double rank_d = std::ceil(std::clamp(p, 0.0, 1.0) * static_cast<double>(count_));
  const int64_t rank = std::max<int64_t>(1, static_cast<int64_t>(rank_d));
  int64_t seen = 0;
  for (size_t b = 0; b < bins_.size(); ++b) {
    seen += bins_[b];
    if (seen >= rank) return static_cast<double>(lower_edge(b));
  }
  return static_cast<double>(max_);
}

ErrorVector pose_error(const pose_t& pose, const truth_t& truth) {
  return error_of(arr3(pose.euler_deg), arr3(pose.position_mm), arr3(truth.euler_deg),
                  arr3(truth.position_mm));
}

// --- ListenStats ---

namespace {

// Angle between two attitudes (w, x, y, z), in 1e-6 deg (the histograms' unit).
int64_t angle_udeg(const std::array<double, 4>& a, const std::array<double, 4>& b) {
  // The angle of a* b by atan2: acos of the dot product loses its precision near zero.
  const Quat q = Quat(a[0], a[1], a[2], a[3]).normalized().conjugate() *
                 Quat(b[0], b[1], b[2], b[3]).normalized();
  return std::llround(rad_to_deg(2 * std::atan2(q.vec().norm(), std::abs(q.w()))) * 1e6);
}

}  // namespace

ListenStats::ListenStats(const ListenOptions& options) : options_(options) {
  interval_latency_.reserve(1024);
}

double ListenStats::median_period_us() const {
  if (n_steps_ < 3) return 0.0;
  decltype(steps_) v{};
  std::copy(steps_.begin(), steps_.begin() + static_cast<std::ptrdiff_t>(n_steps_), v.begin());
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(n_steps_ / 2);
  std::nth_element(v.begin(), mid, v.begin() + static_cast<std::ptrdiff_t>(n_steps_));
  return static_cast<double>(*mid);
}

bool ListenStats::heard_from(const std::string& source_id) {
  if (std::find(s_.sources.begin(), s_.sources.end(), source_id) == s_.sources.end()) {
    if (s_.sources.size() < ListenSummary::kMaxSources) {
      s_.sources.push_back(source_id);
    } else if (beyond_.size() < ListenSummary::kMaxSourcesCounted) {
      beyond_.insert(source_id);
      s_.sources_beyond = static_cast<int64_t>(beyond_.size());
    }
  }
  if (takes(source_id)) return true;
  ++s_.other_source_messages;
  return false;
}

void ListenStats::add_pose(const pose_t& m) {
  if (!heard_from(m.source_id)) return;
  ++s_.poses;
  ++interval_.poses;
  switch (m.status) {
    case pose_t::OK:
      ++s_.ok;
      ++interval_.ok;
      break;
    case pose_t::DEGRADED:
      ++s_.degraded;
      ++interval_.degraded;
      break;
    default:
      ++s_.invalid;
      ++interval_.invalid;
      break;
  }
  latency_.add(m.latency_us);
  interval_latency_.push_back(m.latency_us);

  if (have_last_) {
    const bool seq_jump = m.seq != last_seq_ + 1;
    if (m.seq > last_seq_ + 1) s_.missing += m.seq - last_seq_ - 1;
    const int64_t step = m.utime - last_utime_;
    const double median = median_period_us();
    const bool time_gap = median > 0.0 && static_cast<double>(step) > options_.gap_factor * median;
    if (seq_jump || time_gap) {
      ++s_.gaps;
      ++interval_.gaps;
    }
    if (step > 0) {
      steps_[next_step_] = step;
      next_step_ = (next_step_ + 1) % steps_.size();
      n_steps_ = std::min(n_steps_ + 1, steps_.size());
    }
    s_.first_utime = std::min(s_.first_utime, m.utime);
    s_.last_utime = std::max(s_.last_utime, m.utime);
  } else {
    s_.first_utime = s_.last_utime = m.utime;
    interval_first_utime_ = m.utime;
  }
  have_last_ = true;
  last_seq_ = m.seq;
  last_utime_ = m.utime;
  interval_last_utime_ = m.utime;
  ++interval_utime_poses_;

  LastPose& l = s_.last;
  l.valid = true;
  l.seq = m.seq;
  l.utime = m.utime;
  l.status = m.status;
  l.reason = m.reason;
  l.position_mm = arr3(m.position_mm);
  l.euler_deg = arr3(m.euler_deg);
  l.euler_singular = m.euler_singular;

  if (first_truth_utime_ != INT64_MAX) {
    s_.poses_before_truth += m.utime < first_truth_utime_;
  } else if (poses_before_any_truth_.size() < kMaxPosesBeforeTruth) {
    poses_before_any_truth_.push_back(m.utime);
  } else {
    ++poses_before_any_truth_overflow_;
  }
  if (options_.pair_truth) {
    Sample p;
    p.status = m.status;
    p.position_mm = l.position_mm;
    p.euler_deg = l.euler_deg;
    std::copy(std::begin(m.orientation), std::end(m.orientation), p.orientation.begin());
    std::copy(std::begin(m.covariance), std::end(m.covariance), p.covariance.begin());
    p.has_rates = std::isfinite(m.angular_velocity[0]);
    p.angular_velocity = arr3(m.angular_velocity);
    p.velocity_mm_s = arr3(m.velocity_mm_s);
    std::copy(std::begin(m.rates_covariance), std::end(m.rates_covariance),
              p.rates_covariance.begin());
    p.time_uncertainty_us = m.time_uncertainty_us;
    Sample t;
    int64_t dt = 0;
    if (take_nearest(&pending_truths_, m.utime, &t, &dt))
      match(p, t, dt);
    else
      pending_poses_[m.utime] = p;
    predict(m);
    expire(m.utime);
  }
}

void ListenStats::add_truth(const truth_t& m) {
  ++s_.truths;
  if (first_truth_utime_ == INT64_MAX) {
    first_truth_utime_ = m.utime;
    s_.poses_before_truth = poses_before_any_truth_overflow_;
    for (int64_t u : poses_before_any_truth_) s_.poses_before_truth += u < first_truth_utime_;
    poses_before_any_truth_.clear();
    poses_before_any_truth_.shrink_to_fit();
  }
  if (!options_.pair_truth) return;
  Sample t;
  t.position_mm = arr3(m.position_mm);
  t.euler_deg = arr3(m.euler_deg);
  std::copy(std::begin(m.orientation), std::end(m.orientation), t.orientation.begin());
  t.has_rates = std::isfinite(m.angular_velocity[0]);
  t.angular_velocity = arr3(m.angular_velocity);
  t.velocity_mm_s = arr3(m.velocity_mm_s);
  Sample p;
  int64_t dt = 0;
  if (take_nearest(&pending_poses_, m.utime, &p, &dt))
    match(p, t, -dt);
  else
    pending_truths_[m.utime] = t;
  // The extrapolations made for this instant, and this attitude for those still to come.
  const int64_t tol = options_.truth_tolerance_us;
  auto it = pending_predictions_.lower_bound(m.utime - tol);
  while (it != pending_predictions_.end() && it->first <= m.utime + tol) {
    judge(it->second, t.orientation);
    it = pending_predictions_.erase(it);
  }
  recent_truths_[m.utime] = t.orientation;
  expire(m.utime);
}

bool ListenStats::take_nearest(std::map<int64_t, Sample>* pending, int64_t utime, Sample* out,
                               int64_t* time_error_us) {
  const int64_t tol = options_.truth_tolerance_us;
  auto best = pending->end();
  for (auto it = pending->lower_bound(utime - tol);
       it != pending->end() && it->first <= utime + tol; ++it)
    if (best == pending->end() || std::llabs(it->first - utime) < std::llabs(best->first - utime))
      best = it;
  if (best == pending->end()) return false;
  *out = best->second;
  *time_error_us = utime - best->first;
  pending->erase(best);
  return true;
}

void ListenStats::match(const Sample& pose, const Sample& truth, int64_t time_error_us) {
  ++s_.truth_matched;
  time_error_.add(std::llabs(time_error_us));
  if (const double sigma = pose.time_uncertainty_us; std::isfinite(sigma) && sigma > 0) {
    time_sigma_.add(std::llround(sigma));
    time_within_3_sigma_ += static_cast<double>(std::llabs(time_error_us)) <= 3.0 * sigma + 1.0;
  }
  if (pose.status != pose_t::OK) return;
  errors_.add(error_of(pose.euler_deg, pose.position_mm, truth.euler_deg, truth.position_mm));
  add_pose_nees(pose, truth);
  pose_angle_.add(angle_udeg(pose.orientation, truth.orientation));
  if (pose.has_rates && truth.has_rates) add_rate_error(pose, truth);
}

void ListenStats::predict(const pose_t& m) {
  buffer_.add(m);
  if (m.status != pose_t::OK) return;
  const int64_t at = m.utime + options_.extrapolation_horizon_us;
  const client::Answer a = buffer_.at(at);
  Prediction p;
  std::copy(std::begin(a.orientation), std::end(a.orientation), p.extrapolated.begin());
  std::copy(std::begin(m.orientation), std::end(m.orientation), p.held.begin());
  p.ok = a.status == client::Answer::OK;
  // The truth of that instant may have come already (a daemon slower than a frame period).
  const int64_t tol = options_.truth_tolerance_us;
  const auto it = recent_truths_.lower_bound(at - tol);
  if (it != recent_truths_.end() && it->first <= at + tol)
    judge(p, it->second);
  else
    pending_predictions_[at] = p;
}

void ListenStats::judge(const Prediction& p, const std::array<double, 4>& truth) {
  extrapolated_angle_.add(angle_udeg(p.extrapolated, truth));
  held_angle_.add(angle_udeg(p.held, truth));
  extrapolation_ok_ += p.ok;
}

void ListenStats::add_pose_nees(const Sample& pose, const Sample& truth) {
  const auto rigid = [](const Sample& x) {
    const auto& q = x.orientation;
    return Rigid3{Quat(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix(),
                  Vec3(x.position_mm[0], x.position_mm[1], x.position_mm[2])};
  };
  const Vec6 e = pose_error_vector(rigid(pose), rigid(truth));  // study.hpp's error vector
  const Mat6 c =
      Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(pose.covariance.data());
  const Eigen::LLT<Mat6> llt(c);
  if (!e.allFinite() || llt.info() != Eigen::Success) return;  // no covariance (PM)
  rate_sums_.pose_nees += e.dot(llt.solve(e));
  ++rate_sums_.pose_nees_n;
}

void ListenStats::add_rate_error(const Sample& pose, const Sample& truth) {
  RateSums& r = rate_sums_;
  ++r.n;
  Vec3 ew, ev;
  for (size_t i = 0; i < 3; ++i) {
    ew[static_cast<int>(i)] = pose.angular_velocity[i] - truth.angular_velocity[i];
    ev[static_cast<int>(i)] = pose.velocity_mm_s[i] - truth.velocity_mm_s[i];
    r.w_sum[i] += ew[static_cast<int>(i)];
    r.w_sq[i] += ew[static_cast<int>(i)] * ew[static_cast<int>(i)];
    r.v_sum[i] += ev[static_cast<int>(i)];
    r.v_sq[i] += ev[static_cast<int>(i)] * ev[static_cast<int>(i)];
  }
  // The NEES of each block, where the block is a covariance (positive definite).
  const auto nees = [&](int first, const Vec3& e, double* sum, int64_t* n) {
    Mat3 c;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        c(i, j) = pose.rates_covariance[static_cast<size_t>(6 * (first + i) + first + j)];
    const Eigen::LLT<Mat3> llt(c);
    if (llt.info() != Eigen::Success) return;
    *sum += e.dot(llt.solve(e));
    ++*n;
  };
  nees(0, ew, &r.w_nees, &r.w_nees_n);
  nees(3, ev, &r.v_nees, &r.v_nees_n);
}

void ListenStats::expire(int64_t now_utime) {
  const int64_t oldest = now_utime - options_.match_window_us;
  while (!pending_poses_.empty() && pending_poses_.begin()->first < oldest) {
    pending_poses_.erase(pending_poses_.begin());
    ++s_.truth_unmatched;
  }
  while (!pending_truths_.empty() && pending_truths_.begin()->first < oldest)
    pending_truths_.erase(pending_truths_.begin());
  while (!pending_predictions_.empty() && pending_predictions_.begin()->first < oldest)
    pending_predictions_.erase(pending_predictions_.begin());
  while (!recent_truths_.empty() && recent_truths_.begin()->first < oldest)
    recent_truths_.erase(recent_truths_.begin());
}

void ListenStats::add_health(const health_t& m) {
  if (!heard_from(m.source_id)) return;
  ++s_.health_messages;
  s_.health_state = m.state;
  s_.health_message = m.message;
}

void ListenStats::add_rig(const rig_t& m) {
  if (!heard_from(m.source_id)) return;
  ++s_.rig_messages;
  s_.rig = m;
}

void ListenStats::add_decode_error() {
  ++s_.decode_errors;
}

ListenSummary ListenStats::summary() const {
  ListenSummary s = s_;
  if (first_truth_utime_ == INT64_MAX) s.poses_before_truth = s.poses;
  s.time_error_p50_us = time_error_.percentile_us(0.5);
  s.time_error_p99_us = time_error_.percentile_us(0.99);
  s.time_error_max_us = static_cast<double>(time_error_.max_us());
  s.time_sigma_samples = time_sigma_.count();
  s.time_sigma_p50_us = time_sigma_.percentile_us(0.5);
  s.time_within_3_sigma = s.time_sigma_samples > 0 ? static_cast<double>(time_within_3_sigma_) /
                                                         static_cast<double>(s.time_sigma_samples)
                                                   : 0.0;
  const int64_t span = s.last_utime - s.first_utime;
  s.rate_hz = s.poses > 1 && span > 0
                  ? static_cast<double>(s.poses - 1) * 1e6 / static_cast<double>(span)
                  : 0.0;
  s.latency_p50_ms = latency_.percentile_us(0.50) / 1e3;
  s.latency_p99_ms = latency_.percentile_us(0.99) / 1e3;
  s.latency_max_ms = static_cast<double>(latency_.max_us()) / 1e3;
  s.errors = errors_.stats();
  const RateSums& r = rate_sums_;
  RateErrors& re = s.rate_errors;
  re.samples = r.n;
  if (r.n > 0) {
    const double n = static_cast<double>(r.n);
    for (size_t i = 0; i < 3; ++i) {
      re.angular_rms_deg_s[i] = rad_to_deg(std::sqrt(r.w_sq[i] / n));
      re.angular_mean_deg_s[i] = rad_to_deg(r.w_sum[i] / n);
      re.linear_rms_mm_s[i] = std::sqrt(r.v_sq[i] / n);
      re.linear_mean_mm_s[i] = r.v_sum[i] / n;
    }
  }
  re.angular_nees_samples = r.w_nees_n;
  re.linear_nees_samples = r.v_nees_n;
  re.angular_nees = r.w_nees_n > 0 ? r.w_nees / static_cast<double>(r.w_nees_n) : 0.0;
  re.linear_nees = r.v_nees_n > 0 ? r.v_nees / static_cast<double>(r.v_nees_n) : 0.0;
  ExtrapolationErrors& x = s.extrapolation;
  x.horizon_ms = static_cast<double>(options_.extrapolation_horizon_us) / 1e3;
  x.samples = extrapolated_angle_.count();
  x.ok_answers = extrapolation_ok_;
  x.pose_p99_deg = pose_angle_.percentile_us(0.99) * 1e-6;
  x.extrapolated_p99_deg = extrapolated_angle_.percentile_us(0.99) * 1e-6;
  x.held_p99_deg = held_angle_.percentile_us(0.99) * 1e-6;
  s.pose_nees_samples = r.pose_nees_n;
  s.pose_nees = r.pose_nees_n > 0 ? r.pose_nees / static_cast<double>(r.pose_nees_n) : 0.0;
  return s;
}

ListenInterval ListenStats::take_interval() {
  ListenInterval r = interval_;
  // The previous interval's last pose anchors this one: n poses over the utime they span.
  const int64_t span = interval_last_utime_ - interval_first_utime_;
  const int64_t steps = interval_anchored_ ? interval_utime_poses_ : interval_utime_poses_ - 1;
  r.rate_hz =
      steps > 0 && span > 0 ? static_cast<double>(steps) * 1e6 / static_cast<double>(span) : 0.0;
  r.latency_p50_ms = sample_percentile(&interval_latency_, 0.50) / 1e3;
  r.latency_p99_ms = sample_percentile(&interval_latency_, 0.99) / 1e3;
  interval_ = {};
  interval_latency_.clear();
  interval_utime_poses_ = 0;
  if (have_last_) {
    interval_first_utime_ = interval_last_utime_;
    interval_anchored_ = true;
  }
  return r;
}

// --- PoseListener ---

struct PoseListener::Impl {
  lcm_t* lcm = nullptr;
  std::string pose_channel, truth_channel, health_channel, rig_channel;
  bool truth = false;
  std::vector<lcm_subscription_t*> subscriptions;
  mutable std::mutex mu;
  ListenStats stats;
  // Decode targets, used by whichever thread handles (one at a time).
  pose_t pose_msg{};
  truth_t truth_msg{};
  health_t health_msg{};
  rig_t rig_msg{};
  ListenTap* tap = nullptr;
  std::atomic<bool> running{false};
  std::thread thread;

  explicit Impl(const ListenOptions& o) : stats(o) {}
  ~Impl() {
    if (lcm == nullptr) return;
    for (lcm_subscription_t* s : subscriptions) lcm_unsubscribe(lcm, s);
    lcm_destroy(lcm);
  }

  template <class Msg, void (ListenStats::*Add)(const Msg&)>
  static void on_message(const lcm_recv_buf_t* rbuf, const char*, void* user) {
    auto* self = static_cast<Impl*>(user);
    Msg* msg = nullptr;
    if constexpr (std::is_same_v<Msg, pose_t>) msg = &self->pose_msg;
    if constexpr (std::is_same_v<Msg, truth_t>) msg = &self->truth_msg;
    if constexpr (std::is_same_v<Msg, health_t>) msg = &self->health_msg;
    if constexpr (std::is_same_v<Msg, rig_t>) msg = &self->rig_msg;
    const int n = decode_lcm(msg, rbuf->data, static_cast<int>(rbuf->data_size));
    std::lock_guard<std::mutex> lock(self->mu);
    if (n < 0) {
      self->stats.add_decode_error();
      return;
    }
    (self->stats.*Add)(*msg);
    if (self->tap == nullptr) return;
    if constexpr (std::is_same_v<Msg, pose_t>)
      if (self->stats.takes(msg->source_id)) self->tap->on_pose(*msg);
    if constexpr (std::is_same_v<Msg, truth_t>) self->tap->on_truth(*msg);
  }

  template <class Msg, void (ListenStats::*Add)(const Msg&)>
  void subscribe(const std::string& channel) {
    lcm_subscription_t* s = lcm_subscribe(lcm, channel.c_str(), &on_message<Msg, Add>, this);
    if (s == nullptr) throw std::runtime_error("LCM listener: cannot subscribe to " + channel);
    // Room for a few seconds of poses should the handling thread be held up.
    lcm_subscription_set_queue_capacity(s, 1024);
    subscriptions.push_back(s);
  }
};

PoseListener::PoseListener(const LcmOptions& lcm, const std::string& pose_channel, bool truth,
                           const ListenOptions& options) {
  ListenOptions o = options;
  o.pair_truth = truth;
  impl_ = std::make_unique<Impl>(o);
  Impl& m = *impl_;
  m.pose_channel = pose_channel.empty() ? lcm.pose_channel : pose_channel;
  m.truth_channel = lcm.truth_channel;
  m.health_channel = lcm.health_channel;
  m.rig_channel = lcm.rig_channel;
  m.truth = truth;
  m.lcm = lcmio_detail::create_lcm(lcm.url, "LCM listener");
  m.subscribe<pose_t, &ListenStats::add_pose>(m.pose_channel);
  if (truth) m.subscribe<truth_t, &ListenStats::add_truth>(m.truth_channel);
  m.subscribe<health_t, &ListenStats::add_health>(m.health_channel);
  m.subscribe<rig_t, &ListenStats::add_rig>(m.rig_channel);
}

PoseListener::~PoseListener() {
  stop();
}

void PoseListener::set_tap(ListenTap* tap) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->tap = tap;
}

void PoseListener::start() {
  Impl& m = *impl_;
  if (m.running.exchange(true)) return;
  m.thread = std::thread([&m] {
    while (m.running.load(std::memory_order_relaxed)) {
      if (lcm_handle_timeout(m.lcm, 50) < 0)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
}

void PoseListener::stop() {
  Impl& m = *impl_;
  m.running.store(false);
  if (m.thread.joinable()) m.thread.join();
}

int PoseListener::handle(int timeout_ms) {
  const int r = lcm_handle_timeout(impl_->lcm, timeout_ms);
  return r > 0 ? 1 : r;
}

ListenSummary PoseListener::summary() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->stats.summary();
}

ListenInterval PoseListener::take_interval() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->stats.take_interval();
}

const std::string& PoseListener::pose_channel() const {
  return impl_->pose_channel;
}

}  // namespace planepose
