// planepose bench's recording figures.
//   replay_pairs_per_s: a recording of the rig (by default 1000 pairs: five real-time runs of 200
//   rendered instants each, recorded as `run --record` records: frames with the live decisions)
//   replayed from page cache through the whole pipeline as `run --replay --speed max` does.
//   Baseline: the same replay with tracking windows off (every frame detected in full), the cost
//   tracking saves. The footnote splits the time: reading + decoding + checksums alone (one
//   thread), detection, and the rest. record_write_mb_per_s: RecordWriter fed both cameras' frames
//   at the rig's rate for 2 s, the MB/s it wrote and the frames it had to leave out. Baseline: the
//   frames offered (MB/s).
#include "bench_replay.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "planepose/lcmio.hpp"
#include "planepose/record.hpp"
#include "planepose/simcam.hpp"
#include "planepose/trajectory.hpp"

namespace planepose::app {

namespace {

constexpr int kInstants = kReplayInstantsPerRun;

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

class CountSink final : public PoseSink {
 public:
  void on_pose(const PoseOutput& p) override {
    ++poses;
    ok += p.status == PoseStatus::kOk;
  }
  void on_health(const HealthSnapshot&) override {}
  int64_t poses = 0, ok = 0;
};

// Records `runs` real-time runs of the rendered instants into `dir`.
void make_recording(const Config& config, const std::string& dir, int runs) {
  RenderOptions ro = config.simulation.render_options();
  RenderSource source(config.rig, ro, Trajectory(TrajectoryKind::kPaper52), kInstants,
                      config.pipeline.frame_period_ns, 3);
  source.set_realtime(true);
  source.prerender();
  RecordWriter writer(dir, config.record, config.rig, config.lcm, effective_config_yaml(config),
                      nullptr);
  for (int s = 0; s < runs; ++s) {
    CountSink sink;
    Pipeline pipeline(config.rig, config.detector, config.solver, config.association,
                      config.pipeline, &sink);
    pipeline.set_recorder(&writer);
    pipeline.start(&source);
    while (!pipeline.drained()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    pipeline.stop();
  }
  writer.stop();
}

struct ReplayFigures {
  double pairs_per_s = 0, seconds = 0;
  int64_t poses = 0, ok = 0;
};

ReplayFigures replay_once(const Config& config, const std::string& dir, bool tracking) {
  PipelineOptions po = config.pipeline;
  po.tracking = tracking;
  ReplayOptions ro;
  ro.buffers = po.queue_capacity + 2;
  CountSink sink;
  ReplaySource source(dir, config.rig, config.lcm, ro, nullptr);
  Pipeline pipeline(config.rig, config.detector, config.solver, config.association, po, &sink);
  const auto t0 = std::chrono::steady_clock::now();
  pipeline.start(&source);
  while (!pipeline.drained()) std::this_thread::sleep_for(std::chrono::microseconds(200));
  ReplayFigures f;
  f.seconds = seconds_since(t0);
  pipeline.stop();
  f.poses = sink.poses;
  f.ok = sink.ok;
  f.pairs_per_s = static_cast<double>(sink.poses) / f.seconds;
  return f;
}

// Reading alone: every event of the recording decoded and checked, one thread.
double read_pairs_per_s(const std::string& dir, int64_t* frames) {
  RecordingReader reader(dir, recorded_channels(LcmOptions{}));
  const auto t0 = std::chrono::steady_clock::now();
  *frames = 0;
  for (RecordingReader::Item item; (item = reader.next()) != RecordingReader::Item::kEnd;)
    *frames += item == RecordingReader::Item::kFrame;
  return static_cast<double>(*frames) / 2 / seconds_since(t0);
}

struct WriteFigures {
  double written_mb_s = 0, offered_mb_s = 0;
  int64_t frames = 0, dropped = 0;
};

WriteFigures write_rate(const Config& config, const std::string& dir) {
  const Camera& cam = config.rig.cameras.front();
  std::vector<uint8_t> pixels(
      static_cast<size_t>(cam.model.width) * cam.model.height * bytes_per_pixel(cam.pixel_format),
      0);
  for (size_t i = 0; i < pixels.size(); ++i)
    pixels[i] = static_cast<uint8_t>(i * 2654435761u >> 24);
  RecordWriter writer(dir, config.record, config.rig, config.lcm, "", nullptr);
  const int64_t period = config.pipeline.frame_period_ns;
  const int n = static_cast<int>(2e9 / static_cast<double>(period));
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < n; ++k) {
    std::this_thread::sleep_until(t0 + std::chrono::nanoseconds(k * period));
    for (size_t c = 0; c < config.rig.cameras.size(); ++c) {
      ImageView v;
      v.data = pixels.data();
      v.width = cam.model.width;
      v.height = cam.model.height;
      v.stride = static_cast<std::ptrdiff_t>(cam.model.width) * bytes_per_pixel(cam.pixel_format);
      v.format = cam.pixel_format;
      FrameInfo info;
      info.camera = static_cast<int>(c);
      info.timestamp_ns = 1'000'000'000 + k * period;
      FrameHandle h(v, info, nullptr, nullptr, nullptr);
      writer.on_frame(h, -1);
      writer.on_paired(static_cast<int>(c), info.timestamp_ns, 3);
    }
  }
  writer.stop();  // what is queued goes to the disk too: part of the rate
  const double s = seconds_since(t0);
  const RecordWriter::Stats st = writer.stats();
  WriteFigures w;
  for (size_t c = 0; c < st.frames.size(); ++c) {
    w.frames += st.frames[c];
    w.dropped += st.dropped[c];
  }
  w.written_mb_s = static_cast<double>(st.bytes) / 1e6 / s;
  w.offered_mb_s = static_cast<double>(n) * static_cast<double>(config.rig.cameras.size()) *
                   static_cast<double>(pixels.size()) / 1e6 /
                   (static_cast<double>(n * period) * 1e-9);
  return w;
}

}  // namespace

const std::vector<std::string>& replay_figure_names() {
  static const std::vector<std::string> names = {"replay_pairs_per_s", "record_write_mb_per_s"};
  return names;
}

std::vector<BenchRow> run_replay_figures(const Config& config,
                                         const std::vector<std::string>& names,
                                         const std::string& dir, int replay_runs,
                                         std::string* note) {
  if (names.empty()) return {};
  namespace fs = std::filesystem;
  std::vector<BenchRow> rows;
  std::string text;
  const bool replay = std::find(names.begin(), names.end(), "replay_pairs_per_s") != names.end();
  const bool write = std::find(names.begin(), names.end(), "record_write_mb_per_s") != names.end();
  if (replay) {
    const std::string rec = dir + "/replay";
    fs::remove_all(rec);
    make_recording(config, rec, replay_runs);
    int64_t frames = 0;
    read_pairs_per_s(rec, &frames);  // into the page cache
    const double read_rate = read_pairs_per_s(rec, &frames);
    const ReplayFigures tracked = replay_once(config, rec, true);
    const ReplayFigures full = replay_once(config, rec, false);
    rows.push_back({"replay_pairs_per_s", "pairs/s", "replay_full_frame_detect",
                    tracked.pairs_per_s, full.pairs_per_s, true});
    char buf[768];
    std::snprintf(buf, sizeof buf,
                  "replay: %lld pairs (%lld frames) of %s at --speed max from page cache, %lld OK: "
                  "%.0f pairs/s (%.2f s); time split per pair: reading + decoding + checksums "
                  "%.3f ms (one thread, %.0f pairs/s alone), detection with tracking windows vs "
                  "full frames %.3f ms less per pair (full-frame replay %.0f pairs/s), the rest "
                  "(pairing, association, solve, outputs) overlapping on the other threads",
                  static_cast<long long>(tracked.poses), static_cast<long long>(frames),
                  config.source.c_str(), static_cast<long long>(tracked.ok), tracked.pairs_per_s,
                  tracked.seconds, 1e3 / read_rate, read_rate,
                  1e3 / full.pairs_per_s - 1e3 / tracked.pairs_per_s, full.pairs_per_s);
    text += buf;
    fs::remove_all(rec);
  }
  if (write) {
    const std::string rec = dir + "/write";
    fs::remove_all(rec);
    const WriteFigures w = write_rate(config, rec);
    rows.push_back({"record_write_mb_per_s", "MB/s", "frames_offered_mb_per_s", w.written_mb_s,
                    w.offered_mb_s, true});
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%srecord: %zu cameras at the rig's rate for 2 s into %s: %.0f MB/s written of "
                  "%.0f MB/s offered, %lld frames written, %lld left out (queue of %d frames per "
                  "camera full)",
                  text.empty() ? "" : "\n", config.rig.cameras.size(), dir.c_str(), w.written_mb_s,
                  w.offered_mb_s, static_cast<long long>(w.frames),
                  static_cast<long long>(w.dropped), config.record.queue_frames);
    text += buf;
    fs::remove_all(rec);
  }
  std::error_code ec;
  fs::remove(dir, ec);  // the folder itself, where it is empty now
  if (note) *note = text;
  return rows;
}

}  // namespace planepose::app
