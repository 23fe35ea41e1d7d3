// planepose run: the measurement daemon (issue 5). Cameras (Aravis) -> pipeline -> LCM, in the
// foreground, logging to stderr; stops on SIGINT/SIGTERM, --frames or --duration, draining the
// pipeline and publishing a final health message.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "commands.hpp"
#include "daemon.hpp"
#include "planepose/acquire.hpp"
#include "planepose/config.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/pipeline.hpp"

namespace planepose::app {

namespace {

// Passes poses and health on to LCM, counts poses for --frames, and logs health once a period.
class DaemonSink final : public PoseSink {
 public:
  DaemonSink(PoseSink* next, int64_t max_poses) : next_(next), max_poses_(max_poses) {}
  void on_pose(const PoseOutput& pose) override {
    next_->on_pose(pose);
    if (poses_.fetch_add(1, std::memory_order_relaxed) + 1 >= max_poses_ && max_poses_ > 0)
      done_.store(true, std::memory_order_release);
  }
  void on_health(const HealthSnapshot& h) override {
    next_->on_health(h);
    std::ostringstream s;
    s.setf(std::ios::fixed);
    s.precision(2);
    s << "health " << to_string(h.state) << ": poses " << h.poses << " (ok " << h.ok
      << ", degraded " << h.degraded << ", invalid " << h.invalid << "), latency p50 "
      << h.latency_p50_ms << " ms p99 " << h.latency_p99_ms << " ms max " << h.latency_max_ms
      << " ms, cpu " << h.cpu_percent << "%";
    for (const CameraHealth& c : h.cameras)
      s << "; " << c.id << (c.connected ? "" : " LOST") << " frames " << c.frames << " drops "
        << c.drops() << " reconnects " << c.reconnects;
    for (const StageHealth& st : h.stages)
      if (st.drops > 0) s << "; stage " << st.name << " dropped " << st.drops;
    if (!h.message.empty()) s << " (" << h.message << ")";
    if (h.final) s << " [final]";
    log_line(h.state == HealthState::kOk ? kInfo : kWarning, s.str());
  }
  bool done() const { return done_.load(std::memory_order_acquire); }

 private:
  PoseSink* next_;
  int64_t max_poses_;
  std::atomic<int64_t> poses_{0};
  std::atomic<bool> done_{false};
};

}  // namespace

int cmd_run(int argc, char** argv) {
  ArgParser args(
      "run",
      "planepose run --config FILE [--frames N] [--duration S] [--check-config] [--print-config]",
      "The measurement daemon: opens the rig's cameras (GigE Vision through Aravis), measures\n"
      "the pose of every frame instant (spots -> association -> intersected planes) and publishes\n"
      "it on LCM (PLANEPOSE_POSE, PLANEPOSE_SPOTS per camera frame, PLANEPOSE_HEALTH at 1 Hz).\n"
      "Runs in the foreground and logs to stderr; stops on SIGINT/SIGTERM (or --frames,\n"
      "--duration), drains and publishes a final health message. A camera that goes away is\n"
      "reported at once (DEGRADED) and reconnected; the daemon never exits for it.\n"
      "--check-config validates the configuration without opening cameras.");
  args.option("config", "FILE", "rig configuration (YAML)");
  args.option("frames", "N", "stop after N poses (default: run until stopped)");
  args.option("duration", "S", "stop after S seconds (default: run until stopped)");
  args.flag("check-config", "validate the configuration and exit");
  args.flag("print-config", "print the effective configuration (defaults filled in) on stdout");
  args.option("replay", "PATH", "replay a recording or image folder (not in this build)");
  args.option("record", "DIR", "record frames and outputs (not in this build)");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  if (!args.has("config")) throw UsageError("run: --config FILE is required");
  if (args.has("replay") || args.has("record"))
    throw UsageError(
        "run: --replay and --record are not in this build (recording and replay "
        "come with issue 6)");
  const long long frames = args.has("frames") ? args.get_int("frames") : 0;
  if (args.has("frames") && frames < 1) throw UsageError("run: --frames: expected an integer >= 1");
  const double duration = args.has("duration") ? args.get_double("duration") : 0.0;
  if (args.has("duration") && !(duration > 0))
    throw UsageError("run: --duration: expected a number of seconds > 0");

  const Config config = load_config(args.get("config"));
  if (args.has("print-config")) std::cout << effective_config_yaml(config);
  if (args.has("check-config")) {
    std::cerr << args.get("config") << ": valid (" << config.rig.walls.size() << " walls, "
              << config.rig.cameras.size() << " cameras, " << config.rig.target.disks.size()
              << " disks, " << config.rig.spots_expected() << " spots expected)\n";
    return kExitOk;
  }

  // SIGINT/SIGTERM are taken here by sigtimedwait; blocked before any thread exists so that
  // every thread inherits the mask.
  const sigset_t stop_signals = block_stop_signals();

  log_line(kInfo, "planepose run: configuration " + args.get("config") + " (effective):");
  {
    std::istringstream yaml(effective_config_yaml(config));
    for (std::string line; std::getline(yaml, line);) log_line(kInfo, "  " + line);
  }

  std::unique_ptr<LcmPublisher> lcm;
  try {
    lcm = std::make_unique<LcmPublisher>(config.lcm, config.rig);
  } catch (const std::exception& e) {
    log_line(kError, std::string("run: LCM: ") + e.what());
    return kExitRuntime;
  }
  DaemonSink sink(lcm.get(), frames);
  AravisSource source(config.rig, config.acquisition,
                      [](int level, const std::string& line) { log_line(level, line); });
  Pipeline pipeline(config.rig, config.detector, config.solver, config.association, config.pipeline,
                    &sink);
  try {
    pipeline.start(&source);
  } catch (const std::exception& e) {
    // A camera that does not answer or refuses a setting: a configuration / rig problem.
    log_line(kError, std::string("run: ") + e.what());
    pipeline.stop();
    return kExitUsage;
  }
  log_line(kNotice, "run: measuring (" + std::to_string(config.rig.cameras.size()) +
                        " cameras); SIGINT or SIGTERM stops");
  notify_service_manager("READY=1");
  const int64_t watchdog_us = watchdog_interval_us();
  const auto started = std::chrono::steady_clock::now();
  auto next_watchdog = started;
  int stop_signal = 0;
  for (;;) {
    timespec ts{0, 20'000'000};
    siginfo_t info{};
    const int sig = sigtimedwait(&stop_signals, &info, &ts);
    if (sig == SIGINT || sig == SIGTERM) {
      stop_signal = sig;
      break;
    }
    const auto now = std::chrono::steady_clock::now();
    if (sink.done()) break;
    if (duration > 0 && now - started >= std::chrono::duration<double>(duration)) break;
    if (watchdog_us > 0 && now >= next_watchdog) {
      notify_service_manager("WATCHDOG=1");
      next_watchdog = now + std::chrono::microseconds(watchdog_us / 2);
    }
  }
  notify_service_manager("STOPPING=1");
  log_line(kNotice, std::string("run: stopping") +
                        (stop_signal ? std::string(" on ") + strsignal(stop_signal) : ""));
  pipeline.stop();
  const HealthSnapshot h = pipeline.health();
  log_line(kNotice, "run: " + std::to_string(h.poses) + " poses (" + std::to_string(h.ok) +
                        " OK), final health published");
  return kExitOk;
}

}  // namespace planepose::app
