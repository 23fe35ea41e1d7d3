// AravisSource (issue 5) over the simulated cameras of planepose::simcam, inside a private
// network namespace (docs/network.md): streaming from both cameras of the default rig,
// queue drops, opening by serial and by address, refused settings, a camera that is unplugged
// for 2 s (watchdog, reconnect) and lost packets.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "planepose/acquire.hpp"
#include "planepose/config.hpp"
#include "planepose/render.hpp"
#include "planepose/simcam.hpp"
#include "support/host_stalls.hpp"
#include "support/live_test.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

using testing::kSanitized;
const std::string kConfig = testing::live_rig_config("acquire");
constexpr int64_t kPeriodNs = testing::kLivePeriodNs;

int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

uint64_t hash_bytes(const uint8_t* p, size_t n) {
  uint64_t h = 0x9e3779b97f4a7c15ull ^ n;
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = (h ^ w) * 0xff51afd7ed558ccdull;
    h ^= h >> 29;
  }
  for (; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

// The source's options for the tests: the defaults, with a shorter open timeout.
AcquisitionOptions test_options() {
  AcquisitionOptions o;
  o.open_timeout_s = 3.0;
  return o;
}

// A copy of the rig that the source opens by address only (discovery by serial costs 1 s per
// camera; OpenBySerialAndAddress covers it).
// Sanitized builds also use smaller pools, so that a few seconds at their lower rate still pass
// more frames through a pool than it has buffers.
Rig by_address(Rig rig) {
  for (Camera& c : rig.cameras) {
    c.serial.clear();
    if (kSanitized) c.buffers = 16;
  }
  return rig;
}
// Frames of `seconds` at the rig's rate.
constexpr int64_t frames_in(double seconds) {
  return static_cast<int64_t>(seconds * 1e9 / static_cast<double>(kPeriodNs));
}

struct Received {
  int camera = -1;
  int64_t timestamp_ns = 0, host_ns = 0, exposure_ns = 0;
  uint64_t frame_id = 0;
  int width = 0, height = 0;
  uint64_t digest = 0;
  std::vector<uint8_t> bytes;  // the first `keep` frames of each camera
};

struct Event {
  int camera = -1;
  CameraEvent event = CameraEvent::kLost;
  int64_t t_ns = 0;
};

// A pipeline stand-in: it queues at most `max_held` frames (refusing more), and a consumer
// thread digests them and releases them, as a detection stage would.
class TestSink : public FrameSink {
 public:
  struct Options {
    int max_held = 4;
    bool refuse_all = false;  // returns false for every frame
    int keep = 0;             // full copies of the first `keep` frames per camera
    int64_t keep_after_ns = 0;
    int hoard = 0;  // frames kept, unreleased, until the test releases them
  };
  explicit TestSink(Options o) : o_(o) {
    consumer_ = std::thread([this] { consume(); });
  }
  ~TestSink() override { finish(); }

  bool on_frame(FrameHandle&& frame) override {
    offered_.fetch_add(1);
    if (o_.refuse_all) return false;
    std::lock_guard<std::mutex> lock(mu_);
    if (static_cast<int>(hoarded_.size()) < o_.hoard) {
      hoarded_.push_back(std::move(frame));
      return true;
    }
    if (held_ >= o_.max_held) {
      ++refused_;
      refused_frames_.push_back({frame.info().camera, frame.info().timestamp_ns});
      return false;
    }
    ++held_;
    max_held_seen_ = std::max(max_held_seen_, held_);
    queue_.push_back(std::move(frame));
    cv_.notify_one();
    return true;
  }
  void on_camera_event(int camera, CameraEvent event) override {
    std::lock_guard<std::mutex> lock(mu_);
    events_.push_back({camera, event, realtime_ns()});
  }

  void finish() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    if (consumer_.joinable()) consumer_.join();
  }
  std::vector<Received> frames() {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_;
  }
  std::vector<Event> events() {
    std::lock_guard<std::mutex> lock(mu_);
    return events_;
  }
  // (camera, timestamp) of the frames the sink refused (it held max_held already).
  std::vector<std::pair<int, int64_t>> refused_frames() {
    std::lock_guard<std::mutex> lock(mu_);
    return refused_frames_;
  }
  std::vector<FrameHandle> take_hoard() {
    std::lock_guard<std::mutex> lock(mu_);
    return std::move(hoarded_);
  }
  int64_t offered() const { return offered_.load(); }
  int max_held_seen() {
    std::lock_guard<std::mutex> lock(mu_);
    return max_held_seen_;
  }
  int64_t count(int camera) {
    std::lock_guard<std::mutex> lock(mu_);
    return std::count_if(frames_.begin(), frames_.end(),
                         [&](const Received& r) { return r.camera == camera; });
  }

 private:
  void consume() {
    std::map<int, int> kept;
    for (;;) {
      FrameHandle f;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return done_ || !queue_.empty(); });
        if (queue_.empty()) return;
        f = std::move(queue_.front());
        queue_.pop_front();
      }
      Received r;
      const FrameInfo& fi = f.info();
      const ImageView& im = f.image();
      r.camera = fi.camera;
      r.timestamp_ns = fi.timestamp_ns;
      r.host_ns = fi.host_complete_ns;
      r.exposure_ns = fi.exposure_ns;
      r.frame_id = fi.frame_id;
      r.width = im.width;
      r.height = im.height;
      const size_t size = static_cast<size_t>(im.stride) * static_cast<size_t>(im.height);
      r.digest = hash_bytes(im.data, size);
      if (kept[fi.camera] < o_.keep && fi.timestamp_ns >= o_.keep_after_ns) {
        ++kept[fi.camera];
        r.bytes.assign(im.data, im.data + size);
      }
      f.release();
      std::lock_guard<std::mutex> lock(mu_);
      --held_;
      frames_.push_back(std::move(r));
    }
  }

  Options o_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<FrameHandle> queue_;
  std::vector<FrameHandle> hoarded_;
  int held_ = 0, max_held_seen_ = 0;
  int64_t refused_ = 0;
  std::vector<std::pair<int, int64_t>> refused_frames_;
  bool done_ = false;
  std::vector<Received> frames_;
  std::vector<Event> events_;
  std::atomic<int64_t> offered_{0};
  std::thread consumer_;
};

// Collects the source's log lines (and echoes them, for the test log).
struct LogLines {
  std::mutex mu;
  std::vector<std::string> lines;
  LogFunction fn() {
    return [this](int level, const std::string& line) {
      std::printf("  log <%d> %s\n", level, line.c_str());
      std::lock_guard<std::mutex> lock(mu);
      lines.push_back(line);
    };
  }
  // Some line holds `text`.
  bool has(const std::string& text) {
    std::lock_guard<std::mutex> lock(mu);
    return std::any_of(lines.begin(), lines.end(),
                       [&](const std::string& l) { return l.find(text) != std::string::npos; });
  }
};

void print_health(const std::vector<CameraHealth>& hs) {
  for (const CameraHealth& h : hs)
    std::printf(
        "health %s: connected %d frames %lld incomplete %lld timeouts %lld other %lld underruns "
        "%lld queue_drops %lld missed_triggers %lld missing_packets %lld resend_requests %lld "
        "reconnects %d\n",
        h.id.c_str(), h.connected ? 1 : 0, static_cast<long long>(h.frames),
        static_cast<long long>(h.incomplete), static_cast<long long>(h.timeouts),
        static_cast<long long>(h.other_failures), static_cast<long long>(h.underruns),
        static_cast<long long>(h.queue_drops), static_cast<long long>(h.missed_triggers),
        static_cast<long long>(h.missing_packets), static_cast<long long>(h.resend_requests),
        h.reconnects);
}

int count_packet_sockets() {
  std::ifstream in("/proc/self/net/packet");
  if (!in) return -1;
  std::string line;
  int n = -1;
  while (std::getline(in, line)) ++n;
  return std::max(n, 0);
}

// Re-renders frames with the simulator's seed and trajectory: the number that differ.
struct RenderCheck {
  int compared = 0, different = 0;
  std::string first;
};

RenderCheck check_renders(const Config& config, const Rig& rig, const SimOptions& so,
                          int64_t origin, const std::vector<Received>& frames, size_t max_compared,
                          int64_t trajectory_period_ns = kPeriodNs) {
  RenderCheck r;
  Renderer renderer(rig, config.simulation.render_options(), so.seed);
  const Trajectory trajectory = so.trajectory;
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(rig,
                           trajectory.ground_from_body(static_cast<double>(t - origin) * 1e-9));
  };
  std::vector<std::vector<uint8_t>> images(rig.cameras.size());
  for (const Received& f : frames) {
    if (static_cast<size_t>(r.compared) >= max_compared) break;
    const Camera& cam = rig.cameras[static_cast<size_t>(f.camera)];
    const int bpp = bytes_per_pixel(cam.pixel_format);
    std::vector<uint8_t>& image = images[static_cast<size_t>(f.camera)];
    image.assign(static_cast<size_t>(cam.model.width) * cam.model.height * bpp, 0);
    const ImageView view{image.data(), cam.model.width, cam.model.height,
                         static_cast<std::ptrdiff_t>(cam.model.width) * bpp, cam.pixel_format};
    // Rendered for its instant: the frame's time is the camera's clock, mapped.
    int64_t k = 0;
    if (!testing::grid_instant(f.timestamp_ns, origin, trajectory_period_ns, &k)) {
      if (r.different++ == 0)
        r.first = cam.id + " frame off the grid at " + std::to_string(f.timestamp_ns);
      continue;
    }
    renderer.render(f.camera, origin + k * trajectory_period_ns, pose, view);
    ++r.compared;
    bool same = hash_bytes(image.data(), image.size()) == f.digest;
    if (!f.bytes.empty())
      same = same && f.bytes.size() == image.size() &&
             std::memcmp(f.bytes.data(), image.data(), image.size()) == 0;
    if (!same && r.different++ == 0)
      r.first = cam.id + " frame at " + std::to_string(f.timestamp_ns);
  }
  return r;
}

TEST(AcquireLive, BothCamerasStreamCompleteFramesOnOneGridThatEqualTheRender) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  ASSERT_EQ(config.rig.cameras.size(), 2u);
  SimOptions so;
  so.seed = 11;
  Simulator sim(config.rig, config.simulation.render_options(), so);
  sim.start();
  const int64_t origin = sim.origin_ns(), period = sim.period_ns();
  ASSERT_EQ(period, kPeriodNs);
  const int packet_sockets_before = count_packet_sockets();  // the simulator's (latches)

  LogLines log;
  TestSink::Options to;
  to.keep = 6;
  to.keep_after_ns = realtime_ns() + 500'000'000;
  TestSink sink(to);
  AcquisitionOptions options = test_options();
  options.packet_socket = PacketSocket::kOn;  // the packet-socket path (UDP: below)
  AravisSource source(by_address(config.rig), options, log.fn());
  const int64_t t_start = realtime_ns();
  source.start(&sink);
  const int64_t t_started = realtime_ns();
  std::printf("start() took %.3f s\n", static_cast<double>(t_started - t_start) / 1e9);
  // Judge whole instants from 0.3 s after start (the first frames after AcquisitionStart are
  // off the grid), for 3 s.
  const int64_t k0 = (t_started + 300'000'000 - origin + period - 1) / period;
  const int64_t k1 = k0 + 3'000'000'000 / period;
  // Meanwhile: how many frames the sink holds (lent out by the source) at most.
  int max_lent = 0;
  while (realtime_ns() < origin + (k1 - 1) * period + 100'000'000) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    max_lent = std::max(max_lent, source.lent(0) + source.lent(1));
  }
  const int packet_sockets = count_packet_sockets();
  std::vector<CameraHealth> health;
  source.health(&health);
  source.stop();
  source.stop();  // idempotent
  const int lent_after_stop = source.lent(0) + source.lent(1);
  sink.finish();  // releases what it still holds: after stop(), the buffers are freed
  const int lent_at_end = source.lent(0) + source.lent(1);
  sim.stop();
  print_health(health);
  std::printf(
      "frames lent out: at most %d while streaming, %d after stop(), %d once the sink "
      "released everything\n",
      max_lent, lent_after_stop, lent_at_end);

  const std::vector<Received> frames = sink.frames();
  std::vector<std::set<int64_t>> seen(2);
  int64_t off_grid = 0, bad_size = 0, bad_exposure = 0;
  std::vector<int64_t> latency_us;
  for (const Received& f : frames) {
    int64_t k = 0;
    if (!testing::grid_instant(f.timestamp_ns, origin, period, &k)) {
      ++off_grid;
      continue;
    }
    if (k >= k0 && k < k1) {
      EXPECT_TRUE(seen[static_cast<size_t>(f.camera)].insert(k).second)
          << "instant " << k << " delivered twice by camera " << f.camera;
      latency_us.push_back((f.host_ns - f.timestamp_ns) / 1000);
    }
    bad_size += f.width != 1280 || f.height != 1024;
    bad_exposure += f.exposure_ns != 5'000'000;
  }
  // The first frame of a stream is off the grid by the fake camera's design (simcam.hpp) but
  // held for the next grid instant by the simulator: none may be off.
  EXPECT_EQ(off_grid, 0);
  EXPECT_EQ(bad_size, 0);
  EXPECT_EQ(bad_exposure, 0);
  // What the source delivered: the frames the sink took and those it refused (a test sink that
  // hashes every frame can fall behind on a loaded machine: its refusals are counted by the
  // source as queue drops, checked below, and are not the acquisition's losses).
  std::vector<int64_t> refused_per_camera(2, 0);
  for (const auto& [camera, timestamp_ns] : sink.refused_frames()) {
    ++refused_per_camera[static_cast<size_t>(camera)];
    int64_t k = 0;
    if (testing::grid_instant(timestamp_ns, origin, period, &k) && k >= k0 && k < k1) {
      EXPECT_TRUE(seen[static_cast<size_t>(camera)].insert(k).second)
          << "instant " << k << " delivered twice by camera " << camera;
    }
  }
  std::vector<CameraHealth> health_at_end;
  source.health(&health_at_end);  // after stop(): every refusal is in
  for (size_t c = 0; c < 2; ++c)
    EXPECT_EQ(health_at_end[c].queue_drops, refused_per_camera[c]) << c;
  int64_t both = 0;
  for (int64_t k = k0; k < k1; ++k) both += seen[0].count(k) && seen[1].count(k);
  const int64_t instants = k1 - k0;
  std::sort(latency_us.begin(), latency_us.end());
  std::printf(
      "instants %lld: cam1 %zu, cam2 %zu, both %lld; trigger->host latency "
      "p50 %.2f ms p99 %.2f ms; packet sockets %d; sink held at most %d\n",
      static_cast<long long>(instants), seen[0].size(), seen[1].size(),
      static_cast<long long>(both),
      latency_us.empty() ? 0.0 : static_cast<double>(latency_us[latency_us.size() / 2]) / 1e3,
      latency_us.empty() ? 0.0
                         : static_cast<double>(latency_us[latency_us.size() * 99 / 100]) / 1e3,
      packet_sockets, sink.max_held_seen());
  if (kSanitized) {
    EXPECT_GT(both, 0);
  } else {
    for (size_t c = 0; c < 2; ++c)
      EXPECT_GE(static_cast<int64_t>(seen[c].size()) * 100, instants * 99) << "camera " << c;
    EXPECT_GE(both * 100, instants * 99);
  }
  // The pool (64 buffers per camera) never ran dry although far more frames went through a
  // sink that holds at most 4: every released handle gave its buffer back. (Aravis counts an
  // underrun per packet that finds no free buffer; a few were seen once in ten runs with all
  // instants complete, so the count is bounded rather than zero.)
  EXPECT_LE(sink.max_held_seen(), 4);
  EXPECT_LE(max_lent, 4 + 2);  // the sink's 4 + a frame in on_frame per camera
  EXPECT_EQ(lent_at_end, 0);
  const int pool = by_address(config.rig).cameras[0].buffers;
  for (const CameraHealth& h : health) {
    EXPECT_GT(h.frames, 2 * pool) << h.id;
    EXPECT_LT(h.underruns, 20) << h.id;
    EXPECT_TRUE(h.connected) << h.id;
    EXPECT_EQ(h.reconnects, 0) << h.id;
  }
  EXPECT_TRUE(sink.events().empty()) << "camera events during a clean run";
  EXPECT_GT(packet_sockets, packet_sockets_before)
      << "packet_socket true did not use a packet socket";
  EXPECT_EQ(source.applied(0).opened_by, "address");
  EXPECT_EQ(source.applied(0).width, 1280);
  EXPECT_EQ(source.applied(0).packet_size, 8000);
  EXPECT_EQ(source.applied(0).trigger_mode, "Off");

  // Bytes: the kept frames byte for byte, and a few more by digest.
  std::vector<Received> to_check;
  for (const Received& f : frames)
    if (!f.bytes.empty()) to_check.push_back(f);
  size_t extra = 0;
  for (const Received& f : frames)
    if (f.bytes.empty() && (extra++ % 37) == 0) to_check.push_back(f);
  const RenderCheck rc = check_renders(config, config.rig, so, origin, to_check, 40);
  std::printf(
      "re-rendered %d frames (%zu byte for byte): %d differ\n", rc.compared,
      static_cast<size_t>(std::count_if(to_check.begin(), to_check.end(),
                                        [](const Received& f) { return !f.bytes.empty(); })),
      rc.different);
  EXPECT_GE(rc.compared, 12);
  EXPECT_EQ(rc.different, 0) << "first: " << rc.first;
}

TEST(AcquireLive, ASinkThatRefusesEveryFrameCountsQueueDropsWithoutStallOrLeak) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  SimOptions so;
  Simulator sim(rig, config.simulation.render_options(), so);
  sim.start();
  // The simulator's own packet socket (it sees the latch commands) is not the stream's.
  const int packet_sockets_before = count_packet_sockets();
  AcquisitionOptions o = test_options();
  o.packet_socket = PacketSocket::kOff;  // the UDP-socket path (docs/network.md: test both)
  LogLines log;
  TestSink::Options to;
  to.refuse_all = true;
  TestSink sink(to);
  AravisSource source(by_address(rig), o, log.fn());
  source.start(&sink);
  const int packet_sockets_during =
      (std::this_thread::sleep_for(std::chrono::milliseconds(1500)), count_packet_sockets());
  std::vector<CameraHealth> h1, h2;
  source.health(&h1);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  source.stop();
  source.health(&h2);  // after stop(): no frame in flight
  sim.stop();
  print_health(h2);
  const int64_t per_s = 1'000'000'000 / kPeriodNs;
  std::printf("queue drops: %lld after 1.5 s, %lld after 2.5 s (%lld offered); packet sockets %d\n",
              static_cast<long long>(h1[0].queue_drops), static_cast<long long>(h2[0].queue_drops),
              static_cast<long long>(sink.offered()), packet_sockets_during);
  EXPECT_EQ(h2[0].frames, 0);
  EXPECT_EQ(h2[0].queue_drops, sink.offered());
  // Still flowing in the last second: refused handles went back to the pool at once.
  EXPECT_GE(h2[0].queue_drops - h1[0].queue_drops, per_s * 8 / 10);
  EXPECT_GT(h2[0].queue_drops, by_address(rig).cameras[0].buffers) << "more frames than buffers";
  EXPECT_LT(h2[0].underruns, 20);
  EXPECT_EQ(source.lent(0), 0) << "refused frames not released";
  EXPECT_TRUE(sink.events().empty());
  EXPECT_EQ(packet_sockets_during, packet_sockets_before)
      << "packet_socket false still opened a packet socket";
}

TEST(AcquireLive, OpensBySerialAndByAddressAndLateReleasesAfterStopFreeTheBuffers) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Simulator sim(config.rig, config.simulation.render_options(), SimOptions{});
  sim.start();
  Rig rig = config.rig;
  rig.cameras[0].address.clear();  // SIM-CAM1 by serial only
  rig.cameras[1].serial.clear();   // cam2 by address only
  LogLines log;
  std::vector<FrameHandle> hoard;
  {
    TestSink::Options to;
    to.hoard = 3;
    TestSink sink(to);
    AravisSource source(rig, test_options(), log.fn());
    const int64_t t0 = realtime_ns();
    source.start(&sink);
    std::printf("start() by serial + by address took %.3f s\n",
                static_cast<double>(realtime_ns() - t0) / 1e9);
    EXPECT_EQ(source.applied(0).opened_by, "serial");
    EXPECT_EQ(source.applied(0).address, "127.0.0.1");
    EXPECT_EQ(source.applied(1).opened_by, "address");
    EXPECT_EQ(source.applied(1).address, "127.0.0.2");
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    source.stop();
    sink.finish();
    EXPECT_GT(sink.count(0), 10);
    EXPECT_GT(sink.count(1), 10);
    hoard = sink.take_hoard();
  }
  // The source is gone; the hoarded handles still hold valid pixels, and releasing them frees
  // their buffers (ASan builds check that nothing leaks or is used after free).
  ASSERT_EQ(hoard.size(), 3u);
  int64_t sum = 0;
  for (const FrameHandle& h : hoard) {
    ASSERT_TRUE(h);
    sum += h.image().data[h.image().width * 512 + 640];
  }
  std::printf("late release of %zu handles after the source was destroyed (pixel sum %lld)\n",
              hoard.size(), static_cast<long long>(sum));
  hoard.clear();
  sim.stop();
}

TEST(AcquireLive, ACameraThatDoesNotExistFailsStartNamingItWithinTheOpenTimeout) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  rig.cameras[0].id = "cam9";
  rig.cameras[0].serial = "SIM-CAM9";
  rig.cameras[0].address = "127.0.0.9";
  AcquisitionOptions o = test_options();
  o.open_timeout_s = 2.5;
  LogLines log;
  TestSink sink(TestSink::Options{});
  AravisSource source(rig, o, log.fn());
  const int64_t t0 = realtime_ns();
  try {
    source.start(&sink);
    ADD_FAILURE() << "start() opened a camera that does not exist";
  } catch (const std::runtime_error& e) {
    const double s = static_cast<double>(realtime_ns() - t0) / 1e9;
    std::printf("start() threw after %.3f s (open_timeout_s %.1f): %s\n", s, o.open_timeout_s,
                e.what());
    EXPECT_THAT(e.what(), ::testing::HasSubstr("cam9"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("SIM-CAM9"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("127.0.0.9"));
    EXPECT_LE(s, o.open_timeout_s + 0.2);
  }
  source.stop();  // nothing to stop; must not hang
}

TEST(AcquireLive, ASettingTheCameraRefusesFailsStartNamingCameraAndSetting) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Simulator sim(config.rig, config.simulation.render_options(), SimOptions{});
  sim.start();
  struct Case {
    const char* what;
    void (*change)(Camera&);
    std::vector<std::string> expected;
  };
  const std::vector<Case> cases = {
      {"larger than the sensor",
       [](Camera& c) { c.model.width = 4096; },
       {"cam2", "Width 4096 refused", "1..2048"}},
      {"exposure below the minimum",
       [](Camera& c) { c.exposure_us = 5; },
       {"cam2", "ExposureTime 5 us refused"}},
      {"binning beyond the camera's",
       [](Camera& c) { c.binning = 32; },
       {"cam2", "BinningHorizontal 32 refused", "1..16"}},
      // The `features` list: the first entry is applied, the second fails start-up.
      {"a feature the camera lacks",
       [](Camera& c) {
         c.features = {"TestBoolean=true", "NoSuchFeature=1"};
       },
       {"cam2", "features entry \"NoSuchFeature=1\"", "the camera has no feature NoSuchFeature"}},
      {"a read-only feature",
       [](Camera& c) { c.features = {"SensorWidth=100"}; },
       {"cam2", "features entry \"SensorWidth=100\": refused: SensorWidth is read-only"}},
      {"a value the feature cannot take",
       [](Camera& c) { c.features = {"TestBoolean=maybe"}; },
       {"cam2", "features entry \"TestBoolean=maybe\": refused", "boolean"}},
      {"a feature given as a command",
       [](Camera& c) { c.features = {"TestBoolean"}; },
       {"cam2", "TestBoolean is no command"}},
  };
  LogLines log;
  for (const Case& k : cases) {
    Rig rig = by_address(config.rig);
    k.change(rig.cameras[1]);
    TestSink sink(TestSink::Options{});
    AravisSource source(rig, test_options(), log.fn());
    try {
      source.start(&sink);
      ADD_FAILURE() << k.what << ": start() accepted it";
    } catch (const std::runtime_error& e) {
      std::printf("%s: %s\n", k.what, e.what());
      for (const std::string& s : k.expected) EXPECT_THAT(e.what(), ::testing::HasSubstr(s));
    }
  }
  // Nothing was left open: the cameras take a new client at once.
  TestSink sink(TestSink::Options{});
  AravisSource source(by_address(config.rig), test_options(), log.fn());
  source.start(&sink);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  source.stop();
  sink.finish();
  EXPECT_GT(sink.count(0) + sink.count(1), 10);
  sim.stop();
}

TEST(AcquireLive, AFeatureListIsAppliedInOrderAndReadBack) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Simulator sim(config.rig, config.simulation.render_options(), SimOptions{});
  sim.start();
  Rig rig = by_address(config.rig);
  // TestBoolean is a view of TestRegister (the simulated camera's GenICam): in this order the
  // register ends at 0x1234, each readback taken when its entry was applied.
  rig.cameras[0].features = {"TestBoolean=false", "TestRegister=0x1234"};
  rig.cameras[1].features = {"TestRegister=0x1234", "TestBoolean=true"};
  LogLines log;
  TestSink sink(TestSink::Options{});
  AcquisitionOptions options = test_options();
  options.packet_socket = PacketSocket::kAuto;
  AravisSource source(rig, options, log.fn());
  source.start(&sink);
  const AravisSource::Applied cam1 = source.applied(0), cam2 = source.applied(1);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  source.stop();
  sink.finish();
  EXPECT_EQ(cam1.features, (std::vector<std::string>{"TestBoolean=false", "TestRegister=4660"}));
  // packet_socket auto chose a receive path and says why.
  EXPECT_THAT(cam1.stream_socket, ::testing::HasSubstr("(packet_socket auto)"));
  EXPECT_TRUE(log.has("stream through")) << "the start-up line does not say the stream's path";
  EXPECT_EQ(cam2.features, (std::vector<std::string>{"TestRegister=4660", "TestBoolean=true"}));
  EXPECT_GT(sink.count(0) + sink.count(1), 0) << "the cameras did not stream with the features";
  // arv-tool, whose `control` syntax the list takes, reads the same values from the cameras.
  for (size_t i = 0; i < 2; ++i) {
    const std::string command =
        "arv-tool-0.8 -a " + rig.cameras[i].address + " control TestRegister TestBoolean 2>&1";
    std::string out;
    if (FILE* p = popen(command.c_str(), "r")) {
      char buf[256];
      while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
      EXPECT_EQ(pclose(p), 0) << command << ": " << out;
    }
    std::printf("%s:\n%s", command.c_str(), out.c_str());
    EXPECT_THAT(out, ::testing::HasSubstr(i == 0 ? "TestRegister = 4660" : "TestBoolean = true"))
        << command;
  }
  sim.stop();
}

TEST(AcquireLive, APacketSizeBeyondTheInterfacesMtuFailsStartWithTheFix) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Simulator sim(config.rig, config.simulation.render_options(), SimOptions{});
  sim.start();
  // The test's own namespace: its loopback without jumbo frames, as a NIC left at 1500 is.
  ASSERT_EQ(std::system("ip link set dev lo mtu 1500"), 0);
  Rig rig = by_address(config.rig);
  rig.cameras[0].packet_size = 1500;  // fits
  rig.cameras[1].packet_size = 8000;
  LogLines log;
  TestSink sink(TestSink::Options{});
  AravisSource source(rig, test_options(), log.fn());
  try {
    source.start(&sink);
    ADD_FAILURE() << "start() accepted 8000-byte packets on an interface with MTU 1500";
  } catch (const std::runtime_error& e) {
    std::printf("%s\n", e.what());
    for (const char* s : {"cam2", "packet_size 8000 does not fit the MTU 1500 of lo",
                          "ip link set lo mtu 8000", "at most 1500"})
      EXPECT_THAT(e.what(), ::testing::HasSubstr(s));
  }
  ASSERT_EQ(std::system("ip link set dev lo mtu 65536"), 0);
  sim.stop();
}

TEST(AcquireLive, BinningIsSetAndReadBackAndTheCameraSendsTheBinnedImage) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = by_address(config.rig);
  for (Camera& c : rig.cameras) c.binning = 2;  // the model is the binned image
  Simulator sim(rig, config.simulation.render_options(), SimOptions{});
  sim.start();
  LogLines log;
  auto grab = [&](const Rig& client, std::vector<AravisSource::Applied>* applied) {
    TestSink sink(TestSink::Options{});
    AravisSource source(client, test_options(), log.fn());
    source.start(&sink);
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    for (size_t i = 0; i < client.cameras.size(); ++i)
      applied->push_back(source.applied(static_cast<int>(i)));
    source.stop();
    sink.finish();
    return sink.count(0) + sink.count(1);
  };
  // A client that leaves binning at 1 gets no image of the rig (the simulated camera sends
  // black and counts it): the simulated camera really checks what the client set.
  std::vector<AravisSource::Applied> unbinned, binned;
  grab(by_address(config.rig), &unbinned);
  const int64_t wrong = sim.stats()[0].bad_geometry + sim.stats()[1].bad_geometry;
  const int64_t frames = grab(rig, &binned);
  const int64_t wrong_after = sim.stats()[0].bad_geometry + sim.stats()[1].bad_geometry;
  sim.stop();
  std::printf(
      "binning 1 against a 2x2-binned camera: %lld black frames; binning 2: %lld frames, "
      "%lld black\n",
      static_cast<long long>(wrong), static_cast<long long>(frames),
      static_cast<long long>(wrong_after - wrong));
  ASSERT_EQ(unbinned.size(), 2u);
  ASSERT_EQ(binned.size(), 2u);
  EXPECT_EQ(unbinned[0].binning_x, 1);
  EXPECT_GT(wrong, 0);
  for (const AravisSource::Applied& a : binned) {
    EXPECT_EQ(a.binning_x, 2);
    EXPECT_EQ(a.binning_y, 2);
    EXPECT_EQ(a.width, 1280);
  }
  EXPECT_GT(frames, 2 * frames_in(0.3));
  EXPECT_EQ(wrong_after, wrong) << "frames of the binned client were not the rig's image";
  EXPECT_TRUE(log.has("binned 2x2")) << "the start-up line does not say the camera is binned";
}

TEST(AcquireLive, AnUnpluggedCameraIsLostWithinThreePeriodsAndReconnectsAfterItReturns) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Simulator sim(config.rig, config.simulation.render_options(), SimOptions{});
  sim.start();
  LogLines log;
  TestSink sink(TestSink::Options{});
  AravisSource source(by_address(config.rig), test_options(), log.fn());
  source.start(&sink);
  // cam1 unplugged for 2 s once both cameras have streamed for half a second, so that the loss
  // is one in steady streaming however long start() took (it makes and checks each camera's
  // stream: ~0.4 s per camera under a sanitizer, more on a loaded machine).
  const int64_t streaming_by = realtime_ns() + 20'000'000'000;
  for (;;) {
    int64_t cam1 = 0, cam2 = 0;
    for (const Received& f : sink.frames()) ++(f.camera == 0 ? cam1 : cam2);
    if (std::min(cam1, cam2) >= 50) break;
    ASSERT_LT(realtime_ns(), streaming_by) << "the cameras did not stream within 20 s of start()";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const int64_t pause_at = realtime_ns(), back = pause_at + 2'000'000'000;
  sim.pause(0, 2.0);
  EXPECT_THROW(sim.pause(0, 0.5), std::logic_error) << "a second pause inside the first";
  // Until reconnected and streaming again (at most 2 s after the return), then 0.5 s more.
  const int64_t give_up = back + 4'000'000'000;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::vector<CameraHealth> h;
    source.health(&h);
    if (h[0].reconnects >= 1 && h[0].last_frame_ns > back + 300'000'000) break;
    if (realtime_ns() > give_up) break;
  }
  std::vector<CameraHealth> health;
  source.health(&health);
  const int64_t t_stop = realtime_ns();
  source.stop();
  const double stop_s = static_cast<double>(realtime_ns() - t_stop) / 1e9;
  sink.finish();
  const SimCameraStats cam1_sim = sim.stats()[0];
  sim.stop();
  print_health(health);

  const std::vector<Event> events = sink.events();
  const std::vector<Received> frames = sink.frames();
  ASSERT_GE(events.size(), 2u) << "expected kLost then kReconnected";
  EXPECT_EQ(events[0].camera, 0);
  EXPECT_EQ(events[0].event, CameraEvent::kLost);
  EXPECT_EQ(events[1].camera, 0);
  EXPECT_EQ(events[1].event, CameraEvent::kReconnected);
  EXPECT_EQ(events.size(), 2u) << "events beyond one loss and one reconnection";
  const int64_t t_lost = events[0].t_ns, t_back = events[1].t_ns;
  int64_t last_before = 0, first_after = 0, cam2_during = 0;
  for (const Received& f : frames) {
    if (f.camera == 0 && f.host_ns < t_lost) last_before = std::max(last_before, f.host_ns);
    if (f.camera == 0 && f.host_ns > t_back && first_after == 0) first_after = f.host_ns;
    if (f.camera == 1 && f.host_ns > t_lost && f.host_ns < t_back) ++cam2_during;
  }
  ASSERT_GT(last_before, 0);
  const double lost_delay_ms = static_cast<double>(t_lost - last_before) / 1e6;
  const double deadline_ms = 3.0 * static_cast<double>(kPeriodNs) / 1e6;
  std::printf(
      "kLost %.2f ms after cam1's last frame (deadline %.1f ms: 3 periods), %.3f s after the "
      "pause began; kReconnected %.3f s after the camera returned; first frame %.3f s after the "
      "return; cam2 frames while cam1 was lost: %lld; stop() %.2f s; sim restarts %lld\n",
      lost_delay_ms, deadline_ms, static_cast<double>(t_lost - pause_at) / 1e9,
      static_cast<double>(t_back - back) / 1e9,
      first_after > 0 ? static_cast<double>(first_after - back) / 1e9 : -1.0,
      static_cast<long long>(cam2_during), stop_s, static_cast<long long>(cam1_sim.restarts));
  EXPECT_GE(lost_delay_ms, deadline_ms - 0.5);
  EXPECT_LE(lost_delay_ms, deadline_ms + (kSanitized ? 20.0 : 5.0));
  EXPECT_GE(t_back, back) << "reconnected before the camera returned";
  ASSERT_GT(first_after, 0) << "no frame of cam1 after the reconnection";
  EXPECT_LE(first_after - back, 2'000'000'000) << "frames did not resume within 2 s";
  const int64_t lost_span = (t_back - t_lost) / kPeriodNs;
  EXPECT_GE(cam2_during * 100, lost_span * (kSanitized ? 50 : 95)) << "cam2 stalled meanwhile";
  EXPECT_EQ(health[0].reconnects, 1);
  EXPECT_EQ(health[1].reconnects, 0);
  EXPECT_TRUE(health[0].connected);
}

// A camera that stops sending for longer than the watchdog's deadline, but answers the
// keeper's probe: lost, then found again without a reconnect.
void stall_and_continue(TriggerMode trigger) {
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  // The camera in a child process (forked while this one has no thread yet), so that SIGSTOP
  // can freeze it whole: for 60 ms it sends nothing, and the GVCP probe it gets meanwhile is
  // answered when it continues.
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(fds[0]);
    Simulator sim(rig, config.simulation.render_options(), SimOptions{});
    sim.start();
    const int64_t origin = sim.origin_ns();
    if (write(fds[1], &origin, sizeof origin) != static_cast<ssize_t>(sizeof origin)) _exit(1);
    for (;;) pause();  // until SIGKILL
  }
  close(fds[1]);
  int64_t origin = 0;
  pollfd p{fds[0], POLLIN, 0};
  const bool ready = poll(&p, 1, 20'000) == 1 &&
                     read(fds[0], &origin, sizeof origin) == static_cast<ssize_t>(sizeof origin);
  close(fds[0]);
  // However this test ends (a failed assertion, an exception from start()), the child goes: a
  // child left serving would hold ctest until its timeout.
  struct KillChild {
    pid_t pid;
    ~KillChild() {
      if (pid > 0 && kill(pid, SIGKILL) == 0) waitpid(pid, nullptr, 0);
    }
  } reap_child{child};
  if (!ready) FAIL() << "the simulator child did not start";
  LogLines log;
  const testing::HostStallMonitor machine;
  Rig opened = by_address(rig);
  opened.cameras[0].trigger = trigger;
  TestSink sink(TestSink::Options{});
  AravisSource source(opened, test_options(), log.fn());
  source.start(&sink);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  // Past the deadline (3 periods) but within the keeper's 100 ms GVCP probe.
  const int64_t stop_ns = 3 * kPeriodNs + 30'000'000;
  const int64_t t_stop = realtime_ns();
  kill(child, SIGSTOP);
  std::this_thread::sleep_for(std::chrono::nanoseconds(stop_ns));
  const int64_t t_cont = realtime_ns();
  kill(child, SIGCONT);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  std::vector<CameraHealth> health;
  source.health(&health);
  source.stop();
  sink.finish();
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  reap_child.pid = -1;
  print_health(health);
  std::vector<Event> events = sink.events();
  // A stall of the machine itself (a vCPU that the hypervisor held) can silence the simulated
  // camera for the loss deadline on its own, as no real camera is silenced: each loss and its
  // end before the SIGSTOP must then come with a measured stall that long, and is set aside.
  const int64_t lost_after_ns = 3 * kPeriodNs;
  size_t machine_losses = 0;
  while (machine_losses + 1 < events.size() && events[machine_losses].t_ns < t_stop) {
    const int64_t stall = machine.longest_ns(events[machine_losses].t_ns - 2 * lost_after_ns,
                                             events[machine_losses + 1].t_ns);
    std::printf("a loss before the SIGSTOP; the longest stall of the machine about then: %.1f ms\n",
                static_cast<double>(stall) / 1e6);
    // Not the machine's, or not a loss and its end: the checks below fail.
    if (stall < lost_after_ns - kPeriodNs || events[machine_losses].event != CameraEvent::kLost ||
        events[machine_losses + 1].event != CameraEvent::kReconnected)
      break;
    machine_losses += 2;
  }
  events.erase(events.begin(), events.begin() + static_cast<std::ptrdiff_t>(machine_losses));
  // Lost and found again, once.
  ASSERT_EQ(events.size(), 2u) << "expected one kLost and one kReconnected";
  const Event& lost = events[0];
  const Event& found = events[1];
  EXPECT_GT(lost.t_ns, t_stop);
  int64_t last_before = 0, first_after = 0;
  for (const Received& f : sink.frames()) {
    if (f.host_ns < lost.t_ns) last_before = std::max(last_before, f.host_ns);
    if (f.host_ns > t_cont && first_after == 0) first_after = f.host_ns;
  }
  std::printf(
      "camera stopped %.0f ms: kLost %.1f ms after its last frame, kReconnected %.1f ms "
      "after SIGCONT, first frame %.1f ms after SIGCONT; reconnects %d\n",
      static_cast<double>(stop_ns) / 1e6, static_cast<double>(lost.t_ns - last_before) / 1e6,
      static_cast<double>(found.t_ns - t_cont) / 1e6,
      static_cast<double>(first_after - t_cont) / 1e6, health[0].reconnects);
  EXPECT_EQ(lost.event, CameraEvent::kLost);
  EXPECT_EQ(found.event, CameraEvent::kReconnected);
  EXPECT_GT(found.t_ns, t_cont);
  EXPECT_EQ(health[0].reconnects, 0) << "a camera that answered was reconnected";
  EXPECT_TRUE(health[0].connected);
  // A software-triggered camera is triggered on while it counts as lost (else it could never
  // send again); the instants its stop spanned cannot all have been triggered, and are counted.
  if (trigger == TriggerMode::kSoftware) {
    EXPECT_GE(health[0].missed_triggers, 1);
  } else {
    EXPECT_EQ(health[0].missed_triggers, 0);
  }
  (void)origin;
}

TEST(AcquireLive, ACameraThatStallsButAnswersIsBackWithoutAReconnect) {
  REQUIRE_NETNS();
  stall_and_continue(TriggerMode::kFreeRun);
}

TEST(AcquireLive, ASoftwareTriggeredCameraThatStallsIsTriggeredOnAndBackWithoutAReconnect) {
  REQUIRE_NETNS();
  stall_and_continue(TriggerMode::kSoftware);
}

TEST(AcquireLive, ACameraThatReturnsAtAnotherAddressIsFoundAgainByItsSerial) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  rig.cameras[0].address = "127.0.0.2";  // the namespace's two addresses: .2, then .1
  if (kSanitized) rig.cameras[0].buffers = 16;
  Rig opened = rig;
  opened.cameras[0].address.clear();  // by serial only
  AcquisitionOptions o = test_options();
  o.rediscover_after_s = 1.0;
  auto sim = std::make_unique<Simulator>(rig, config.simulation.render_options(), SimOptions{});
  sim->start();
  LogLines log;
  TestSink sink(TestSink::Options{});
  AravisSource source(opened, o, log.fn());
  source.start(&sink);
  const std::string first_address = source.applied(0).address;
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  // The camera goes away and comes back with the same serial at another address (a new DHCP
  // lease): the old address never answers again.
  sim->stop();
  sim.reset();
  const int64_t t_gone = realtime_ns();
  Rig moved = rig;
  moved.cameras[0].address = "127.0.0.1";
  sim = std::make_unique<Simulator>(moved, config.simulation.render_options(), SimOptions{});
  sim->start();
  const int64_t t_moved = realtime_ns();
  const int64_t give_up = t_moved + (kSanitized ? 20'000'000'000 : 10'000'000'000);
  std::vector<CameraHealth> health;
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    source.health(&health);
    if (health[0].reconnects >= 1 || realtime_ns() > give_up) break;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // frames from the new address
  source.health(&health);
  const std::string second_address = source.applied(0).address;
  source.stop();
  sink.finish();
  sim->stop();
  print_health(health);
  const std::vector<Event> events = sink.events();
  int64_t after = 0;
  for (const Received& f : sink.frames())
    if (events.size() >= 2 && f.host_ns > events[1].t_ns) ++after;
  std::printf("opened at %s; reopened at %s %.3f s after the camera moved; %lld frames since\n",
              first_address.c_str(), second_address.c_str(),
              events.size() >= 2 ? static_cast<double>(events[1].t_ns - t_moved) / 1e9 : -1.0,
              static_cast<long long>(after));
  EXPECT_EQ(first_address, "127.0.0.2");
  ASSERT_GE(events.size(), 2u) << "expected kLost then kReconnected";
  EXPECT_EQ(events[0].event, CameraEvent::kLost);
  EXPECT_EQ(events[1].event, CameraEvent::kReconnected);
  EXPECT_GT(events[0].t_ns, t_gone - 3 * kPeriodNs);
  EXPECT_EQ(second_address, "127.0.0.1");
  EXPECT_EQ(health[0].reconnects, 1);
  EXPECT_TRUE(health[0].connected);
  EXPECT_GE(after, frames_in(0.3)) << "too few frames from the camera at its new address";
  EXPECT_TRUE(log.has("answers at 127.0.0.1, no longer at 127.0.0.2"))
      << "the log does not say where the camera went";
}

TEST(AcquireLive, ASoftwareTriggeredCameraIsTriggeredAtTheRate) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  Simulator sim(rig, config.simulation.render_options(), SimOptions{});
  sim.start();
  const int64_t origin = sim.origin_ns(), period = sim.period_ns();
  Rig software = by_address(rig);
  software.cameras[0].trigger = TriggerMode::kSoftware;
  LogLines log;
  TestSink sink(TestSink::Options{});
  AravisSource source(software, test_options(), log.fn());
  source.start(&sink);
  const int64_t t0 = realtime_ns() + 300'000'000;
  std::this_thread::sleep_for(std::chrono::milliseconds(1800));
  const int64_t t1 = realtime_ns() - 100'000'000;
  std::vector<CameraHealth> health;
  source.health(&health);
  source.stop();
  sink.finish();
  const SimCameraStats sim_stats = sim.stats()[0];
  sim.stop();
  print_health(health);
  std::printf(
      "simulated camera: %lld frames, %lld instants skipped, render mean %.1f ms max %.1f ms\n",
      static_cast<long long>(sim_stats.frames), static_cast<long long>(sim_stats.skipped),
      sim_stats.frames > 0
          ? static_cast<double>(sim_stats.render_ns) / 1e6 / static_cast<double>(sim_stats.frames)
          : 0.0,
      static_cast<double>(sim_stats.render_max_ns) / 1e6);
  std::set<int64_t> seen;
  for (const Received& f : sink.frames()) {
    int64_t k = 0;
    if (f.timestamp_ns >= t0 && f.timestamp_ns < t1 &&
        testing::grid_instant(f.timestamp_ns, origin, period, &k))
      seen.insert(k);
  }
  const int64_t instants = (t1 - t0) / period;
  std::printf(
      "software trigger: %zu of %lld instants, TriggerMode %s; missed triggers %lld; events "
      "%zu\n",
      seen.size(), static_cast<long long>(instants), source.applied(0).trigger_mode.c_str(),
      static_cast<long long>(health[0].missed_triggers), sink.events().size());
  EXPECT_EQ(source.applied(0).trigger_mode, "On");
  EXPECT_EQ(health[0].reconnects, 0);
  EXPECT_GE(static_cast<int64_t>(seen.size()) * 100, instants * 90);
  EXPECT_TRUE(sink.events().empty());
}

// Both cameras on the trigger line of the simulated pulse generator (drift, jitter), one of
// them missing a twentieth of the pulses: each delivers a frame per pulse that reached it, at
// that pulse's instant (its own clock mapped by latches), and the source counts exactly the
// pulses the other missed as its missed triggers (a gap in time without one in its counter).
TEST(AcquireLive, CamerasOnATriggerLineExposeOnThePulsesAndMissedOnesAreCounted) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  ASSERT_EQ(config.rig.cameras.size(), 2u);
  Rig rig = config.rig;
  for (Camera& c : rig.cameras) c.trigger = TriggerMode::kLine0;
  SimOptions so;
  so.seed = 5;
  so.trigger = TriggerPulses{.drift_ppm = -6.0, .jitter_us = 30.0};
  constexpr double kDropPermil = 50.0;
  so.drop_triggers = {{1, kDropPermil}};
  Simulator sim(rig, config.simulation.render_options(), so);
  sim.start();
  const int64_t origin = sim.origin_ns(), period = sim.period_ns();
  LogLines log;
  TestSink sink(TestSink::Options{});
  AravisSource source(by_address(rig), test_options(), log.fn());
  source.start(&sink);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  source.stop();
  std::vector<CameraHealth> health;
  source.health(&health);  // after stop(): every frame is in
  sink.finish();
  const std::vector<SimCameraStats> sim_stats = sim.stats();
  sim.stop();
  print_health(health);
  EXPECT_EQ(source.applied(0).trigger_mode, "On");
  EXPECT_EQ(source.applied(1).trigger_mode, "On");

  // Each frame (taken or refused by the sink) at its pulse: within the clock mapping's error.
  std::vector<std::set<int64_t>> pulses(2);
  int64_t worst_ns = 0;
  auto take = [&](int camera, int64_t t_ns) {
    const int64_t k = (t_ns - origin + period / 2) / period;
    const int64_t e = t_ns - so.trigger->at(origin, period, k, so.seed);
    worst_ns = std::max(worst_ns, std::abs(e));
    EXPECT_LT(std::abs(e), 1'000'000) << "camera " << camera << " frame off its pulse " << k;
    EXPECT_TRUE(pulses[static_cast<size_t>(camera)].insert(k).second)
        << "pulse " << k << " delivered twice by camera " << camera;
  };
  for (const Received& f : sink.frames()) take(f.camera, f.timestamp_ns);
  for (const auto& [camera, t_ns] : sink.refused_frames()) take(camera, t_ns);
  ASSERT_GE(pulses[0].size(), static_cast<size_t>(1'000'000'000 / period));
  ASSERT_GE(pulses[1].size(), static_cast<size_t>(1'000'000'000 / period));

  // Between camera 2's first and last frame: the pulses kept from it are exactly those without
  // its frame, bar frames lost on the way (which the stream counts); its missed triggers are
  // exactly the kept ones, however many frames were lost.
  int64_t dropped = 0, lost = 0;
  const std::set<int64_t>& got = pulses[1];
  for (int64_t k = *got.begin(); k <= *got.rbegin(); ++k) {
    const bool drop = trigger_dropped(so.seed, 1, k, kDropPermil);
    dropped += drop;
    if (drop) {
      EXPECT_EQ(got.count(k), 0u) << "pulse " << k << " was dropped, yet exposed";
    }
    if (!drop && got.count(k) == 0) {
      ++lost;
      std::printf("cam2: pulse %lld (%+.3f s) not dropped, no frame\n", static_cast<long long>(k),
                  static_cast<double>(k * period) / 1e9);
    }
  }
  for (int64_t k = *pulses[0].begin(); k <= *pulses[0].rbegin(); ++k)
    if (pulses[0].count(k) == 0)
      std::printf("cam1: pulse %lld (%+.3f s): no frame\n", static_cast<long long>(k),
                  static_cast<double>(k * period) / 1e9);
  std::printf(
      "trigger line: cam1 %zu pulses, cam2 %zu pulses, %lld dropped between its first and last "
      "frame (%lld by the generator in all), %lld lost on the way; missed triggers cam1 %lld "
      "cam2 %lld; worst |frame - pulse| %.1f us\n",
      pulses[0].size(), pulses[1].size(), static_cast<long long>(dropped),
      static_cast<long long>(sim_stats[1].pulses_dropped), static_cast<long long>(lost),
      static_cast<long long>(health[0].missed_triggers),
      static_cast<long long>(health[1].missed_triggers), static_cast<double>(worst_ns) / 1e3);
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(health[1].missed_triggers, dropped);
  EXPECT_EQ(health[0].missed_triggers, 0);
  EXPECT_LE(lost, health[1].incomplete + health[1].timeouts + health[1].other_failures +
                      health[1].underruns);
  for (const CameraHealth& h : health) EXPECT_EQ(h.reconnects, 0) << h.id;
}

// time_source ptp: the source finds each camera's PTP names (SFNC's on cam1, the older
// GevIEEE1588 on cam2), enables PTP, and takes a camera's frames only once it is a Slave within
// ptp_max_offset_us of its master, at its PTP time less TAI - UTC. cam2 has no master: it
// listens for ever, and none of its frames is taken.
TEST(AcquireLive, PtpIsEnabledUnderEitherNameAndFramesCountOnceTheCameraIsASlave) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  ASSERT_EQ(config.rig.cameras.size(), 2u);
  Rig rig = config.rig;
  for (Camera& c : rig.cameras) c.time_source = TimeSource::kPtp;
  SimOptions so;
  so.seed = 7;
  so.clocks = {parse_camera_clock("cam1:offset_s=400,drift_ppm=30,ptp=1,ptp_error_ns=2000,"
                                  "ptp_listen_s=0.5,ptp_step_error_ns=50000",
                                  rig),
               parse_camera_clock("cam2:offset_s=200,drift_ppm=-20", rig)};
  Simulator sim(rig, config.simulation.render_options(), so);
  sim.start();
  const int64_t origin = sim.origin_ns(), period = sim.period_ns();
  LogLines log;
  TestSink sink(TestSink::Options{});
  AravisSource source(by_address(rig), test_options(), log.fn());
  const int64_t started = realtime_ns();
  source.start(&sink);
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  std::vector<CameraHealth> health;
  source.health(&health);  // while running: the clocks as they are now
  source.stop();
  sink.finish();
  const std::vector<SimCameraStats> sim_stats = sim.stats();
  sim.stop();
  print_health(health);
  EXPECT_EQ(source.applied(0).ptp_enable_feature, "PtpEnable");
  EXPECT_EQ(source.applied(1).ptp_enable_feature, "GevIEEE1588");
  EXPECT_EQ(sim_stats[0].ptp_status, SimPtpStatus::kSlave);
  EXPECT_EQ(sim_stats[1].ptp_status, SimPtpStatus::kListening);
  EXPECT_TRUE(
      log.has("PTP enabled (PtpEnable; status PtpStatus, offset "
              "PtpOffsetFromMaster, read after PtpDataSetLatch)"));
  EXPECT_TRUE(
      log.has("PTP enabled (GevIEEE1588; status GevIEEE1588Status, offset "
              "GevIEEE1588OffsetFromMaster, read live)"));
  EXPECT_TRUE(log.has("127.0.0.1): PTP Uncalibrated -> Slave")) << "the status changes are logged";
  EXPECT_TRUE(log.has("127.0.0.2): PTP Listening"));
  EXPECT_EQ(health[0].clock, ClockState::kSynced);
  EXPECT_EQ(health[1].clock, ClockState::kUnsynced);
  EXPECT_DOUBLE_EQ(health[0].clock_offset_s, -37.0);
  // sqrt(5 us^2 + offset^2): the offset from master is well under 1 us once a Slave.
  EXPECT_NEAR(health[0].clock_uncertainty_us, 5.0, 0.1);

  // cam1's frames: none before it could be a Slave (0.5 s listening, ~1 s of servo), each on
  // its grid instant but for its PTP error; none of cam2's.
  int64_t cam1 = 0, worst_ns = 0, first_ns = INT64_MAX;
  for (const Received& f : sink.frames()) {
    EXPECT_EQ(f.camera, 0) << "a frame of cam2, whose PTP never settled";
    if (f.camera != 0) continue;
    ++cam1;
    const int64_t k = (f.timestamp_ns - origin + period / 2) / period;
    const int64_t e = f.timestamp_ns - (origin + k * period);
    worst_ns = std::max(worst_ns, std::abs(e - 2000));
    first_ns = std::min(first_ns, f.host_ns);
  }
  std::printf(
      "ptp: cam1 %lld frames, the first %.2f s after start(), worst |time - instant - "
      "2 us| %.2f us\n",
      static_cast<long long>(cam1), static_cast<double>(first_ns - started) * 1e-9,
      static_cast<double>(worst_ns) * 1e-3);
  EXPECT_GT(cam1, frames_in(0.5));
  EXPECT_LT(worst_ns, 1500) << "within about the servo's 1 us of the camera's PTP error";
  EXPECT_GT(first_ns - started, 1'000'000'000);
}

TEST(AcquireLive, ALine0CameraWithoutTriggersIsLostAndReopenedWithBackoff) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  Simulator sim(rig, config.simulation.render_options(), SimOptions{});
  sim.start();
  // The fake camera accepts TriggerMode On / TriggerSource Line0 but simulates no trigger
  // line (docs/network.md): it answers and sends nothing, like a rig whose trigger is off.
  Rig line0 = by_address(rig);
  line0.cameras[0].trigger = TriggerMode::kLine0;
  AcquisitionOptions o = test_options();
  o.first_frame_timeout_s = 0.5;
  LogLines log;
  TestSink sink(TestSink::Options{});
  AravisSource source(line0, o, log.fn());
  const int64_t t0 = realtime_ns();
  source.start(&sink);
  const int64_t started = source.applied(0).acquisition_start_ns;  // of the first connection
  EXPECT_EQ(source.applied(0).trigger_mode, "On");
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  std::vector<CameraHealth> health;
  source.health(&health);
  source.stop();
  sink.finish();
  sim.stop();
  print_health(health);
  const std::vector<Event> events = sink.events();
  std::string times;
  for (const Event& e : events)
    times += std::string(e.event == CameraEvent::kLost ? " lost@" : " back@") +
             std::to_string((e.t_ns - t0) / 1'000'000) + "ms";
  std::printf("Line0 without triggers: %zu events:%s; reconnects %d\n", events.size(),
              times.c_str(), health[0].reconnects);
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events[0].event, CameraEvent::kLost);
  // Lost once the first frame is first_frame_timeout_s overdue, counted from AcquisitionStart.
  EXPECT_GE(started, t0);
  EXPECT_GE(events[0].t_ns - started, 450'000'000);
  EXPECT_LE(events[0].t_ns - started, 800'000'000);
  EXPECT_EQ(events[1].event, CameraEvent::kReconnected);
  EXPECT_GE(health[0].reconnects, 1);
  EXPECT_LE(health[0].reconnects, 3) << "the backoff must grow while no frame comes";
  EXPECT_EQ(sink.frames().size(), 0u);
}

TEST(AcquireLive, LostPacketsAreCountedAndNoIncompleteFrameIsDelivered) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  SimOptions so;
  so.seed = 5;
  // 8000-byte packets: a 1280 x 1024 frame is 164 packets; 2 permil loses ~28% of the frames
  // (the fake camera does not answer resend requests).
  so.lost_packets_permil = 2.0;
  Simulator sim(rig, config.simulation.render_options(), so);
  sim.start();
  const int64_t origin = sim.origin_ns();
  LogLines log;
  std::vector<Received> frames;
  // With resends (the default) Aravis closes a frame it could not recover as TIMEOUT when its
  // retention expires; without, as MISSING_PACKETS.
  for (const bool resend : {true, false}) {
    SCOPED_TRACE(resend ? "packet_resend true" : "packet_resend false");
    AcquisitionOptions o = test_options();
    o.packet_resend = resend;
    // Sanitized builds: the fake camera, which answers GVCP on its render thread, was once
    // silent for over a second after the second start (TSan), which is a loss at start-up,
    // not what this test is about.
    if (kSanitized) o.first_frame_timeout_s = 3.0;
    TestSink::Options to;
    to.keep = 4;
    // Aravis hands frames out in order: the complete frames behind one that waits out its
    // retention come in a burst, which a 4-frame sink would partly refuse.
    to.max_held = 48;
    TestSink sink(to);
    AravisSource source(by_address(rig), o, log.fn());
    source.start(&sink);
    std::this_thread::sleep_for(std::chrono::milliseconds(2000));
    std::vector<CameraHealth> health;
    source.stop();
    source.health(&health);
    sink.finish();
    print_health(health);
    const CameraHealth& h = health[0];
    const std::vector<Received> got = sink.frames();
    frames.insert(frames.end(), got.begin(), got.end());
    const int64_t failed = h.incomplete + h.timeouts + h.other_failures;
    std::printf(
        "lost 2 permil, packet_resend %s: %lld complete, %lld incomplete, %lld timeouts, %lld "
        "other (%.1f%% failed); %lld resend requests; %zu frames at the sink; events %zu\n",
        resend ? "true" : "false", static_cast<long long>(h.frames),
        static_cast<long long>(h.incomplete), static_cast<long long>(h.timeouts),
        static_cast<long long>(h.other_failures),
        100.0 * static_cast<double>(failed) / static_cast<double>(failed + h.frames),
        static_cast<long long>(h.resend_requests), got.size(), sink.events().size());
    // ~25% of 2 s of frames fail: require a fifth of that, and 40% of the frames complete.
    EXPECT_GE(failed, frames_in(2.0) / 20);
    // Which status Aravis gives a frame with a lost packet (MISSING_PACKETS or TIMEOUT) depends
    // on whether the frame retention or the next frame closes it first: both count as failed
    // frames of that camera, never as deliveries.
    EXPECT_GE(h.incomplete + h.timeouts, frames_in(2.0) / 20);
    EXPECT_GE(h.frames, frames_in(2.0) * 4 / 10);
    EXPECT_EQ(h.frames, static_cast<int64_t>(got.size()));
    EXPECT_GT(h.missing_packets, 0);
    if (resend)
      EXPECT_GT(h.resend_requests, 0);
    else
      EXPECT_EQ(h.resend_requests, 0);
    // A camera whose frames fail is not silent: no loss, no reconnect. Unless the machine held
    // the simulated camera's thread itself (a hypervisor that stopped its vCPU) for about the
    // loss deadline, which the simulator measures: then it was silent, and a loss and its end,
    // without a reconnect, is the right answer.
    const int64_t held_ns = sim.stats()[0].late_max_ns;
    const auto lost_after_ns = std::llround(o.lost_after_periods * static_cast<double>(kPeriodNs));
    if (held_ns < lost_after_ns - kPeriodNs) {
      EXPECT_TRUE(sink.events().empty());
    } else {
      std::printf("the machine held the simulated camera for %.1f ms (loss deadline %.1f ms)\n",
                  static_cast<double>(held_ns) / 1e6, static_cast<double>(lost_after_ns) / 1e6);
      const std::vector<Event> events = sink.events();
      for (size_t i = 0; i < events.size(); ++i)
        EXPECT_EQ(events[i].event, i % 2 == 0 ? CameraEvent::kLost : CameraEvent::kReconnected);
    }
    EXPECT_EQ(h.reconnects, 0);
  }
  sim.stop();
  // Every frame delivered as complete is the rendered frame, byte for byte.
  const RenderCheck rc = check_renders(config, rig, so, origin, frames, kSanitized ? 20 : 400);
  std::printf("re-rendered %d delivered frames: %d differ\n", rc.compared, rc.different);
  EXPECT_GE(rc.compared, kSanitized ? 10 : 80);
  EXPECT_EQ(rc.different, 0) << "first: " << rc.first;
}

}  // namespace
}  // namespace planepose

int main(int argc, char** argv) {
  return planepose::testing::run_tests_in_private_netns(argc, argv);
}
