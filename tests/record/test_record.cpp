// Recording and replay in process (issue 6): a real-time pipeline run on rendered frames of the
// default rig, recorded; its replay gives the same pose CSV rows (twice); damaged recordings
// (truncation at many offsets, bit flips, an unknown channel, a frame of the wrong size) replay
// everything intact with the damage named by file and byte offset; an image folder with a missing
// and an unreadable image; a spots-only log re-solved; SIGKILL while recording; the disk budget;
// the checksums: XXH3-64 in new recordings, the legacy hash of the older ones still read, damage
// found in both, an unknown checksum kind named.
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>
#include <xxhash.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>
#include <tuple>

#include "planepose/config.hpp"
#include "planepose/frame_v1_t.hpp"
#include "planepose/pose_t.hpp"
#include "planepose/record.hpp"
#include "planepose/simcam.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

namespace fs = std::filesystem;

// A fresh folder (a live run alone is ~160 MB; support/scratch.hpp removes them all at exit).
std::string temp_dir(const std::string& name) {
  const std::string d = testing::scratch_path(name);
  fs::remove_all(d);
  return d;
}

// The pose CSV rows of a run, in order.
class RowSink final : public PoseSink {
 public:
  void on_pose(const PoseOutput& p) override {
    std::lock_guard<std::mutex> lock(mutex);
    rows.push_back(format_pose_csv_row(pose_record(p)));
    poses.push_back(pose_record(p));
  }
  void on_health(const HealthSnapshot& h) override {
    std::lock_guard<std::mutex> lock(mutex);
    last_health = h;
  }
  // While the pipeline runs (its output thread appends); the fields once it has stopped.
  size_t count() {
    std::lock_guard<std::mutex> lock(mutex);
    return rows.size();
  }
  std::mutex mutex;
  std::vector<std::string> rows;
  std::vector<PoseRecord> poses;
  HealthSnapshot last_health;
};

class TeeSink final : public PoseSink {
 public:
  TeeSink(PoseSink* a, PoseSink* b) : a_(a), b_(b) {}
  void on_pose(const PoseOutput& p) override {
    a_->on_pose(p);
    b_->on_pose(p);
  }
  void on_health(const HealthSnapshot& h) override {
    a_->on_health(h);
    b_->on_health(h);
  }

 private:
  PoseSink *a_, *b_;
};

// Sanitized builds do not keep the rig's 100 Hz in real time on 2 cores (ASan's live run lost
// frames from instant 17 on in a clean-clone run; TSan's detection alone costs several periods):
// they run the same scenarios on a 20 Hz grid, as the live tests do.
#if PLANEPOSE_TSAN || PLANEPOSE_ASAN
constexpr int kRateHz = 20;
#else
constexpr int kRateHz = 100;
#endif
constexpr int64_t kPeriodNs = 1'000'000'000 / kRateHz;

// config/paper-rig.yaml at kRateHz.
Config rig_config() {
  const std::string path = PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml";
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from = "rate_hz: 100", to = "rate_hz: " + std::to_string(kRateHz);
  for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  Config cfg = parse_config(text, path);
  cfg.pipeline.health_period_s = 0.2;
  return cfg;
}

void wait_drained(const Pipeline& p, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!p.drained() && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

// Replays `path` through a fresh pipeline; the rows, and the problems the source found.
struct ReplayResult {
  std::vector<std::string> rows;
  std::vector<PoseRecord> poses;
  std::vector<ReplayProblem> problems;
  ReplaySource::Kind kind = ReplaySource::Kind::kRecording;
  int64_t frames = 0;
};
ReplayResult replay(const std::string& path, const Config& cfg, ReplayOptions ro = {}) {
  ReplayResult r;
  RowSink sink;
  ro.buffers = cfg.pipeline.queue_capacity + 2;
  ReplaySource source(path, cfg.rig, cfg.lcm, ro, nullptr);
  Pipeline pipeline(cfg.rig, cfg.detector, cfg.solver, cfg.association, cfg.pipeline, &sink);
  pipeline.start(&source);
  wait_drained(pipeline, 120);
  pipeline.stop();
  r.rows = sink.rows;
  r.poses = sink.poses;
  r.problems = source.problems();
  r.kind = source.kind();
  r.frames = source.progress().frames;
  return r;
}

// One real-time run of the pipeline on prerendered frames (tracking windows, the pairing's
// host-clock deadline), recorded: the "live" run of the RecordedRun tests, made once per
// process (~2 s in Release, ~25 s under TSan); ctest runs that suite in one process
// (ONE_PROCESS_SUITES in CMakeLists.txt), so that it is made once.
struct LiveRun {
  Config cfg = rig_config();
  std::string dir = temp_dir("live");
  std::vector<std::string> rows;
  std::vector<PoseRecord> poses;
  RecordWriter::Stats stats;
  std::string file;
  std::vector<uint8_t> bytes;               // the recording file
  std::string log;                          // the writer's log lines (why a recording stopped)
  std::vector<CameraHealth> source_health;  // what the source delivered and dropped
  int64_t origin_ns = 0;                    // instant 0's trigger
  int64_t output_drops = 0;                 // poses the output stage could not take

  LiveRun() {
    RenderOptions ro = cfg.simulation.render_options();
    ro.noise_bank_log2 = 20;
    RenderSource source(cfg.rig, ro, Trajectory(TrajectoryKind::kPaper52), 60,
                        cfg.pipeline.frame_period_ns, 11);
    source.set_realtime(true);
    source.prerender();
    RowSink rows_sink;
    std::mutex log_mutex;
    const rig_t description =
        rig_message(cfg.rig, cfg.lcm, "planepose test", effective_config_yaml(cfg));
    RecordWriter writer(
        dir, cfg.record, cfg.rig, cfg.lcm, effective_config_yaml(cfg),
        [&](int, const std::string& line) {
          std::lock_guard<std::mutex> lock(log_mutex);
          log += line + "\n";
        },
        "", &description);
    TeeSink tee(&rows_sink, &writer);
    Pipeline pipeline(cfg.rig, cfg.detector, cfg.solver, cfg.association, cfg.pipeline, &tee);
    pipeline.set_recorder(&writer);
    pipeline.start(&source);
    wait_drained(pipeline, 60);
    while (rows_sink.count() < 60 && !source.finished())
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    pipeline.stop();
    writer.stop();
    source.health(&source_health);
    origin_ns = source.origin_ns();
    for (const StageHealth& s : rows_sink.last_health.stages)
      if (s.name == "output") output_drops = s.drops;
    stats = writer.stats();
    rows = rows_sink.rows;
    poses = rows_sink.poses;
    file = recording_files(dir).at(0);
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
};

const LiveRun& live() {
  static const LiveRun run;
  return run;
}

// The frame events of a recording in memory: (offset, end) of each, in order.
struct Event {
  int64_t offset, end;
  std::string channel;
  int64_t timestamp_ns = 0;  // frames
};
std::vector<Event> events_of(const std::vector<uint8_t>& bytes) {
  std::vector<Event> out;
  EventLogReader r(bytes.data(), bytes.size(), "mem");
  LogEventView ev;
  std::vector<ReplayProblem> problems;
  while (r.next(&ev, &problems)) {
    Event e{ev.offset, r.position(), ev.channel};
    if (ev.channel == kFrameChannel) {
      frame_t f;
      if (f.decode(ev.data, 0, static_cast<int>(ev.size)) > 0) e.timestamp_ns = f.timestamp_ns;
    }
    out.push_back(e);
  }
  EXPECT_TRUE(problems.empty());
  return out;
}

// Frames read from a recording in memory (timestamp and camera), and the problems.
struct ReadResult {
  std::vector<std::pair<int, int64_t>> frames;
  std::vector<ReplayProblem> problems;
};
// The first `size` bytes of a recording in memory (read in place: no copy of ~160 MB per cut).
ReadResult read_frames(const uint8_t* bytes, size_t size, const LcmOptions& lcm) {
  ReadResult out;
  RecordingReader r(bytes, size, "rec.lcmlog", recorded_channels(lcm));
  for (RecordingReader::Item item; (item = r.next()) != RecordingReader::Item::kEnd;)
    if (item == RecordingReader::Item::kFrame)
      out.frames.push_back({r.frame().camera, r.frame().timestamp_ns});
  out.problems = r.problems();
  return out;
}

// The frames of a recording in memory, with their pairing: instant_cameras per (camera,
// timestamp).
std::map<std::pair<int, int64_t>, int32_t> recorded_pairing(const std::vector<uint8_t>& bytes) {
  std::map<std::pair<int, int64_t>, int32_t> out;
  RecordingReader r(bytes.data(), bytes.size(), "mem", {});
  for (RecordingReader::Item item; (item = r.next()) != RecordingReader::Item::kEnd;)
    if (item == RecordingReader::Item::kFrame)
      out[{r.frame().camera, r.frame().timestamp_ns}] = r.frame().instant_cameras;
  return out;
}

// Complete: every frame the pipeline took is in the recording with the pairing it got, and every
// pose it published. How many instants make a pose is the machine's business (a sanitized build
// on a loaded machine misses the real-time deadlines of some); that none goes missing unseen is
// the recording's: an instant has a pose exactly when one of its recorded frames was paired.
TEST(RecordedRun, TheLiveRunIsRecordedCompletely) {
  const LiveRun& run = live();
  ASSERT_FALSE(run.rows.empty());
  EXPECT_FALSE(run.stats.failed) << run.log;
  ASSERT_EQ(run.stats.frames.size(), run.source_health.size());
  for (size_t c = 0; c < run.stats.frames.size(); ++c) {
    EXPECT_EQ(run.stats.dropped[c], 0) << c;
    EXPECT_EQ(run.source_health[c].frames + run.source_health[c].queue_drops, 60) << c;
    EXPECT_EQ(run.stats.frames[c], run.source_health[c].frames) << c;
  }
  EXPECT_EQ(run.stats.messages_dropped, 0);
  // The format and the configuration first, then frames and outputs; each file readable on its
  // own.
  const std::vector<Event> ev = events_of(run.bytes);
  ASSERT_GE(ev.size(), 2u);
  EXPECT_EQ(ev[0].channel, kRecordFormatChannel);
  EXPECT_EQ(ev[1].channel, kRecordConfigChannel);
  int64_t poses = 0, health = 0, rigs = 0;
  for (const Event& e : ev) {
    poses += e.channel == run.cfg.lcm.pose_channel;
    health += e.channel == run.cfg.lcm.health_channel;
    rigs += e.channel == run.cfg.lcm.rig_channel;
  }
  EXPECT_EQ(poses, static_cast<int64_t>(run.rows.size()));
  // The rig at the start (before any output), then before every health event.
  EXPECT_EQ(rigs, health + 1);
  for (const Event& e : ev) {
    if (e.channel == run.cfg.lcm.pose_channel) ADD_FAILURE() << "a pose before the first rig";
    if (e.channel == run.cfg.lcm.rig_channel) break;
  }
  const auto pairing = recorded_pairing(run.bytes);
  int64_t recorded = 0;
  std::set<int64_t> paired;  // instants (trigger) with a paired frame
  for (const auto& [key, cameras] : pairing) {
    recorded += 1;
    EXPECT_NE(cameras, frame_t::UNDECIDED) << "camera " << key.first << " at " << key.second;
    if (cameras > 0) paired.insert(key.second);
  }
  EXPECT_EQ(recorded, run.stats.frames[0] + run.stats.frames[1]);
  std::set<int64_t> posed;
  const int64_t half_exposure = std::llround(run.cfg.rig.cameras[0].exposure_us * 1e3) / 2;
  for (const PoseRecord& p : run.poses) posed.insert(p.timestamp_ns - half_exposure);
  // Each paired instant is a pose, or one the output stage counted as dropped.
  for (const int64_t t : posed) EXPECT_EQ(paired.count(t), 1u) << t;
  EXPECT_EQ(static_cast<int64_t>(paired.size() - posed.size()), run.output_drops);
  for (const int64_t t : posed) EXPECT_EQ((t - run.origin_ns) % kPeriodNs, 0) << t;
  EXPECT_EQ(ReplaySource::recorded_config(run.dir), effective_config_yaml(run.cfg));
}

TEST(RecordedRun, ReplayGivesTheLivePosesTwiceOver) {
  const LiveRun& run = live();
  const ReplayResult a = replay(run.dir, run.cfg);
  const ReplayResult b = replay(run.dir, run.cfg);
  EXPECT_TRUE(a.problems.empty());
  ASSERT_EQ(a.rows.size(), run.rows.size());
  for (size_t i = 0; i < a.rows.size(); ++i) EXPECT_EQ(a.rows[i], run.rows[i]) << "pose " << i;
  EXPECT_EQ(a.rows, b.rows);
  // And at a paced speed (pacing changes the timing, never the poses).
  ReplayOptions paced;
  paced.speed = 4;
  EXPECT_EQ(replay(run.dir, run.cfg, paced).rows, run.rows);
}

TEST(RecordedRun, FromAndToCutTheReplay) {
  const LiveRun& run = live();
  ReplayOptions ro;
  ro.from = ReplayBound::parse("0.1", "--from");
  ro.to = ReplayBound::parse("0.3s", "--to");
  const ReplayResult r = replay(run.dir, run.cfg, ro);
  // A cut replay decides its pairing anew: a pose at every recorded instant from 0.1 s to 0.3 s
  // after the first frame, both included (all of the grid's unless the live run's source had to
  // drop both cameras' frames of one).
  const auto pairing = recorded_pairing(run.bytes);
  ASSERT_FALSE(pairing.empty());
  int64_t first = INT64_MAX;
  for (const auto& [key, cameras] : pairing) first = std::min(first, key.second);
  std::set<int64_t> expected;
  for (const auto& [key, cameras] : pairing)
    if (key.second >= first + 100'000'000 && key.second <= first + 300'000'000)
      expected.insert(key.second);
  EXPECT_GE(expected.size(), 1u);
  EXPECT_EQ(r.rows.size(), expected.size());
  EXPECT_THROW(ReplayBound::parse("soon", "--from"), RecordError);
  EXPECT_FALSE(ReplayBound::parse("1765000000123456789", "--from").relative);
}

TEST(RecordedRun, TruncationAtManyOffsetsKeepsEveryWholeFrame) {
  const LiveRun& run = live();
  const std::vector<Event> ev = events_of(run.bytes);
  std::mt19937_64 rng(5);
  std::vector<int64_t> cuts;
  for (int i = 0; i < 40; ++i) cuts.push_back(static_cast<int64_t>(rng() % run.bytes.size()));
  for (size_t i = 1; i < ev.size(); i += ev.size() / 8) {
    cuts.push_back(ev[i].offset);       // at an event boundary: nothing lost
    cuts.push_back(ev[i].offset + 3);   // inside the sync word
    cuts.push_back(ev[i].offset + 27);  // inside the header
  }
  for (const int64_t cut : cuts) {
    const ReadResult r = read_frames(run.bytes.data(), static_cast<size_t>(cut), run.cfg.lcm);
    size_t whole = 0;
    bool boundary = cut == 0;
    for (const Event& e : ev) {
      whole += e.channel == kFrameChannel && e.end <= cut;
      boundary = boundary || e.end == cut;
    }
    EXPECT_EQ(r.frames.size(), whole) << "cut at " << cut;
    if (boundary) {
      EXPECT_TRUE(r.problems.empty()) << "cut at " << cut;
    } else {
      ASSERT_EQ(r.problems.size(), 1u) << "cut at " << cut;
      EXPECT_EQ(r.problems[0].kind, ReplayProblem::Kind::kTruncated) << r.problems[0].message();
      EXPECT_NE(r.problems[0].message().find("rec.lcmlog: byte "), std::string::npos);
    }
  }
}

// Bit flips, one at a time, half in frame events and half in their headers: each loses only the
// frame it hits, named by its offset; the frames read are the recorded ones.
void expect_bit_flips_lose_only_their_event(const std::vector<uint8_t>& recording,
                                            const LcmOptions& lcm, uint64_t seed) {
  // The recording up to the end of its 16th frame event (configuration, outputs and frames
  // alike): each flip reads it all again, and what a flip may cost does not depend on how many
  // events come after it.
  const std::vector<Event> all = events_of(recording);
  size_t cut = recording.size(), seen = 0;
  for (const Event& e : all)
    if (e.channel == kFrameChannel && ++seen == 16) {
      cut = static_cast<size_t>(e.end);
      break;
    }
  const std::vector<uint8_t> bytes(recording.begin(),
                                   recording.begin() + static_cast<std::ptrdiff_t>(cut));
  const std::vector<Event> ev = events_of(bytes);
  size_t frames = 0;
  for (const Event& e : ev) frames += e.channel == kFrameChannel;
  std::mt19937_64 rng(seed);
  std::vector<uint8_t> damaged = bytes;  // one bit flipped at a time, then flipped back
  for (int i = 0; i < 30; ++i) {
    const Event* hit = nullptr;
    while (!hit || hit->channel != kFrameChannel) hit = &ev[rng() % ev.size()];
    const int64_t at =
        i % 2 ? hit->offset + static_cast<int64_t>(rng() % 28)
              : hit->offset + 28 + static_cast<int64_t>(rng() % (hit->end - hit->offset - 28));
    const uint8_t bit = static_cast<uint8_t>(1u << (rng() % 8));
    damaged[static_cast<size_t>(at)] ^= bit;
    const ReadResult r = read_frames(damaged.data(), damaged.size(), lcm);
    damaged[static_cast<size_t>(at)] ^= bit;
    // The event number and the timestamp of the header (bytes 4..19) are not checked: the frame
    // carries its own times; everything else of the event is.
    const int64_t in_header = at - hit->offset;
    const bool harmless = in_header >= 4 && in_header < 20;
    EXPECT_EQ(r.frames.size(), harmless ? frames : frames - 1) << "flip at " << at;
    bool named = harmless;
    for (const ReplayProblem& p : r.problems) named = named || p.offset == hit->offset;
    EXPECT_TRUE(named) << "flip at " << at << ": "
                       << (r.problems.empty() ? "no problem" : r.problems[0].message());
    // The frames that are read are the recorded ones, none invented.
    for (const auto& f : r.frames) {
      bool known = false;
      for (const Event& e : ev)
        known = known || (e.channel == kFrameChannel && e.timestamp_ns == f.second);
      EXPECT_TRUE(known);
    }
  }
}

TEST(RecordedRun, BitFlipsLoseOnlyTheEventTheyHit) {
  const LiveRun& run = live();
  expect_bit_flips_lose_only_their_event(run.bytes, run.cfg.lcm, 6);
}

// The checksum field: the last 8 bytes of a recording's own message, big-endian.
uint64_t checksum_of(const uint8_t* data, size_t size) {
  uint64_t v = 0;
  for (size_t k = size - 8; k < size; ++k) v = v << 8 | data[k];
  return v;
}
void put_checksum(std::vector<uint8_t>* buf, uint64_t h) {
  for (int k = 0; k < 8; ++k) (*buf)[buf->size() - 1 - k] = static_cast<uint8_t>(h >> (8 * k));
}
// The events that carry a checksum of the file's kind.
bool checked_channel(const std::string& channel) {
  return channel == kFrameChannel || channel == kRecordConfigChannel ||
         channel == kRecordGapChannel;
}

void copy_event(const LogEventView& ev, lcm::LogFile* out) {
  lcm::LogEvent e;
  e.timestamp = ev.timestamp_us;
  e.channel = ev.channel;
  e.datalen = static_cast<int32_t>(ev.size);
  e.data = const_cast<uint8_t*>(ev.data);
  out->writeEvent(&e);
}

// A copy of the live recording with an event of an unknown channel and a frame of the wrong
// size inserted after event `after`.
std::string damaged_copy(const LiveRun& run, size_t after) {
  const std::string dir = temp_dir("inserted");
  fs::create_directories(dir);
  const std::string out_path = dir + "/rec-000000.lcmlog";
  lcm::LogFile out(out_path, "w");
  EventLogReader in(run.file);
  LogEventView ev;
  std::vector<ReplayProblem> problems;
  for (size_t i = 0; in.next(&ev, &problems); ++i) {
    copy_event(ev, &out);
    if (i != after) continue;
    std::vector<uint8_t> junk(100, 0x5a);
    lcm::LogEvent u;
    u.timestamp = ev.timestamp_us;
    u.channel = "SOMEONE_ELSES_CHANNEL";
    u.datalen = static_cast<int32_t>(junk.size());
    u.data = junk.data();
    out.writeEvent(&u);
    frame_t f{};
    f.camera_id = run.cfg.rig.cameras[0].id;
    f.width = 64;
    f.height = 32;
    f.stride = 64;
    f.data_size = 64 * 32;
    f.data.assign(64 * 32, 7);
    f.instant_cameras = frame_t::UNDECIDED;
    std::vector<uint8_t> buf(static_cast<size_t>(f.getEncodedSize()));
    f.encode(buf.data(), 0, static_cast<int>(buf.size()));
    put_checksum(&buf, record_checksum(ChecksumKind::kXxh3, buf.data(), buf.size() - 8));
    lcm::LogEvent w;
    w.timestamp = ev.timestamp_us;
    w.channel = kFrameChannel;
    w.datalen = static_cast<int32_t>(buf.size());
    w.data = buf.data();
    out.writeEvent(&w);
  }
  return dir;
}

TEST(RecordedRun, UnknownChannelAndWrongSizeFrameAreSkippedAndNamed) {
  const LiveRun& run = live();
  const std::string dir = damaged_copy(run, 40);
  const ReplayResult r = replay(dir, run.cfg);
  ASSERT_EQ(r.problems.size(), 2u);
  EXPECT_EQ(r.problems[0].kind, ReplayProblem::Kind::kUnknownChannel) << r.problems[0].message();
  EXPECT_NE(r.problems[0].message().find("SOMEONE_ELSES_CHANNEL"), std::string::npos);
  EXPECT_EQ(r.problems[1].kind, ReplayProblem::Kind::kBadFrame) << r.problems[1].message();
  EXPECT_NE(r.problems[1].message().find("64 x 32"), std::string::npos) << r.problems[1].message();
  EXPECT_NE(r.problems[1].message().find("rec-000000.lcmlog: byte "), std::string::npos);
  // Everything intact before and after replays as recorded.
  EXPECT_EQ(r.rows, run.rows);
  EXPECT_NE(problem_summary(r.problems).find("1 unknown channel"), std::string::npos);
}

// A copy of FILE in a folder NAME: each event through `edit`, which may change its data; false
// leaves it out.
std::string rewritten_copy(
    const std::string& file, const std::string& name,
    const std::function<bool(const std::string& channel, std::vector<uint8_t>* data)>& edit) {
  const std::string dir = temp_dir(name);
  fs::create_directories(dir);
  lcm::LogFile out(dir + "/rec-000000.lcmlog", "w");
  EventLogReader in(file);
  LogEventView ev;
  std::vector<ReplayProblem> problems;
  std::vector<uint8_t> data;
  while (in.next(&ev, &problems)) {
    data.assign(ev.data, ev.data + ev.size);
    if (!edit(ev.channel, &data)) continue;
    lcm::LogEvent e;
    e.timestamp = ev.timestamp_us;
    e.channel = ev.channel;
    e.datalen = static_cast<int32_t>(data.size());
    e.data = data.data();
    out.writeEvent(&e);
  }
  EXPECT_TRUE(problems.empty());
  return dir;
}

// The live recording as planepose wrote it before XXH3-64: no format event, every checksum the
// legacy hash (fuzz/corpus/recording/seed.lcmlog is such a file, written by that planepose).
struct LegacyRun {
  std::string dir;
  std::vector<uint8_t> bytes;
};
const LegacyRun& legacy() {
  static const LegacyRun run = [] {
    LegacyRun r;
    r.dir = rewritten_copy(live().file, "legacy", [](const std::string& channel, auto* data) {
      if (channel == kRecordFormatChannel) return false;
      if (checked_channel(channel))
        put_checksum(data, legacy_record_checksum(data->data(), data->size() - 8));
      return true;
    });
    std::ifstream in(recording_files(r.dir).at(0), std::ios::binary);
    r.bytes.assign(std::istreambuf_iterator<char>(in), {});
    return r;
  }();
  return run;
}

// Every checked event of a new recording (and its format event) ends in the XXH3-64 of the bytes
// before, computed here with xxHash itself, as a reader in another language would.
TEST(RecordedRun, NewRecordingsAreCheckedWithXxh3) {
  const LiveRun& run = live();
  EventLogReader log(run.bytes.data(), run.bytes.size(), "mem");
  LogEventView ev;
  std::vector<ReplayProblem> problems;
  int64_t checked = 0, formats = 0;
  while (log.next(&ev, &problems)) {
    if (ev.channel == kRecordFormatChannel) {
      record_format_t f;
      ASSERT_EQ(f.decode(ev.data, 0, static_cast<int>(ev.size)), static_cast<int>(ev.size));
      EXPECT_EQ(f.checksum_kind, record_format_t::CHECKSUM_XXH3_64);
      ++formats;
    } else if (!checked_channel(ev.channel)) {
      continue;
    }
    ASSERT_GE(ev.size, 16u);
    EXPECT_EQ(XXH3_64bits(ev.data, ev.size - 8), checksum_of(ev.data, ev.size))
        << ev.channel << " at byte " << ev.offset;
    ++checked;
  }
  EXPECT_TRUE(problems.empty());
  EXPECT_EQ(formats, 1);
  EXPECT_GE(checked, 2 + run.stats.frames[0] + run.stats.frames[1]);
  RecordingReader reader(run.file, {});
  ASSERT_EQ(reader.next(), RecordingReader::Item::kConfig);
  EXPECT_EQ(reader.checksum_kind(), ChecksumKind::kXxh3);
}

TEST(RecordedRun, LegacyRecordingsStillRead) {
  const LiveRun& run = live();
  const LegacyRun& old = legacy();
  const ReadResult r = read_frames(old.bytes.data(), old.bytes.size(), run.cfg.lcm);
  for (const ReplayProblem& p : r.problems) ADD_FAILURE() << p.message();
  EXPECT_EQ(r.frames, read_frames(run.bytes.data(), run.bytes.size(), run.cfg.lcm).frames);
  RecordingReader reader(old.dir, {});
  ASSERT_EQ(reader.next(), RecordingReader::Item::kConfig);
  EXPECT_EQ(reader.checksum_kind(), ChecksumKind::kLegacy);
  EXPECT_EQ(ReplaySource::recorded_config(old.dir), effective_config_yaml(run.cfg));
  const ReplayResult replayed = replay(old.dir, run.cfg);
  EXPECT_TRUE(replayed.problems.empty());
  EXPECT_EQ(replayed.rows, run.rows);
}

TEST(RecordedRun, BitFlipsInALegacyRecordingLoseOnlyTheEventTheyHit) {
  expect_bit_flips_lose_only_their_event(legacy().bytes, live().cfg.lcm, 7);
}

// Frames carry their time's quality (a rendered run: simulated, exact); a recording made before
// they did (frame_t without time_source and time_sigma_us, the layout frame_v1_t keeps) still
// reads, its frames' time unknown, and replays to the same poses.
TEST(RecordedRun, FramesCarryTheirTimesQualityAndOlderFramesWithoutItStillRead) {
  const LiveRun& run = live();
  {
    RecordingReader reader(run.bytes.data(), run.bytes.size(), "mem", {});
    int frames = 0;
    for (RecordingReader::Item item; (item = reader.next()) != RecordingReader::Item::kEnd;)
      if (item == RecordingReader::Item::kFrame) {
        EXPECT_EQ(reader.frame().time_source, pose_t::TIME_SIMULATED);
        EXPECT_EQ(reader.frame().time_sigma_us, 0.0f);
        ++frames;
      }
    EXPECT_GT(frames, 0);
  }
  const std::string dir = rewritten_copy(
      run.file, "frame-v1", [](const std::string& channel, std::vector<uint8_t>* data) {
        if (channel != kFrameChannel) return true;
        frame_t f;
        EXPECT_EQ(f.decode(data->data(), 0, static_cast<int>(data->size())),
                  static_cast<int>(data->size()));
        frame_v1_t old;
        old.utime = f.utime;
        old.camera = f.camera;
        old.camera_id = f.camera_id;
        old.timestamp_ns = f.timestamp_ns;
        old.exposure_ns = f.exposure_ns;
        old.host_complete_ns = f.host_complete_ns;
        old.frame_id = f.frame_id;
        old.buffer_status = f.buffer_status;
        old.pixel_format = f.pixel_format;
        old.width = f.width;
        old.height = f.height;
        old.stride = f.stride;
        old.windows_instant_ns = f.windows_instant_ns;
        old.instant_cameras = f.instant_cameras;
        old.data_size = f.data_size;
        old.data = f.data;
        data->resize(static_cast<size_t>(old.getEncodedSize()));
        old.encode(data->data(), 0, static_cast<int>(data->size()));
        put_checksum(data, XXH3_64bits(data->data(), data->size() - 8));
        return true;
      });
  RecordingReader reader(dir, recorded_channels(run.cfg.lcm));
  int frames = 0;
  for (RecordingReader::Item item; (item = reader.next()) != RecordingReader::Item::kEnd;)
    if (item == RecordingReader::Item::kFrame) {
      EXPECT_EQ(reader.frame().time_source, pose_t::TIME_UNKNOWN);
      EXPECT_GT(reader.frame().data_size, 0);
      ++frames;
    }
  for (const ReplayProblem& p : reader.problems()) ADD_FAILURE() << p.message();
  EXPECT_EQ(frames, static_cast<int>(run.stats.frames[0] + run.stats.frames[1]));
  const ReplayResult replayed = replay(dir, run.cfg);
  EXPECT_TRUE(replayed.problems.empty());
  EXPECT_EQ(replayed.rows, run.rows);
}

// A damaged format event costs only itself: the file's events are then taken in either kind.
TEST(RecordedRun, DamagedFormatEventLosesOnlyItself) {
  const LiveRun& run = live();
  const std::vector<Event> ev = events_of(run.bytes);
  ASSERT_EQ(ev.at(0).channel, kRecordFormatChannel);
  std::vector<uint8_t> damaged = run.bytes;
  damaged[static_cast<size_t>(ev[0].end) - 9] ^= 0x10;  // checksum_kind: 1 -> 17
  const ReadResult r = read_frames(damaged.data(), damaged.size(), run.cfg.lcm);
  EXPECT_EQ(r.frames, read_frames(run.bytes.data(), run.bytes.size(), run.cfg.lcm).frames);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].kind, ReplayProblem::Kind::kCorrupted) << r.problems[0].message();
  EXPECT_EQ(r.problems[0].offset, 0) << r.problems[0].message();
}

// A sound format event of a kind this planepose does not know: one problem naming the file and
// the byte offset, and the file's events are not taken (they cannot be checked).
TEST(RecordedRun, UnknownChecksumKindIsNamedWithFileAndOffset) {
  const LiveRun& run = live();
  int events = 0;
  const std::string dir =
      rewritten_copy(run.file, "unknown-kind", [&](const std::string& channel, auto* data) {
        if (++events > 12) return false;  // the format, the configuration and a few frames
        if (channel != kRecordFormatChannel) return true;
        record_format_t f;
        const int n = static_cast<int>(data->size());
        EXPECT_EQ(f.decode(data->data(), 0, n), n);
        f.checksum_kind = 7;
        EXPECT_EQ(f.encode(data->data(), 0, n), n);
        put_checksum(data, XXH3_64bits(data->data(), data->size() - 8));
        return true;
      });
  const std::string file = recording_files(dir).at(0);
  RecordingReader r(file, recorded_channels(run.cfg.lcm));
  int items = 0;
  while (r.next() != RecordingReader::Item::kEnd) ++items;
  EXPECT_EQ(items, 0);
  ASSERT_EQ(r.problems().size(), 1u);
  const ReplayProblem& p = r.problems()[0];
  EXPECT_EQ(p.kind, ReplayProblem::Kind::kUnsupported) << p.message();
  EXPECT_EQ(p.message().find(file + ": byte 0: "), 0u) << p.message();
  EXPECT_NE(p.message().find("checksum kind 7"), std::string::npos) << p.message();
  EXPECT_EQ(problem_summary(r.problems()), "1 unsupported file");
}

TEST(RecordedRun, ImageFolderWithMissingAndUnreadableImages) {
  const LiveRun& run = live();
  const std::string dir = temp_dir("folder");
  {
    ImageFolderWriter w(dir, false);
    RecordingReader r(run.file, {});
    int n = 0;
    for (RecordingReader::Item item; n < 20 && (item = r.next()) != RecordingReader::Item::kEnd;) {
      if (item != RecordingReader::Item::kFrame) continue;
      frame_t& f = r.frame();
      ImageView v;
      v.data = f.data.data();
      v.width = f.width;
      v.height = f.height;
      v.stride = f.stride;
      w.add_frame(n, f.camera_id, f.timestamp_ns, "f" + std::to_string(n) + ".png", v);
      ++n;
    }
    w.close();
  }
  fs::remove(dir + "/f3.png");
  std::ofstream(dir + "/f7.png") << "not a png";
  const ReplayResult r = replay(dir, run.cfg);
  EXPECT_EQ(r.kind, ReplaySource::Kind::kImageFolder);
  ASSERT_EQ(r.problems.size(), 2u);
  for (const ReplayProblem& p : r.problems) {
    EXPECT_EQ(p.kind, ReplayProblem::Kind::kMissingFile);
    EXPECT_NE(p.message().find("frames.csv:"), std::string::npos) << p.message();
  }
  EXPECT_EQ(r.problems[0].line, 5);  // header, then rows of f0 ...
  EXPECT_EQ(r.problems[1].line, 9);
  EXPECT_EQ(r.frames, 18);
  EXPECT_GE(r.rows.size(), 9u);
}

// Camera 2 missing for most of the run (as when it was missing from a live run's instants):
// camera 1's queue fills while the replay holds its next frame, and camera 2 has nothing
// queued. The replay must solve those instants without camera 2, not wait for it forever.
TEST(RecordedRun, ImageFolderWithACameraMissingLongerThanAQueueReplaysToTheEnd) {
  const LiveRun& run = live();
  const std::string dir = temp_dir("gap");
  std::set<int64_t> instants;
  int64_t cam2_first = INT64_MAX, cam2_last = INT64_MIN;
  std::vector<std::tuple<std::string, int64_t, frame_t>> frames;
  {
    RecordingReader r(run.file, {});
    for (RecordingReader::Item item; (item = r.next()) != RecordingReader::Item::kEnd;)
      if (item == RecordingReader::Item::kFrame) {
        frames.emplace_back(r.frame().camera_id, r.frame().timestamp_ns, r.frame());
        if (r.frame().camera_id == run.cfg.rig.cameras[1].id) {
          cam2_first = std::min(cam2_first, r.frame().timestamp_ns);
          cam2_last = std::max(cam2_last, r.frame().timestamp_ns);
        }
      }
  }
  ASSERT_GT(frames.size(), 2u * static_cast<size_t>(run.cfg.pipeline.queue_capacity) + 4);
  {
    ImageFolderWriter w(dir, false);
    int n = 0;
    for (auto& [camera, t, f] : frames) {
      if (camera == run.cfg.rig.cameras[1].id && t != cam2_first && t != cam2_last) continue;
      instants.insert(t);
      ImageView v;
      v.data = f.data.data();
      v.width = f.width;
      v.height = f.height;
      v.stride = f.stride;
      w.add_frame(n, camera, t, "f" + std::to_string(n) + ".png", v);
      ++n;
    }
    w.close();
  }
  const ReplayResult r = replay(dir, run.cfg);
  EXPECT_TRUE(r.problems.empty());
  // One pose per instant: OK where both cameras have a frame, without camera 2 elsewhere.
  ASSERT_EQ(r.poses.size(), instants.size());
  size_t ok = 0;
  for (const PoseRecord& p : r.poses) ok += p.status == PoseStatus::kOk;
  EXPECT_LE(ok, 2u);
}

TEST(RecordedRun, SpotsOnlyLogIsResolvedToTheLivePoses) {
  const LiveRun& run = live();
  const std::string dir = temp_dir("spots");
  fs::create_directories(dir);
  {
    lcm::LogFile out(dir + "/spots.lcmlog", "w");
    EventLogReader in(run.file);
    LogEventView ev;
    while (in.next(&ev, nullptr)) {
      if (ev.channel == run.cfg.lcm.spots_channel) copy_event(ev, &out);
    }
  }
  const ReplayResult r = replay(dir, run.cfg);
  EXPECT_EQ(r.kind, ReplaySource::Kind::kSpots);
  EXPECT_TRUE(r.problems.empty());
  ASSERT_EQ(r.poses.size(), run.poses.size());
  double worst_mm = 0, worst_deg = 0;
  for (size_t i = 0; i < r.poses.size(); ++i) {
    const PoseRecord &a = r.poses[i], &b = run.poses[i];
    EXPECT_EQ(a.seq, b.seq);
    EXPECT_EQ(a.timestamp_ns, b.timestamp_ns);
    EXPECT_EQ(a.status, b.status) << "seq " << a.seq;
    EXPECT_EQ(a.spots_used, b.spots_used) << "seq " << a.seq;
    if (b.status == PoseStatus::kInvalid) continue;
    worst_mm = std::max(worst_mm,
                        (a.ground_from_body.translation - b.ground_from_body.translation).norm());
    worst_deg = std::max(
        worst_deg,
        rad_to_deg(
            log_so3(a.ground_from_body.rotation.transpose() * b.ground_from_body.rotation).norm()));
  }
  std::printf(
      "[record] spots-only re-solve: largest difference to the live poses %.3g mm, %.3g deg\n",
      worst_mm, worst_deg);
  // spots_t keeps the centroids as doubles and their sigmas as floats: the poses agree to far
  // below the measurement's own noise (~0.1 mm, 0.003 deg).
  EXPECT_LE(worst_mm, 1e-4);
  EXPECT_LE(worst_deg, 1e-6);
}

// A frame lent by this test (the writer copies it).
FrameHandle test_frame(std::vector<uint8_t>& pixels, const Camera& cam, int c, int64_t t) {
  ImageView v;
  v.data = pixels.data();
  v.width = cam.model.width;
  v.height = cam.model.height;
  v.stride = cam.model.width;
  FrameInfo info;
  info.camera = c;
  info.timestamp_ns = t;
  info.host_complete_ns = t;
  return FrameHandle(v, info, nullptr, nullptr, nullptr);
}

// Feeds `n` frames of camera 0, each paired alone, `pause` apart (the writer's thread at work
// between them), stops the writer and returns its health.
RecordingHealth feed_and_stop(RecordWriter& w, std::vector<uint8_t>& pixels, const Camera& cam,
                              int n, std::chrono::milliseconds pause) {
  for (int k = 0; k < n; ++k) {
    w.on_frame(test_frame(pixels, cam, 0, 1'000'000'000 + k * 10'000'000), -1);
    w.on_paired(0, 1'000'000'000 + k * 10'000'000, 1);
    std::this_thread::sleep_for(pause);
  }
  w.stop();
  RecordingHealth h;
  w.health(&h);
  return h;
}

TEST(Record, SigkillWhileRecordingLeavesEverythingUpToTheLastFlush) {
  const Config cfg = rig_config();
  const std::string dir = temp_dir("killed");
  fs::create_directories(dir);
  const pid_t child = fork();
  if (child == 0) {
    // Two cameras at kRateHz, each frame decided at once, until killed.
    RecordWriter w(dir, cfg.record, cfg.rig, cfg.lcm, effective_config_yaml(cfg), nullptr);
    std::vector<uint8_t> pixels(
        static_cast<size_t>(cfg.rig.cameras[0].model.width) * cfg.rig.cameras[0].model.height, 9);
    const auto t0 = std::chrono::steady_clock::now();
    for (int64_t k = 0;; ++k) {
      std::this_thread::sleep_until(t0 + std::chrono::nanoseconds(kPeriodNs * k));
      for (int c = 0; c < 2; ++c) {
        w.on_frame(test_frame(pixels, cfg.rig.cameras[c], c, 1'000'000'000 + k * kPeriodNs), -1);
        w.on_paired(c, 1'000'000'000 + k * kPeriodNs, 3);
      }
    }
  }
  // Killed while it writes, once its file holds the first second (2 x kRateHz frames): what
  // the writer had flushed is on disk whatever the machine's speed. A frame's event is its
  // pixels plus a header of well under a kilobyte, and the configuration event a few; one frame's
  // pixels more than the second's cover both, so the file then holds 2 x kRateHz whole frames.
  const int64_t second_bytes = (2 * kRateHz + 1) *
                               static_cast<int64_t>(cfg.rig.cameras[0].model.width) *
                               cfg.rig.cameras[0].model.height;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {
    const std::vector<std::string> now = recording_files(dir);
    std::error_code ec;
    if (!now.empty() && static_cast<int64_t>(fs::file_size(now[0], ec)) >= second_bytes && !ec)
      break;
    if (std::chrono::steady_clock::now() > deadline) break;  // the checks below say what is missing
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  const std::vector<std::string> files = recording_files(dir);
  ASSERT_EQ(files.size(), 1u);
  std::ifstream in(files[0], std::ios::binary);
  const std::vector<uint8_t> bytes(std::istreambuf_iterator<char>(in), {});
  const ReadResult r = read_frames(bytes.data(), bytes.size(), cfg.lcm);
  // The first second at least is there, in whole frames.
  std::printf("[record] SIGKILL: %zu whole frames on disk, %zu problems\n", r.frames.size(),
              r.problems.size());
  EXPECT_GE(r.frames.size(), static_cast<size_t>(2 * kRateHz));
  ASSERT_LE(r.problems.size(), 1u);
  if (!r.problems.empty()) {
    EXPECT_EQ(r.problems[0].kind, ReplayProblem::Kind::kTruncated);
  }
  // In order and without holes: frame k of each camera.
  for (size_t i = 0; i < r.frames.size(); ++i)
    EXPECT_EQ(r.frames[i].second, 1'000'000'000 + static_cast<int64_t>(i / 2) * kPeriodNs);
}

TEST(Record, DiskBudgetAndFreeSpaceReserveEndTheRecordingNotTheCaller) {
  Config cfg = rig_config();
  std::vector<uint8_t> pixels(
      static_cast<size_t>(cfg.rig.cameras[0].model.width) * cfg.rig.cameras[0].model.height, 3);
  const int64_t frame_bytes = static_cast<int64_t>(pixels.size());
  {
    cfg.record.max_bytes = 10 * frame_bytes;
    const std::string dir = temp_dir("budget");
    RecordWriter w(dir, cfg.record, cfg.rig, cfg.lcm, effective_config_yaml(cfg), nullptr);
    const RecordingHealth h =
        feed_and_stop(w, pixels, cfg.rig.cameras[0], 40, std::chrono::milliseconds(2));
    EXPECT_TRUE(h.failed);
    EXPECT_FALSE(h.active);
    EXPECT_NE(h.message.find("record.max_bytes"), std::string::npos) << h.message;
    const RecordWriter::Stats s = w.stats();
    EXPECT_LE(s.bytes, cfg.record.max_bytes);
    EXPECT_EQ(s.frames[0], 9);  // the config event takes the room of the tenth
    // What was written replays without a problem.
    std::ifstream in(recording_files(dir)[0], std::ios::binary);
    const std::vector<uint8_t> bytes(std::istreambuf_iterator<char>(in), {});
    const ReadResult r = read_frames(bytes.data(), bytes.size(), cfg.lcm);
    EXPECT_EQ(static_cast<int64_t>(r.frames.size()), s.frames[0]);
    EXPECT_TRUE(r.problems.empty());
  }
  {
    cfg.record.max_bytes = 0;
    cfg.record.min_free_bytes = int64_t{1} << 60;  // more than any disk here has
    RecordWriter w(temp_dir("reserve"), cfg.record, cfg.rig, cfg.lcm, "", nullptr);
    const RecordingHealth h =
        feed_and_stop(w, pixels, cfg.rig.cameras[0], 1, std::chrono::milliseconds(0));
    EXPECT_TRUE(h.failed);
    EXPECT_NE(h.message.find("record.min_free_bytes"), std::string::npos) << h.message;
  }
}

// A really full disk: an 8 MiB tmpfs in a private mount namespace (unprivileged through a user
// namespace, as `unshare -rm` does; skipped where the machine refuses one).
TEST(Record, FullDiskEndsTheRecordingWithTheReason) {
  Config cfg = rig_config();
  cfg.record.min_free_bytes = 0;  // only the disk's own end
  const std::string dir = temp_dir("full");
  fs::create_directories(dir);
  const uid_t uid = getuid();
  const gid_t gid = getgid();
  const pid_t child = fork();
  if (child == 0) {
    // As root a mount namespace needs no user namespace (and a user namespace is refused to a
    // process with threads, as a sanitizer's runtime may have): that first.
    if (unshare(CLONE_NEWNS) != 0) {
      if (unshare(CLONE_NEWUSER | CLONE_NEWNS) != 0) {
        std::fprintf(stderr, "[record] unshare(CLONE_NEWUSER | CLONE_NEWNS): %s\n",
                     std::strerror(errno));
        _exit(77);
      }
      std::ofstream("/proc/self/setgroups") << "deny";
      std::ofstream("/proc/self/uid_map") << "0 " << uid << " 1";
      std::ofstream("/proc/self/gid_map") << "0 " << gid << " 1";
    }
    if (mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
        mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=8m") != 0) {
      std::fprintf(stderr, "[record] mount: %s\n", std::strerror(errno));
      _exit(77);
    }
    std::vector<uint8_t> pixels(
        static_cast<size_t>(cfg.rig.cameras[0].model.width) * cfg.rig.cameras[0].model.height, 1);
    RecordWriter w(dir + "/rec", cfg.record, cfg.rig, cfg.lcm, "", nullptr);
    const RecordingHealth h =
        feed_and_stop(w, pixels, cfg.rig.cameras[0], 20, std::chrono::milliseconds(5));
    std::fprintf(stderr, "[record] full disk: %s\n", h.message.c_str());
    if (!h.failed || h.message.find("the disk is full") == std::string::npos) _exit(1);
    // The file was cut back to its last whole event: it reads to the end without a problem,
    // with every frame the writer counted as written.
    RecordingReader r(dir + "/rec", {});
    int64_t frames = 0;
    for (RecordingReader::Item item; (item = r.next()) != RecordingReader::Item::kEnd;)
      frames += item == RecordingReader::Item::kFrame;
    for (const ReplayProblem& p : r.problems())
      std::fprintf(stderr, "[record] full disk: %s\n", p.message().c_str());
    std::fprintf(stderr, "[record] full disk: %lld frames read, %lld written, %lld bytes\n",
                 static_cast<long long>(frames), static_cast<long long>(w.stats().frames[0]),
                 static_cast<long long>(w.stats().bytes));
    _exit(r.problems().empty() && frames == w.stats().frames[0] && frames > 0 ? 0 : 2);
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "no private mount namespace here";
  EXPECT_NE(WEXITSTATUS(status), 1) << "the recording did not stop with 'the disk is full'";
  EXPECT_NE(WEXITSTATUS(status), 2) << "the recording does not read cleanly to its end";
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(Record, RotatedFilesEachStartWithTheConfiguration) {
  Config cfg = rig_config();
  cfg.record.rotate_bytes = 4 * 1'310'720 + 100'000;
  const std::string dir = temp_dir("rotate");
  std::vector<uint8_t> pixels(
      static_cast<size_t>(cfg.rig.cameras[0].model.width) * cfg.rig.cameras[0].model.height, 5);
  {
    RecordWriter w(dir, cfg.record, cfg.rig, cfg.lcm, effective_config_yaml(cfg), nullptr);
    for (int k = 0; k < 12; ++k) {
      w.on_frame(test_frame(pixels, cfg.rig.cameras[1], 1, 5'000'000'000 + k * 10'000'000), -1);
      w.on_paired(1, 5'000'000'000 + k * 10'000'000, 2);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  const std::vector<std::string> files = recording_files(dir);
  ASSERT_EQ(files.size(), 3u);
  int64_t frames = 0;
  for (const std::string& f : files) {
    RecordingReader r(f, {});
    ASSERT_EQ(r.next(), RecordingReader::Item::kConfig) << f;
    EXPECT_EQ(r.config().yaml, effective_config_yaml(cfg));
    for (RecordingReader::Item item; (item = r.next()) != RecordingReader::Item::kEnd;)
      frames += item == RecordingReader::Item::kFrame;
    for (const ReplayProblem& p : r.problems()) ADD_FAILURE() << p.message();
  }
  EXPECT_EQ(frames, 12);
}

// The fuzzer's findings stay fixed: a forged frame whose array length is negative once made
// lcm-gen's decoder throw; the reader checks the checksum before it decodes.
TEST(Record, FuzzCorpusReadsWithoutCrashing) {
  int files = 0;
  for (const auto& e : fs::directory_iterator(PLANEPOSE_SOURCE_DIR "/fuzz/corpus/recording")) {
    std::ifstream in(e.path(), std::ios::binary);
    const std::vector<uint8_t> bytes(std::istreambuf_iterator<char>(in), {});
    const ReadResult r = read_frames(bytes.data(), bytes.size(), LcmOptions{});
    // The seeds: seed.lcmlog as planepose wrote it before XXH3-64 (the legacy hash, no format
    // event), seed-xxh3.lcmlog the same events as it writes them now.
    if (e.path().filename().string().rfind("seed", 0) == 0) {
      EXPECT_EQ(r.frames.size(), 1u) << e.path();  // a 4 x 3 frame
      EXPECT_TRUE(r.problems.empty()) << e.path() << ": " << r.problems[0].message();
    } else {
      EXPECT_FALSE(r.problems.empty()) << e.path();
    }
    ++files;
  }
  EXPECT_GE(files, 3);
}

TEST(RecordOptions, CheckNamesTheKey) {
  RecordOptions o;
  EXPECT_EQ(o.check(), "");
  o.flush_period_s = 2;
  EXPECT_NE(o.check().find("record.flush_period_s"), std::string::npos);
  std::ifstream in(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  const std::string rig((std::istreambuf_iterator<char>(in)), {});
  try {
    parse_config(rig + "record:\n  queue_frames: 1\n", "x.yaml");
    ADD_FAILURE() << "accepted record.queue_frames: 1";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("record.queue_frames"), std::string::npos) << e.what();
  }
  const Config c = parse_config(rig + "record:\n  max_bytes: 5000000000\n", "x.yaml");
  EXPECT_EQ(c.record.max_bytes, 5'000'000'000);
  EXPECT_EQ(parse_config(effective_config_yaml(c), "y.yaml").record.max_bytes, 5'000'000'000);
}

}  // namespace
}  // namespace planepose
