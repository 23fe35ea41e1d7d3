// planepose run: the measurement daemon (issue 5). Cameras (Aravis) -> pipeline -> LCM, in the
// foreground, logging to stderr; stops on SIGINT/SIGTERM, --frames or --duration, draining the
// pipeline and publishing a final health message. --record DIR keeps the frames and outputs in
// LCM event logs; --replay PATH runs the same pipeline on a recording or an image folder
// (issue 6, record.hpp).
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <sstream>
#include <thread>

#include "cli.hpp"
#include "commands.hpp"
#include "daemon.hpp"
#include "planepose/acquire.hpp"
#include "planepose/config.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/record.hpp"
#include "version.hpp"

namespace planepose::app {

namespace {

// Passes poses and health on to LCM, counts poses for --frames, and logs health once a period.
// A live camera's clock for the health line: state and 1-sigma (nothing for exact/recorded).
std::string clock_text(const CameraHealth& c) {
  if (c.clock == ClockState::kExact || c.clock == ClockState::kRecorded) return "";
  char text[96];
  if (c.clock == ClockState::kUnsynced)
    std::snprintf(text, sizeof text, " clock unsynced");
  else
    std::snprintf(text, sizeof text, " clock %s +-%.1f us", to_string(c.clock),
                  c.clock_uncertainty_us);
  return text;
}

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
        << c.drops() << " reconnects " << c.reconnects
        << (c.missed_triggers > 0 ? " missed-triggers " + std::to_string(c.missed_triggers) : "")
        << clock_text(c);
    for (const StageHealth& st : h.stages)
      if (st.drops > 0) s << "; stage " << st.name << " dropped " << st.drops;
    if (h.instants_without_frames > 0)
      s << "; " << h.instants_without_frames << " instants without any frame";
    if (!h.message.empty()) s << " (" << h.message << ")";
    if (h.final) s << " [final]";
    log_line(h.state == HealthState::kOk || h.state == HealthState::kStarting ? kInfo : kWarning,
             s.str());
  }
  bool done() const { return done_.load(std::memory_order_acquire); }

 private:
  PoseSink* next_;
  int64_t max_poses_;
  std::atomic<int64_t> poses_{0};
  std::atomic<bool> done_{false};
};

// Hands every pose and health snapshot to each of its sinks in turn (publisher, recorder, CSV).
class FanOutSink final : public PoseSink {
 public:
  void add(PoseSink* s) {
    if (s) sinks_.push_back(s);
  }
  void on_pose(const PoseOutput& pose) override {
    for (PoseSink* s : sinks_) s->on_pose(pose);
  }
  void on_health(const HealthSnapshot& h) override {
    for (PoseSink* s : sinks_) s->on_health(h);
  }

 private:
  std::vector<PoseSink*> sinks_;
};

// --poses-csv: the pose CSV of docs/formats.md (imageio's writer), one row per pose.
class PoseCsvSink final : public PoseSink {
 public:
  explicit PoseCsvSink(const std::string& path) : path_(path), out_(path, std::ios::binary) {
    if (!out_) throw UsageError("run: --poses-csv: cannot create '" + path + "'");
    out_ << pose_csv_header() << "\n";
  }
  void on_pose(const PoseOutput& pose) override {
    out_ << format_pose_csv_row(pose_record(pose)) << "\n";
  }
  void on_health(const HealthSnapshot&) override {}
  // False when the file could not be written completely (disk full).
  bool close() {
    out_.close();
    return !out_.fail();
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::ofstream out_;
};

// The simulator's truth, when recording: its own LCM instance and thread, into the recording.
class TruthTap {
 public:
  TruthTap(const LcmOptions& options, RecordWriter* writer) : lcm_(options.url), writer_(writer) {
    if (!lcm_.good()) return;
    // subscribeFunction, not a member pointer: GCC 12's -fsanitize=vptr (README).
    lcm_.subscribeFunction(options.truth_channel, &TruthTap::on_message, this);
    thread_ = std::thread([this] {
      while (!stop_.load(std::memory_order_acquire)) lcm_.handleTimeout(50);
    });
  }
  ~TruthTap() {
    stop_.store(true, std::memory_order_release);
    if (thread_.joinable()) thread_.join();
  }

 private:
  static void on_message(const lcm::ReceiveBuffer* rbuf, const std::string&, TruthTap* self) {
    self->writer_->on_truth(static_cast<const uint8_t*>(rbuf->data), rbuf->data_size,
                            rbuf->recv_utime);
  }
  lcm::LCM lcm_;
  RecordWriter* writer_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Replay progress: a bar redrawn in place on a terminal, a plain line every few seconds else.
class ProgressReport {
 public:
  ProgressReport() : tty_(isatty(STDERR_FILENO) == 1), start_(std::chrono::steady_clock::now()) {}
  void update(const ReplaySource::Progress& p, bool last) {
    const auto now = std::chrono::steady_clock::now();
    if (!last && now < next_) return;
    next_ = now + std::chrono::milliseconds(tty_ ? 200 : 5000);
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? p.frames / elapsed : 0;
    const double eta = p.fraction > 0.001 ? elapsed * (1 - p.fraction) / p.fraction : 0;
    char line[256];
    if (tty_) {
      const int width = 30, fill = static_cast<int>(std::lround(p.fraction * width));
      std::string bar(static_cast<size_t>(fill), '#');
      bar.resize(width, '.');
      std::snprintf(
          line, sizeof line, "\r[%s] %5.1f%%  %lld frames  %.0f frames/s  t=%.2f s  ETA %.0f s ",
          bar.c_str(), 100 * p.fraction, static_cast<long long>(p.frames), rate, p.position_s, eta);
      std::fputs(line, stderr);
      if (last) std::fputs("\n", stderr);
      std::fflush(stderr);
    } else {
      std::snprintf(line, sizeof line,
                    "replay: %.1f%%, %lld frames, %.0f frames/s, t=%.2f s, ETA %.0f s",
                    100 * p.fraction, static_cast<long long>(p.frames), rate, p.position_s, eta);
      log_line(kInfo, line);
    }
  }

 private:
  bool tty_;
  std::chrono::steady_clock::time_point start_, next_;
};

double parse_speed(const std::string& s) {
  if (s == "max") return 0;
  if (s == "realtime") return 1;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !(v > 0) || !std::isfinite(v))
    throw UsageError("run: --speed: expected realtime, max or a factor > 0, found '" + s + "'");
  return v;
}

}  // namespace

int cmd_run(int argc, char** argv) {
  ArgParser args(
      "run",
      "planepose run --config FILE [--frames N] [--duration S] [--record DIR] [--check-config]\n"
      "       planepose run [--config FILE] --replay PATH [--speed max|realtime|F] [--from T]\n"
      "                     [--to T] [--poses-csv FILE] [--no-publish]",
      "The measurement daemon: opens the rig's cameras (GigE Vision through Aravis), measures\n"
      "the pose of every frame instant (spots -> association -> intersected planes) and publishes\n"
      "it on LCM (PLANEPOSE_POSE, PLANEPOSE_SPOTS per camera frame, PLANEPOSE_HEALTH at 1 Hz).\n"
      "Runs in the foreground and logs to stderr; stops on SIGINT/SIGTERM (or --frames,\n"
      "--duration), drains and publishes a final health message; SIGHUP is logged and changes\n"
      "nothing (no reload: restart for a changed configuration). A camera that goes away is\n"
      "reported at once (DEGRADED) and reconnected; the daemon never exits for it.\n"
      "--check-config validates the configuration without opening cameras.");
  add_config_option(args, Need::kOptional);
  args.option("frames", "N", "stop after N poses (default: run until stopped)");
  args.option("duration", "S", "stop after S seconds (default: run until stopped)");
  args.flag("check-config", "validate the configuration and exit");
  args.flag("print-config", "print the effective configuration (defaults filled in) on stdout");
  args.option("record", "DIR",
              "record the frames, the configuration and the outputs into DIR (LCM event logs, "
              "rotated by size; config section record)");
  args.option("replay", "PATH",
              "measure from a recording (file or folder), an image folder (frames.csv) or a "
              "spots-only LCM log instead of the cameras; --config may then be left out when the "
              "recording holds its configuration");
  args.option("speed", "S", "replay pace: max, realtime or a factor of real time", "max");
  args.option("from", "T",
              "replay from T: seconds from the start (2.5, 2.5s) or a timestamp in ns");
  args.option("to", "T", "replay up to T (as --from)");
  args.option("poses-csv", "FILE", "write every pose to FILE (pose CSV, docs/formats.md)");
  args.flag("no-publish", "publish nothing on LCM");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  const bool replay = args.has("replay");
  if (!args.has("config") && !replay) throw UsageError("run: --config FILE is required");
  if (replay && args.has("record"))
    throw UsageError("run: --record and --replay: a replay is recorded already; pick one");
  for (const char* o : {"speed", "from", "to"})
    if (args.has(o) && !replay) throw UsageError(std::string("run: --") + o + " needs --replay");
  ReplayOptions replay_options;
  replay_options.speed = parse_speed(args.get("speed"));
  try {
    if (args.has("from")) replay_options.from = ReplayBound::parse(args.get("from"), "run: --from");
    if (args.has("to")) replay_options.to = ReplayBound::parse(args.get("to"), "run: --to");
  } catch (const RecordError& e) {
    throw UsageError(e.what());
  }
  if (const std::string e = replay_options.check(); !e.empty()) throw UsageError("run: " + e);
  const long long frames = args.has("frames") ? args.get_int("frames") : 0;
  if (args.has("frames") && frames < 1) throw UsageError("run: --frames: expected an integer >= 1");
  const double duration = args.has("duration") ? args.get_double("duration") : 0.0;
  if (args.has("duration") && !(duration > 0))
    throw UsageError("run: --duration: expected a number of seconds > 0");

  Config config;
  if (args.has("config")) {
    config = load_config(args.get("config"));
  } else {
    std::string yaml;
    try {
      yaml = ReplaySource::recorded_config(args.get("replay"));
    } catch (const RecordError& e) {
      throw UsageError(std::string("run: --replay: ") + e.what());
    }
    if (yaml.empty())
      throw UsageError("run: --replay " + args.get("replay") +
                       ": holds no configuration; give --config FILE");
    config = parse_config(yaml, args.get("replay") + " (recorded configuration)");
  }
  if (args.has("print-config")) std::cout << effective_config_yaml(config);
  if (args.has("check-config")) {
    std::cerr << args.get("config") << ": valid (" << config.rig.walls.size() << " walls, "
              << config.rig.cameras.size() << " cameras, " << config.rig.target.disks.size()
              << " disks, " << config.rig.spots_expected() << " spots expected)\n";
    return kExitOk;
  }

  // SIGINT/SIGTERM (stop) and SIGHUP (logged, see daemon.hpp) are taken here by sigtimedwait;
  // blocked before any thread exists so that every thread inherits the mask.
  const sigset_t daemon_signals = block_daemon_signals();
  const std::string config_name = args.has("config") ? args.get("config") : args.get("replay");

  log_line(kNotice, "planepose " + version_text() + ": run " +
                        (args.has("replay") ? "--replay " + args.get("replay") : "live"));
  log_line(kInfo, "planepose run: configuration " + config_name + " (effective):");
  const std::string effective = effective_config_yaml(config);
  {
    std::istringstream yaml(effective);
    for (std::string line; std::getline(yaml, line);) log_line(kInfo, "  " + line);
  }

  // The rig and this daemon, for consumers (PLANEPOSE_RIG) and the recording.
  const rig_t rig_description =
      rig_message(config.rig, config.lcm, "planepose " + version_text(), effective);
  log_line(kInfo, "run: config hash " + rig_description.config_hash + " (rig_t on " +
                      config.lcm.rig_channel + ")");
  std::unique_ptr<LcmPublisher> lcm;
  if (!args.has("no-publish")) {
    try {
      lcm = std::make_unique<LcmPublisher>(config.lcm, config.rig, &rig_description);
    } catch (const std::exception& e) {
      log_line(kError, std::string("run: LCM: ") + e.what());
      return kExitRuntime;
    }
  }
  std::unique_ptr<PoseCsvSink> csv;
  if (args.has("poses-csv")) csv = std::make_unique<PoseCsvSink>(args.get("poses-csv"));
  auto log_fn = [](int level, const std::string& line) { log_line(level, line); };

  std::unique_ptr<RecordWriter> recorder;
  if (args.has("record")) {
    try {
      recorder = std::make_unique<RecordWriter>(args.get("record"), config.record, config.rig,
                                                config.lcm, effective, log_fn,
                                                read_file(args.get("config")), &rig_description);
    } catch (const RecordError& e) {
      throw UsageError(std::string("run: --record: ") + e.what());
    }
  }
  std::unique_ptr<ReplaySource> replay_source;
  if (replay) {
    replay_options.buffers = std::max(replay_options.buffers, config.pipeline.queue_capacity + 2);
    try {
      replay_source = std::make_unique<ReplaySource>(args.get("replay"), config.rig, config.lcm,
                                                     replay_options, log_fn);
    } catch (const RecordError& e) {
      throw UsageError(std::string("run: --replay: ") + e.what());
    } catch (const ImageIoError& e) {
      throw UsageError(std::string("run: --replay: ") + e.what());
    }
  }
  // The recording's truth goes back on LCM beside the poses, so `listen --truth` works on a
  // replay as on the test stand.
  std::unique_ptr<lcm::LCM> truth_out;
  if (replay_source && lcm) {
    truth_out = std::make_unique<lcm::LCM>(config.lcm.url);
    if (truth_out->good()) {
      lcm::LCM* out = truth_out.get();
      const std::string channel = config.lcm.truth_channel;
      replay_source->set_truth_handler([out, channel](const uint8_t* d, size_t n, int64_t) {
        out->publish(channel, d, static_cast<unsigned>(n));
      });
    }
  }

  FanOutSink fan;
  fan.add(lcm.get());
  fan.add(recorder.get());
  fan.add(csv.get());
  DaemonSink sink(&fan, frames);
  std::unique_ptr<AravisSource> cameras;
  FrameSource* source = replay_source.get();
  if (!source) {
    cameras = std::make_unique<AravisSource>(config.rig, config.acquisition, log_fn);
    source = cameras.get();
  }
  Pipeline pipeline(config.rig, config.detector, config.solver, config.association, config.pipeline,
                    &sink);
  pipeline.set_recorder(recorder.get());
  std::unique_ptr<TruthTap> truth_in;
  if (recorder) truth_in = std::make_unique<TruthTap>(config.lcm, recorder.get());
  try {
    pipeline.start(source);
  } catch (const std::exception& e) {
    // A camera that does not answer or refuses a setting: a configuration / rig problem.
    log_line(kError, std::string("run: ") + e.what());
    pipeline.stop();
    return kExitUsage;
  }
  if (const std::string priority = pipeline.thread_priority(); !priority.empty())
    log_line(priority.rfind("normal", 0) == 0 ? kWarning : kInfo,
             "run: stage threads (detection, solve, output) at " + priority);
  if (replay)
    log_line(kNotice,
             "run: replaying " + args.get("replay") + " (" +
                 (replay_source->kind() == ReplaySource::Kind::kImageFolder ? "image folder"
                  : replay_source->kind() == ReplaySource::Kind::kSpots
                      ? "spots only: re-solving the poses from the recorded spots"
                      : "recording") +
                 ", speed " + args.get("speed") + "); SIGINT or SIGTERM stops");
  else
    log_line(kNotice, "run: measuring (" + std::to_string(config.rig.cameras.size()) + " cameras" +
                          (recorder ? ", recording into " + args.get("record") : "") +
                          "); SIGINT or SIGTERM stops");
  notify_service_manager("READY=1");
  const int64_t watchdog_us = watchdog_interval_us();
  const auto started = std::chrono::steady_clock::now();
  auto next_watchdog = started;
  int stop_signal = 0;
  ProgressReport progress;
  for (;;) {
    timespec ts{0, replay ? 5'000'000 : 20'000'000};
    siginfo_t info{};
    const int sig = sigtimedwait(&daemon_signals, &info, &ts);
    if (sig == SIGINT || sig == SIGTERM) {
      stop_signal = sig;
      break;
    }
    if (sig == SIGHUP) log_line(kNotice, sighup_log_text());
    const auto now = std::chrono::steady_clock::now();
    if (sink.done()) break;
    if (duration > 0 && now - started >= std::chrono::duration<double>(duration)) break;
    if (replay_source) {
      progress.update(replay_source->progress(), false);
      if (pipeline.drained()) break;
    }
    if (watchdog_us > 0 && now >= next_watchdog) {
      notify_service_manager("WATCHDOG=1");
      next_watchdog = now + std::chrono::microseconds(watchdog_us / 2);
    }
  }
  notify_service_manager("STOPPING=1");
  log_line(kNotice, std::string("run: stopping") +
                        (stop_signal ? std::string(" on ") + strsignal(stop_signal) : ""));
  pipeline.stop();
  truth_in.reset();
  int code = kExitOk;
  if (recorder) {
    recorder->stop();
    const RecordWriter::Stats st = recorder->stats();
    std::ostringstream s;
    s << "run: recorded " << st.bytes << " bytes in " << st.files << " files into "
      << recorder->dir() << ":";
    for (size_t c = 0; c < st.frames.size(); ++c)
      s << " " << config.rig.cameras[c].id << " " << st.frames[c] << " frames (" << st.dropped[c]
        << " left out)";
    s << ", " << st.messages << " outputs (" << st.messages_dropped << " left out)";
    log_line(st.failed ? kError : kNotice, s.str());
    if (st.failed) code = kExitRuntime;
  }
  if (csv && !csv->close()) {
    log_line(kError, "run: --poses-csv: writing " + csv->path() + " failed");
    code = kExitRuntime;
  }
  const HealthSnapshot h = pipeline.health();
  log_line(kNotice, "run: " + std::to_string(h.poses) + " poses (" + std::to_string(h.ok) +
                        " OK), final health " +
                        (lcm ? "published" : "not published (--no-publish)"));
  if (replay_source) {
    progress.update(replay_source->progress(), true);
    const std::vector<ReplayProblem> problems = replay_source->problems();
    if (!problems.empty()) {
      log_line(kError, "run: --replay " + args.get("replay") + ": skipped " +
                           problem_summary(problems) + "; everything else was replayed");
      return kExitUsage;
    }
  }
  return code;
}

}  // namespace planepose::app
