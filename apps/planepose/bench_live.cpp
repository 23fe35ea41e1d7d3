// planepose bench's live figures: the latency from "frame complete on the host" to "pose
// published" and the CPU use of the whole pipeline (detection threads, pairing, association and
// solve, output), run in process on the rig's frames. simcam's RenderSource renders every frame
// before the timed run and then delivers each instant on the host clock when its exposure ends,
// as the free-running cameras of the simulated rig do, so the figures hold the pipeline alone:
// neither rendering nor the network. The baseline is the same pipeline with tracking windows
// off (full-frame detection of every frame), run in the same process on the same frames.
#include "bench_live.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include "planepose/lcmio.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/simcam.hpp"
#include "planepose/trajectory.hpp"

namespace planepose::app {

namespace {

constexpr double kWarmupS = 0.5;  // tracking acquired, caches and branch predictors warm
// Passes per configuration, alternating with the baseline's, so that a change in the machine's
// load during the run (other processes) weighs on both alike.
constexpr int kPasses = 2;

int64_t process_cpu_ns() {
  return clock_ns(CLOCK_PROCESS_CPUTIME_ID);
}

// Where `run` hands each pose to its LCM publisher: the latency of the poses after the warm-up
// (the histogram `listen` uses, 1 us bins, allocated once).
class LatencySink final : public PoseSink {
 public:
  explicit LatencySink(int64_t first_seq) : first_seq_(first_seq) {}
  void on_pose(const PoseOutput& p) override {
    if (p.seq < first_seq_) return;
    latency_.add((RenderSource::clock_ns() - p.host_received_ns) / 1000);
    ok_ += p.status == PoseStatus::kOk;
  }
  void on_health(const HealthSnapshot& h) override {
    if (h.final) final_ = h;
  }
  const LatencyHistogram& latency() const { return latency_; }
  int64_t ok() const { return ok_; }
  const HealthSnapshot& final_health() const { return final_; }

 private:
  int64_t first_seq_;
  LatencyHistogram latency_;
  int64_t ok_ = 0;
  HealthSnapshot final_;
};

// One configuration's passes: the latencies in the sink, CPU and wall time summed.
struct LiveRun {
  explicit LiveRun(int warmup) : sink(warmup) {}
  LatencySink sink;
  int64_t cpu_ns = 0, wall_ns = 0, drops = 0;
  double p50_ms() const { return sink.latency().percentile_us(0.50) * 1e-3; }
  double p99_ms() const { return sink.latency().percentile_us(0.99) * 1e-3; }
  double max_ms() const { return static_cast<double>(sink.latency().max_us()) * 1e-3; }
  double cpu_percent() const {
    return 100.0 * static_cast<double>(cpu_ns) / static_cast<double>(std::max<int64_t>(wall_ns, 1));
  }
};

// One real-time pass over the source's frames. CPU: the process' less the source thread's, from
// the end of the warm-up to the last pose.
void run_once(const Config& config, RenderSource& source, bool tracking, int warmup, LiveRun* run) {
  PipelineOptions options = config.pipeline;
  options.tracking = tracking;
  Pipeline pipeline(config.rig, config.detector, config.solver, config.association, options,
                    &run->sink);
  pipeline.start(&source);
  const int64_t measure_from = source.origin_ns() + warmup * options.frame_period_ns;
  while (RenderSource::clock_ns() < measure_from)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const int64_t wall0 = RenderSource::clock_ns(), cpu0 = process_cpu_ns(),
                source0 = source.thread_cpu_ns();
  while (!pipeline.drained()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const int64_t wall1 = RenderSource::clock_ns(), cpu1 = process_cpu_ns(),
                source1 = source.thread_cpu_ns();
  pipeline.stop();
  run->cpu_ns += (cpu1 - cpu0) - (source1 - source0);
  run->wall_ns += wall1 - wall0;
  // The detection queues' drops, the late frames and the output's (the source drops none).
  for (const StageHealth& s : run->sink.final_health().stages) run->drops += s.drops;
}

}  // namespace

const std::vector<std::string>& live_figure_names() {
  static const std::vector<std::string> names = {"live_latency_p50_ms", "live_latency_p99_ms",
                                                 "live_cpu_percent"};
  return names;
}

std::vector<BenchRow> run_live_figures(const Config& config, const std::vector<std::string>& names,
                                       double seconds, std::string* note) {
  if (names.empty()) return {};
  if (!(seconds > 0)) throw std::invalid_argument("bench: live run length must be positive");
  const int64_t period = config.pipeline.frame_period_ns;
  const int warmup = static_cast<int>(std::ceil(kWarmupS * 1e9 / static_cast<double>(period)));
  const int frames =
      warmup + static_cast<int>(std::ceil(seconds / kPasses * 1e9 / static_cast<double>(period)));
  RenderSource source(config.rig, config.simulation.render_options(),
                      Trajectory(TrajectoryKind::kPaper52), frames, period, 1);
  source.set_realtime(true);
  source.prerender();
  LiveRun base(warmup), live(warmup);
  for (int pass = 0; pass < kPasses; ++pass) {
    run_once(config, source, false, warmup, &base);
    run_once(config, source, true, warmup, &live);
  }

  const std::string baseline = "pipeline_full_frame_detect";
  std::vector<BenchRow> rows;
  for (const std::string& n : names) {
    if (n == "live_latency_p50_ms")
      rows.push_back({n, "ms", baseline, live.p50_ms(), base.p50_ms()});
    else if (n == "live_latency_p99_ms")
      rows.push_back({n, "ms", baseline, live.p99_ms(), base.p99_ms()});
    else if (n == "live_cpu_percent")
      rows.push_back({n, "%core", baseline, live.cpu_percent(), base.cpu_percent()});
    else
      throw std::invalid_argument("bench: no live figure named '" + n + "'");
  }
  if (note) {
    const Camera& cam = config.rig.cameras.front();
    char buf[768];
    std::snprintf(
        buf, sizeof buf,
        "live: the whole pipeline in process, %zu cameras %dx%d at %.0f Hz, paper-5.2, frames "
        "rendered beforehand and delivered on the clock at the end of each exposure; %d passes "
        "of %.1f s per configuration, alternating, each measured after %.1f s of warm-up; "
        "latency = frame complete on the host -> pose at the publisher; CPU = the process less "
        "the frame source's thread, %% of one core.\n"
        "  tracking windows: %lld poses, %lld OK, %lld dropped, max %.3f ms\n"
        "  full-frame detect (baseline): %lld poses, %lld OK, %lld dropped, max %.3f ms",
        config.rig.cameras.size(), cam.model.width, cam.model.height, 1e9 / period, kPasses,
        seconds / kPasses, warmup * period * 1e-9,
        static_cast<long long>(live.sink.latency().count()), static_cast<long long>(live.sink.ok()),
        static_cast<long long>(live.drops), live.max_ms(),
        static_cast<long long>(base.sink.latency().count()), static_cast<long long>(base.sink.ok()),
        static_cast<long long>(base.drops), base.max_ms());
    *note = buf;
  }
  return rows;
}

}  // namespace planepose::app
