// The output stage (stages.hpp): poses to the sink, their latency and counts, health reports.
#include <sys/resource.h>

#include <algorithm>

#include "stages.hpp"

namespace planepose::stages {
namespace {

double percentile(std::vector<float>& v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// PoseOutput::covariance as a matrix (row-major, as pose_t carries it).
using RowMajorMat6 = Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>;

// What a pose gives the rate filter: an INVALID one nothing, one with a covariance a
// measurement, an OK one without (PM solver) a measurement of the configured sigmas, a DEGRADED
// one without (its spots failed ML's test) no more than a prediction.
RateInput rate_input(const PoseOutput& p) {
  if (p.status == PoseStatus::kInvalid) return RateInput::kNone;
  for (int i = 0; i < 6; ++i)
    if (p.covariance[static_cast<size_t>(7 * i)] > 0.0) return RateInput::kMeasurement;
  return p.status == PoseStatus::kOk ? RateInput::kUncovaried : RateInput::kPredictOnly;
}

double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace

OutputStage::OutputStage(const PipelineOptions& options, PoseSink* sink,
                         SpscRing<PoseOutput>& poses)
    : opt_(options), sink_(sink), poses_(poses), rates_(options.rates, options.frame_period_ns) {
  latencies_.reserve(65536);
  scratch_.reserve(65536);
}

void OutputStage::reset() {
  rates_.reset();
  last_cpu_ = process_cpu_s();
  last_wall_ = realtime_ns() * 1e-9;
}

void OutputStage::run(RunState& run, HealthParts& parts) {
  const auto period_ns = static_cast<int64_t>(opt_.health_period_s * 1e9);
  int64_t next_health = realtime_ns() + period_ns;
  for (;;) {
    const uint32_t ticket = run.output_waker.ticket();
    bool did = false;
    while (PoseOutput* p = poses_.front()) {
      p->rates = rates_.update(p->t_ns, rate_input(*p), p->ground_from_body,
                               Mat6(RowMajorMat6(p->covariance.data())));
      sink_->on_pose(*p);
      const int64_t now = realtime_ns();
      if (latencies_.size() < latencies_.capacity())
        latencies_.push_back(static_cast<float>((now - p->host_received_ns) * 1e-6));
      ++counts_.poses;
      if (p->status == PoseStatus::kOk)
        ++counts_.ok;
      else if (p->status == PoseStatus::kDegraded)
        ++counts_.degraded;
      else
        ++counts_.invalid;
      poses_.release();
      did = true;
    }
    const int64_t now = realtime_ns();
    if (run.urgent_health.exchange(false, std::memory_order_acq_rel) || now >= next_health) {
      emit_health(parts, false);
      next_health = now + period_ns;
    }
    if (did) continue;
    if (run.stop_output.load(std::memory_order_acquire) && !poses_.front()) {
      emit_health(parts, true);
      return;
    }
    run.output_waker.wait(ticket, std::max<int64_t>(next_health - realtime_ns(), 0));
  }
}

void OutputStage::emit_health(HealthParts& parts, bool final) {
  HealthSnapshot* h = &health_out_;
  h->t_ns = realtime_ns();
  parts.fill_health(h);
  h->poses = counts_.poses;
  h->ok = counts_.ok;
  h->degraded = counts_.degraded;
  h->invalid = counts_.invalid;
  scratch_.assign(latencies_.begin(), latencies_.end());
  h->latency_p50_ms = percentile(scratch_, 0.5);
  h->latency_p99_ms = percentile(scratch_, 0.99);
  h->latency_max_ms = scratch_.empty() ? 0.0 : *std::max_element(scratch_.begin(), scratch_.end());
  const double cpu = process_cpu_s(), wall = h->t_ns * 1e-9;
  h->cpu_percent =
      last_wall_ > 0 ? 100.0 * (cpu - last_cpu_) / std::max(wall - last_wall_, 1e-9) : 0;
  const int64_t bad = (h->degraded + h->invalid) - (last_counts_.degraded + last_counts_.invalid);
  if (bad > 0 && h->state == HealthState::kOk) {
    h->state = HealthState::kDegraded;
    h->message = std::to_string(bad) + " poses not OK since the last report";
  }
  h->final = final;
  // Consumers that see only health_t (no flag for it) read the last report from its text.
  if (final) h->message += (h->message.empty() ? "" : "; ") + std::string("final report: stopping");
  sink_->on_health(*h);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_health_ = *h;
  }
  last_counts_ = counts_;
  last_cpu_ = process_cpu_s();
  last_wall_ = h->t_ns * 1e-9;
  latencies_.clear();  // percentiles per reporting period
}

HealthSnapshot OutputStage::last_health() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_health_;
}

}  // namespace planepose::stages
