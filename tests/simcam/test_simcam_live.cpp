// The simulated cameras over real GigE Vision, inside a private network namespace
// (docs/network.md): the acceptance test of issue 3 (`planepose sim` against plain Aravis clients
// and an LCM subscriber), the clean stop, and the faults.
#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <arv.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "grab.hpp"
#include "planepose/config.hpp"
#include "planepose/imageio.hpp"
#include "planepose/render.hpp"
#include "planepose/simcam.hpp"
#include "planepose/truth_t.hpp"
#include "support/live_test.hpp"
#include "support/rigs.hpp"
#include "support/scratch.hpp"

extern char** environ;

namespace planepose {
namespace {

using testing::Digest;
using testing::GrabbedFrame;
using testing::GrabLatch;
using testing::GrabOptions;
using testing::GrabResult;
using testing::realtime_ns;

using ::testing::HasSubstr;
using testing::kSanitized;
using testing::kSanitizedRateHz;
using ::testing::ThrowsMessage;
const std::string kConfig = testing::live_rig_config("simcam");

// Host time on every camera (as Aravis' fake camera stamps): the tests that judge the frames'
// grid with a plain GigE Vision client, which has no mapping of the cameras' own clocks.
std::vector<std::pair<int, CameraClock>> host_clocks(const Rig& rig) {
  std::vector<std::pair<int, CameraClock>> clocks;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    CameraClock h;
    h.host = true;
    clocks.push_back({static_cast<int>(c), h});
  }
  return clocks;
}
// Frame period of the rig under test, and a frame count for a window of `seconds`.
constexpr int64_t kPeriodNs = kSanitized ? 1'000'000'000 / kSanitizedRateHz : 10'000'000;
constexpr size_t frames_in(double seconds) {
  return static_cast<size_t>(seconds * 1e9 / static_cast<double>(kPeriodNs));
}

void sleep_until_realtime(int64_t t_ns) {
  const int64_t d = t_ns - realtime_ns();
  if (d > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(d));
}

int count_tasks() {
  int n = 0;
  DIR* d = opendir("/proc/self/task");
  while (dirent* e = readdir(d))
    if (e->d_name[0] != '.') ++n;
  closedir(d);
  return n;
}

int count_sockets() {
  int n = 0;
  DIR* d = opendir("/proc/self/fd");
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    char target[256];
    const std::string link = std::string("/proc/self/fd/") + e->d_name;
    const ssize_t len = readlink(link.c_str(), target, sizeof target - 1);
    if (len > 0 && std::string(target, static_cast<size_t>(len)).rfind("socket:", 0) == 0) ++n;
  }
  closedir(d);
  return n;
}

// A child process with its stdout on a pipe; stderr stays the test's (status lines in the log).
class Child {
 public:
  explicit Child(const std::vector<std::string>& args) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    out_ = fds[0];
  }
  ~Child() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  bool ok() const { return pid_ > 0; }

  // One line of the child's stdout, or empty after timeout / EOF.
  std::string read_line(double timeout_s) {
    const int64_t until = realtime_ns() + static_cast<int64_t>(timeout_s * 1e9);
    for (;;) {
      if (const size_t nl = buffer_.find('\n'); nl != std::string::npos) {
        std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        return line;
      }
      const int64_t left_ms = (until - realtime_ns()) / 1'000'000;
      if (left_ms <= 0) return {};
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left_ms)) <= 0) continue;
      char chunk[4096];
      const ssize_t n = read(out_, chunk, sizeof chunk);
      if (n <= 0) return {};
      buffer_.append(chunk, static_cast<size_t>(n));
    }
  }

  // Exit status (or -signal), waiting at most timeout_s; INT32_MIN on timeout.
  int wait(double timeout_s) {
    const int64_t until = realtime_ns() + static_cast<int64_t>(timeout_s * 1e9);
    while (realtime_ns() < until) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        reaped_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return INT32_MIN;
  }
  void signal(int sig) { kill(pid_, sig); }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  bool reaped_ = false;
  std::string buffer_;
};

struct OriginLine {
  bool ok = false;
  int64_t origin_ns = 0, period_ns = 0, exposure_ns = 0;
  uint64_t seed = 0;
  std::string trajectory;
};

OriginLine parse_origin_line(const std::string& line) {
  OriginLine o;
  std::istringstream in(line);
  std::string word;
  in >> word;
  if (word != "sim") return o;
  int fields = 0;
  while (in >> word) {
    const size_t eq = word.find('=');
    if (eq == std::string::npos) continue;
    const std::string key = word.substr(0, eq), value = word.substr(eq + 1);
    if (key == "origin_ns") o.origin_ns = std::stoll(value), ++fields;
    if (key == "period_ns") o.period_ns = std::stoll(value), ++fields;
    if (key == "exposure_ns") o.exposure_ns = std::stoll(value), ++fields;
    if (key == "seed") o.seed = std::stoull(value), ++fields;
    if (key == "trajectory") o.trajectory = value, ++fields;
  }
  o.ok = fields == 5;
  return o;
}

// Subscribes to the truth channel over real multicast and keeps every message.
class TruthListener {
 public:
  TruthListener(const std::string& url, const std::string& channel) : lcm_(url) {
    if (!lcm_.good()) return;
    lcm_.subscribe(channel, &TruthListener::on_message, this);
    thread_ = std::thread([this] {
      while (!stop_.load()) lcm_.handleTimeout(50);
    });
  }
  ~TruthListener() { stop(); }
  bool good() { return lcm_.good(); }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  std::vector<planepose::truth_t> messages() {
    std::lock_guard<std::mutex> lock(mu_);
    return messages_;
  }

 private:
  void on_message(const lcm::ReceiveBuffer*, const std::string&, const planepose::truth_t* m) {
    std::lock_guard<std::mutex> lock(mu_);
    messages_.push_back(*m);
  }
  lcm::LCM lcm_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::mutex mu_;
  std::vector<planepose::truth_t> messages_;
};

// One grab of every camera of the rig at once, and the instants it is judged on.
struct GrabRun {
  bool packet_socket = false;
  std::vector<GrabResult> cameras;
  int64_t k0 = 0, k1 = 0;  // instants [k0, k1)
};

int64_t ceil_div(int64_t a, int64_t b) {
  return a >= 0 ? (a + b - 1) / b : -((-a) / b);
}

GrabRun grab_all(const Config& config, bool packet_socket, int64_t origin, int64_t period,
                 double seconds, int keep) {
  GrabRun run;
  run.packet_socket = packet_socket;
  const size_t n = config.rig.cameras.size();
  std::vector<std::atomic<bool>> started(n);
  std::atomic<int64_t> stop_at{INT64_MAX};
  run.cameras.resize(n);
  std::vector<std::thread> threads;
  for (size_t c = 0; c < n; ++c) {
    GrabOptions o;
    o.address = config.rig.cameras[c].address;
    o.packet_socket = packet_socket;
    o.packet_size = config.rig.cameras[c].packet_size;
    o.buffers = config.rig.cameras[c].buffers;
    o.keep = keep;
    threads.emplace_back([&, c, o] { run.cameras[c] = testing::grab(o, &started[c], &stop_at); });
  }
  const int64_t give_up = realtime_ns() + 20'000'000'000;
  while (realtime_ns() < give_up &&
         !std::all_of(started.begin(), started.end(), [](auto& s) { return s.load(); }))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  // Judge whole instants from 0.3 s after the later AcquisitionStart: the first frames of a
  // stream come ~0.1 s after it, off the grid by design of the fake camera.
  const int64_t t0 = realtime_ns() + 300'000'000;
  run.k0 = ceil_div(t0 - origin, period);
  run.k1 = run.k0 + static_cast<int64_t>(std::llround(seconds * 1e9 / static_cast<double>(period)));
  stop_at.store(origin + run.k1 * period + 300'000'000);
  for (std::thread& t : threads) t.join();
  return run;
}

// Re-renders every grabbed frame of the run with `renderer` and counts the frames whose bytes
// differ; the frames with a full copy are compared byte for byte, the others by digest.
struct RenderCheck {
  int64_t compared = 0, full = 0, different = 0;
  std::string first_difference;
};

RenderCheck check_renders(Renderer& renderer, const Rig& rig, int camera, const GrabResult& g,
                          const PoseFunction& pose) {
  RenderCheck r;
  const Camera& cam = rig.cameras[static_cast<size_t>(camera)];
  const int bpp = bytes_per_pixel(cam.pixel_format);
  std::vector<uint8_t> image(static_cast<size_t>(cam.model.width) * cam.model.height * bpp);
  const ImageView view{image.data(), cam.model.width, cam.model.height,
                       static_cast<std::ptrdiff_t>(cam.model.width) * bpp, cam.pixel_format};
  for (const GrabbedFrame& f : g.frames) {
    renderer.render(camera, f.timestamp_ns, pose, view);
    ++r.compared;
    bool same = testing::digest(image.data(), image.size()) == f.digest;
    if (!f.bytes.empty()) {
      ++r.full;
      same = same && f.bytes.size() == image.size() &&
             std::memcmp(f.bytes.data(), image.data(), image.size()) == 0;
    }
    if (!same) {
      ++r.different;
      if (r.first_difference.empty())
        r.first_difference = cam.id + " frame at " + std::to_string(f.timestamp_ns) + " ns";
    }
  }
  return r;
}

// "cam 0: 120-131 140" style list of the instants of [k0, k1) a camera did not deliver.
std::string missing_ranges(const std::vector<std::set<int64_t>>& seen, int64_t k0, int64_t k1) {
  std::ostringstream o;
  for (size_t c = 0; c < seen.size(); ++c) {
    o << " camera " << c << ":";
    for (int64_t k = k0; k < k1; ++k) {
      if (seen[c].count(k)) continue;
      int64_t e = k;
      while (e + 1 < k1 && !seen[c].count(e + 1)) ++e;
      o << " " << k;
      if (e > k) o << "-" << e;
      k = e;
    }
  }
  return o.str();
}

TEST(SimAcceptance, BothCamerasServeTheRenderedFramesOnOneGridWithTruthPerInstant) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  ASSERT_EQ(config.rig.cameras.size(), 2u);
  const uint64_t seed = 7;
  const std::string trajectory_name = "paper-5.2";

  TruthListener truth(config.lcm.url, config.lcm.truth_channel);
  ASSERT_TRUE(truth.good()) << "LCM " << config.lcm.url << " (multicast route in the namespace?)";
  // --duration bounds the run should the test die; the test ends it with SIGTERM.
  const std::string csv_path = testing::scratch_path("truth.csv");
  Child sim({PLANEPOSE_BINARY, "sim", "--config", kConfig, "--duration", "60", "--seed",
             std::to_string(seed), "--trajectory", trajectory_name, "--truth-csv", csv_path,
             "--camera-clock", "cam1:host", "--camera-clock", "cam2:host"});
  ASSERT_TRUE(sim.ok());
  const OriginLine origin = parse_origin_line(sim.read_line(30.0));
  ASSERT_TRUE(origin.ok) << "planepose sim printed no origin line";
  EXPECT_EQ(origin.period_ns, kPeriodNs);
  EXPECT_EQ(origin.exposure_ns, 5'000'000);
  EXPECT_EQ(origin.seed, seed);
  EXPECT_EQ(origin.trajectory, trajectory_name);

  // docs/network.md: test the stream both with plain UDP sockets and with the packet socket.
  std::vector<GrabRun> runs;
  for (bool packet_socket : {false, true})
    runs.push_back(grab_all(config, packet_socket, origin.origin_ns, origin.period_ns, 3.0, 12));

  const int64_t t_term = realtime_ns();
  sim.signal(SIGTERM);
  const int status = sim.wait(10.0);
  const double stop_s = static_cast<double>(realtime_ns() - t_term) / 1e9;
  EXPECT_EQ(status, 0) << "planepose sim exit status after SIGTERM";
  EXPECT_LT(stop_s, 3.0) << "planepose sim took that long to stop on SIGTERM";
  truth.stop();

  // Truth: exactly one message per instant, each with the instant's time and pose.
  const std::vector<planepose::truth_t> messages = truth.messages();
  std::map<int64_t, int> per_seq;
  const Trajectory trajectory = *Trajectory::named(trajectory_name);
  int64_t bad_fields = 0;
  for (const planepose::truth_t& m : messages) {
    ++per_seq[m.seq];
    const int64_t mid = origin.origin_ns + m.seq * origin.period_ns + origin.exposure_ns / 2;
    const Rigid3 want =
        trajectory.ground_from_body(static_cast<double>(mid - origin.origin_ns) * 1e-9);
    const Quat q = want.quaternion();
    const double err =
        std::max({std::abs(m.position_mm[0] - want.translation.x()),
                  std::abs(m.position_mm[1] - want.translation.y()),
                  std::abs(m.position_mm[2] - want.translation.z()),
                  std::abs(m.orientation[0] - q.w()), std::abs(m.orientation[1] - q.x()),
                  std::abs(m.orientation[2] - q.y()), std::abs(m.orientation[3] - q.z())});
    if (m.timestamp_ns != mid || m.utime != mid / 1000 || err > 1e-9) ++bad_fields;
  }
  EXPECT_EQ(bad_fields, 0) << "truth messages whose time or pose is not their instant's";
  for (const auto& [seq, n] : per_seq)
    EXPECT_EQ(n, 1) << "truth seq " << seq << " published " << n << " times";

  // The CSV holds the same truth, in the truth.csv layout that --trajectory reads back.
  {
    std::ifstream in(csv_path);
    std::stringstream text;
    text << in.rdbuf();
    std::remove(csv_path.c_str());
    std::istringstream lines(text.str());
    std::string line;
    std::getline(lines, line);
    EXPECT_EQ(line, "seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz");
    std::map<int64_t, int64_t> csv_time;
    while (std::getline(lines, line)) {
      long long seq = 0, ts = 0;
      ASSERT_EQ(std::sscanf(line.c_str(), "%lld,%lld,", &seq, &ts), 2) << line;
      csv_time[seq] = ts;
    }
    EXPECT_GE(csv_time.size(), per_seq.size());
    for (const planepose::truth_t& m : messages) {
      const auto it = csv_time.find(m.seq);
      ASSERT_NE(it, csv_time.end()) << "truth seq " << m.seq << " missing from " << csv_path;
      EXPECT_EQ(it->second, m.timestamp_ns);
    }
    EXPECT_NO_THROW(Trajectory::from_csv(text.str(), csv_path));
  }

  Renderer renderer(config.rig, config.simulation.render_options(), seed);
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(
        config.rig, trajectory.ground_from_body(static_cast<double>(t - origin.origin_ns) * 1e-9));
  };

  // And `planepose render` itself, given the sim's time origin and the instant, writes the same
  // image files: one instant that every camera delivered in full is rendered and compared.
  {
    const GrabRun& run = runs.front();
    std::map<int64_t, std::vector<const GrabbedFrame*>> full;
    for (const GrabResult& g : run.cameras)
      for (const GrabbedFrame& f : g.frames)
        if (!f.bytes.empty()) full[f.timestamp_ns].push_back(&f);
    const auto it = std::find_if(full.begin(), full.end(), [&](const auto& e) {
      return e.second.size() == config.rig.cameras.size();
    });
    ASSERT_NE(it, full.end()) << "no instant with a full copy from every camera";
    const std::string dir = testing::scratch_path("render");
    std::filesystem::remove_all(dir);
    char start[64];
    std::snprintf(start, sizeof start, "%.9f",
                  static_cast<double>(it->first - origin.origin_ns) * 1e-9);
    Child render({PLANEPOSE_BINARY, "render", "--config", kConfig, "--out", dir, "--frames", "1",
                  "--seed", std::to_string(seed), "--trajectory", trajectory_name, "--time-origin",
                  std::to_string(origin.origin_ns), "--start", start});
    ASSERT_TRUE(render.ok());
    ASSERT_EQ(render.wait(60.0), 0) << "planepose render failed";
    const ImageFolder folder = ImageFolder::open(dir);
    ASSERT_EQ(folder.frames.size(), config.rig.cameras.size());
    for (const FrameRecord& rec : folder.frames) {
      EXPECT_EQ(rec.timestamp_ns, it->first);
      size_t c = 0;
      while (c < config.rig.cameras.size() && config.rig.cameras[c].id != rec.camera) ++c;
      ASSERT_LT(c, config.rig.cameras.size()) << rec.camera;
      const GrabbedFrame* grabbed = nullptr;
      for (const GrabbedFrame& f : run.cameras[c].frames)
        if (f.timestamp_ns == it->first) grabbed = &f;
      ASSERT_NE(grabbed, nullptr);
      const Image image = folder.load(rec);
      EXPECT_TRUE(image.data == grabbed->bytes)
          << rec.camera << ": planepose render's " << rec.file << " differs from the frame "
          << it->first << " that planepose sim served";
    }
    std::filesystem::remove_all(dir);
  }

  for (const GrabRun& run : runs) {
    SCOPED_TRACE(run.packet_socket ? "packet socket" : "UDP sockets (packet socket disabled)");
    const int64_t instants = run.k1 - run.k0;
    std::vector<std::set<int64_t>> seen(run.cameras.size());
    for (size_t c = 0; c < run.cameras.size(); ++c) {
      const GrabResult& g = run.cameras[c];
      ASSERT_TRUE(g.error.empty()) << config.rig.cameras[c].id << ": " << g.error;
      std::printf(
          "%s %s: %zu frames, completed %llu, failures %llu, underruns %llu, missing "
          "packets %llu, resent %llu, packet sockets %d\n",
          run.packet_socket ? "packet-socket" : "udp", config.rig.cameras[c].id.c_str(),
          g.frames.size(), static_cast<unsigned long long>(g.completed),
          static_cast<unsigned long long>(g.failures), static_cast<unsigned long long>(g.underruns),
          static_cast<unsigned long long>(g.missing_packets),
          static_cast<unsigned long long>(g.resent), g.packet_sockets_seen);
      if (run.packet_socket)
        EXPECT_GT(g.packet_sockets_seen, 0) << "the stream did not use a packet socket";
      else
        EXPECT_EQ(g.packet_sockets_seen, 0) << "a packet socket was open although disabled";
      int64_t off_grid = 0, bad_id = 0;
      for (const GrabbedFrame& f : g.frames) {
        const int64_t d = f.timestamp_ns - origin.origin_ns;
        if (d % origin.period_ns != 0) {
          ++off_grid;
          continue;
        }
        const int64_t k = d / origin.period_ns;
        if (f.frame_id != static_cast<uint64_t>(k % 65535 + 1)) ++bad_id;
        EXPECT_TRUE(seen[c].insert(k).second) << "instant " << k << " delivered twice";
      }
      EXPECT_EQ(off_grid, 0) << "frames whose timestamp is not on the grid";
      EXPECT_EQ(bad_id, 0) << "frames whose frame id is not their instant's";
    }
    // Both cameras for >= 99% of the instants, with the same timestamp (the grid instant).
    int64_t both = 0, truth_ok = 0;
    for (int64_t k = run.k0; k < run.k1; ++k) {
      bool all = true;
      for (const auto& s : seen) all = all && s.count(k) > 0;
      both += all;
      const auto it = per_seq.find(k);
      truth_ok += it != per_seq.end() && it->second == 1;
    }
    std::printf("instants %lld..%lld: %lld of %lld from every camera, truth for %lld\n",
                static_cast<long long>(run.k0), static_cast<long long>(run.k1),
                static_cast<long long>(both), static_cast<long long>(instants),
                static_cast<long long>(truth_ok));
    // Completeness is a real-time figure: the Release build holds it at the rig's 100 Hz. A
    // sanitized client can stall for seconds (seen: 45 instants without a free buffer), which
    // says nothing about the simulator, so there the test requires complete instants to check
    // bytes, timestamps and truth on, and reports the share.
    if (kSanitized) {
      EXPECT_GT(both, 0) << "no instant arrived from every camera; missing: "
                         << missing_ranges(seen, run.k0, run.k1);
    } else {
      EXPECT_GE(both * 100, instants * 99)
          << both << " of " << instants
          << " instants complete; missing: " << missing_ranges(seen, run.k0, run.k1);
    }
    EXPECT_EQ(truth_ok, instants) << "instants without exactly one truth message";

    // Every frame equals the renderer's output for its instant and the seed, byte for byte.
    std::vector<RenderCheck> checks(run.cameras.size());
    std::vector<std::thread> workers;
    for (size_t c = 0; c < run.cameras.size(); ++c)
      workers.emplace_back([&, c] {
        checks[c] = check_renders(renderer, config.rig, static_cast<int>(c), run.cameras[c], pose);
      });
    for (std::thread& w : workers) w.join();
    for (size_t c = 0; c < checks.size(); ++c) {
      EXPECT_GT(checks[c].full, 0);
      EXPECT_EQ(checks[c].different, 0)
          << checks[c].different << " of " << checks[c].compared
          << " frames differ from the render, first: " << checks[c].first_difference;
    }
  }
}

// A client grabbing in its own process: the child of CleanStop (whose threads and sockets must
// not count against the simulator's) and the client of tests/simcam/measure-cpu.
int grab_child(const std::string& address, double seconds) {
  std::atomic<int64_t> stop_at{realtime_ns() + static_cast<int64_t>(seconds * 1e9)};
  GrabOptions o;
  o.address = address;
  o.digests = false;
  const GrabResult g = testing::grab(o, nullptr, &stop_at);
  const double span_s =
      g.frames.size() > 1
          ? static_cast<double>(g.frames.back().timestamp_ns - g.frames.front().timestamp_ns) / 1e9
          : 0.0;
  std::printf(
      "grab-child %s: %zu complete frames, timestamps spanning %.3f s, %llu failed, %llu "
      "underruns, %llu missing packets%s%s\n",
      address.c_str(), g.frames.size(), span_s, static_cast<unsigned long long>(g.failures),
      static_cast<unsigned long long>(g.underruns),
      static_cast<unsigned long long>(g.missing_packets), g.error.empty() ? "" : "; ",
      g.error.c_str());
  std::fflush(stdout);
  return g.error.empty() && !g.frames.empty() ? 0 : 1;
}

TEST(SimCleanStop, StopWhileStreamingLeavesNoThreadsOrSockets) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  SimOptions o;
  o.seed = 2;
  // ThreadSanitizer starts a background thread of its own with the process' first
  // pthread_create: start it before counting.
  std::thread([] {}).join();
  const int tasks0 = count_tasks(), sockets0 = count_sockets();
  {
    Simulator sim(config.rig, config.simulation.render_options(), o);
    sim.start();
    // One Aravis thread per camera, the control, the waker and the latch thread; GVCP, GVSP
    // and discovery sockets, and the latch thread's packet socket.
    EXPECT_EQ(count_tasks(), tasks0 + static_cast<int>(config.rig.cameras.size()) + 3);
    EXPECT_GE(count_sockets(), sockets0 + 2 * static_cast<int>(config.rig.cameras.size()));

    Child client({"/proc/self/exe", "--grab-child", config.rig.cameras[0].address, "3"});
    ASSERT_TRUE(client.ok());
    const int64_t give_up = realtime_ns() + 15'000'000'000;
    while (sim.stats()[0].frames < 30 && realtime_ns() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_GE(sim.stats()[0].frames, 30) << "the client never streamed";

    const auto t0 = std::chrono::steady_clock::now();
    sim.stop();
    const double stop_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(stop_s, 1.0) << "stop() took that long while a client was streaming";
    EXPECT_EQ(count_tasks(), tasks0) << "threads left after stop()";
    EXPECT_EQ(count_sockets(), sockets0) << "sockets left after stop()";
    sim.stop();  // idempotent
    // The client would now spend seconds in GVCP timeouts towards the vanished camera; it has
    // done its part (the frames counted above).
  }
  EXPECT_EQ(count_tasks(), tasks0);
  EXPECT_EQ(count_sockets(), sockets0);
}

TEST(SimStart, RefusesAnAddressNoInterfaceHasAndATakenPort) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  rig.cameras[0].address = "127.0.0.9";
  {
    Simulator sim(rig, config.simulation.render_options(), SimOptions{});
    EXPECT_THAT([&] { sim.start(); }, ThrowsMessage<std::runtime_error>(HasSubstr("127.0.0.9")))
        << "started a camera on 127.0.0.9";
  }
  rig.cameras[0].address = "127.0.0.1";
  Simulator a(rig, config.simulation.render_options(), SimOptions{});
  a.start();
  Simulator b(rig, config.simulation.render_options(), SimOptions{});
  EXPECT_THAT([&] { b.start(); }, ThrowsMessage<std::runtime_error>(HasSubstr("not free")))
      << "two fake cameras on one GVCP port";
}

TEST(SimFaults, FreezeRepeatsOneImageAndPauseUnplugsTheCameraForItsWindow) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  SimOptions o;
  o.seed = 3;
  o.clocks = host_clocks(config.rig);
  o.freezes.push_back({0, 1.0, 0.6});  // cam1 from 1.0 s to 1.6 s
  o.pauses.push_back({1, 1.0, 1.5});   // cam2 unplugged from 1.0 s to 2.5 s
  Simulator sim(config.rig, config.simulation.render_options(), o);
  sim.start();
  const int64_t origin = sim.origin_ns(), period = sim.period_ns();
  const std::string cam2 = config.rig.cameras[1].address;

  std::atomic<int64_t> stop_at{origin + 2'000'000'000};
  GrabOptions g1;
  g1.address = config.rig.cameras[0].address;
  GrabResult cam1;
  std::thread grabber([&] { cam1 = testing::grab(g1, nullptr, &stop_at); });

  sleep_until_realtime(origin + 500'000'000);
  EXPECT_TRUE(testing::gvcp_answers(cam2, 300)) << "cam2 silent before its pause";
  for (const int64_t t : std::vector<int64_t>{1'200'000'000, 1'800'000'000, 2'300'000'000}) {
    sleep_until_realtime(origin + t);
    EXPECT_TRUE(sim.stats()[1].paused);
    EXPECT_FALSE(testing::gvcp_answers(cam2, 150)) << "cam2 answered during its pause";
  }
  grabber.join();
  // Back, powered up afresh: a client reconnects and streams on the grid again.
  sleep_until_realtime(origin + 2'600'000'000);
  EXPECT_FALSE(sim.stats()[1].paused);
  EXPECT_EQ(sim.stats()[1].restarts, 1);
  EXPECT_TRUE(testing::gvcp_answers(cam2, 300)) << "cam2 silent after its pause";
  std::atomic<int64_t> stop2{realtime_ns() + 1'000'000'000};
  GrabOptions g2;
  g2.address = cam2;
  const GrabResult after_pause = testing::grab(g2, nullptr, &stop2);
  EXPECT_TRUE(after_pause.error.empty()) << after_pause.error;
  EXPECT_GE(after_pause.frames.size(), frames_in(0.3));
  for (const GrabbedFrame& f : after_pause.frames) EXPECT_EQ((f.timestamp_ns - origin) % period, 0);
  EXPECT_TRUE(sim.error().empty()) << sim.error();
  sim.stop();

  ASSERT_TRUE(cam1.error.empty()) << cam1.error;
  const int64_t f0 = origin + 1'000'000'000, f1 = origin + 1'600'000'000;
  std::vector<const GrabbedFrame*> in, before, after;
  int64_t last_ts = 0;
  for (const GrabbedFrame& f : cam1.frames) {
    EXPECT_GT(f.timestamp_ns, last_ts) << "timestamps must keep advancing";
    EXPECT_EQ((f.timestamp_ns - origin) % period, 0);
    last_ts = f.timestamp_ns;
    (f.timestamp_ns < f0 ? before : f.timestamp_ns < f1 ? in : after).push_back(&f);
  }
  ASSERT_GE(in.size(), frames_in(0.3)) << "too few frames during the freeze";
  ASSERT_FALSE(before.empty());
  ASSERT_FALSE(after.empty());
  for (const GrabbedFrame* f : in)
    EXPECT_EQ(f->digest, in.front()->digest) << "a frozen frame changed";
  EXPECT_NE(before.back()->digest, in.front()->digest);
  EXPECT_NE(after.front()->digest, in.front()->digest);
  for (size_t i = 1; i < before.size(); ++i) EXPECT_NE(before[i]->digest, before[i - 1]->digest);
  EXPECT_GE(sim.stats()[0].frozen, static_cast<int64_t>(in.size()) - 1);
}

// A camera's thread that did not run for a while (a hypervisor that stopped its vCPU) sends
// the frames it owes when it runs again, each stamped and rendered for its own instant: the
// client sees every instant once, some late, none skipped.
TEST(SimFaults, AHeldCameraSendsTheFramesItOwesLateEachForItsOwnInstant) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  SimOptions o;
  o.seed = 5;
  o.clocks = host_clocks(rig);
  constexpr double kHoldStartS = 1.0, kHoldS = 0.25;
  o.holds.push_back({0, kHoldStartS, kHoldS});
  Simulator sim(rig, config.simulation.render_options(), o);
  sim.start();
  const int64_t origin = sim.origin_ns(), period = sim.period_ns();
  std::atomic<int64_t> stop_at{origin + 2'000'000'000};
  GrabOptions g;
  g.address = rig.cameras[0].address;
  const GrabResult r = testing::grab(g, nullptr, &stop_at);
  const SimCameraStats st = sim.stats()[0];
  EXPECT_TRUE(sim.error().empty()) << sim.error();
  sim.stop();
  ASSERT_TRUE(r.error.empty()) << r.error;

  std::set<int64_t> seen;
  for (const GrabbedFrame& f : r.frames) {
    ASSERT_EQ((f.timestamp_ns - origin) % period, 0) << "a frame off the grid";
    EXPECT_TRUE(seen.insert((f.timestamp_ns - origin) / period).second)
        << "instant " << (f.timestamp_ns - origin) / period << " sent twice";
  }
  // Every instant from well after the start to well before the end, the held ones included.
  const int64_t k0 = 300'000'000 / period, k1 = 1'900'000'000 / period;
  std::vector<int64_t> missing;
  for (int64_t k = k0; k < k1; ++k)
    if (seen.count(k) == 0) missing.push_back(k);
  const int64_t held = std::llround(kHoldS * 1e9) / period;
  std::printf("held %.2f s from %.1f s: %zu frames, late %lld (max %.1f ms), skipped %lld\n",
              kHoldS, kHoldStartS, r.frames.size(), static_cast<long long>(st.late),
              static_cast<double>(st.late_max_ns) / 1e6, static_cast<long long>(st.skipped));
  EXPECT_TRUE(missing.empty()) << missing.size() << " instants missing, the first "
                               << missing.front();
  EXPECT_GE(st.late, held) << "the held instants' frames were not sent late";
  EXPECT_GE(st.late_max_ns, std::llround(kHoldS * 1e9) - 2 * period);
  EXPECT_EQ(st.skipped, 0);

  // The late frames are their own instants' images, byte for byte (digest).
  Renderer renderer(rig, config.simulation.render_options(), o.seed);
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(rig,
                           o.trajectory.ground_from_body(static_cast<double>(t - origin) * 1e-9));
  };
  GrabResult held_frames;
  const int64_t h0 = origin + std::llround(kHoldStartS * 1e9);
  for (const GrabbedFrame& f : r.frames)
    if (f.timestamp_ns >= h0 - period && f.timestamp_ns < h0 + std::llround(kHoldS * 1e9) + period)
      held_frames.frames.push_back(f);
  ASSERT_GE(static_cast<int64_t>(held_frames.frames.size()), held);
  const RenderCheck check = check_renders(renderer, rig, 0, held_frames, pose);
  EXPECT_EQ(check.different, 0) << check.first_difference;
}

TEST(SimFaults, LostPacketsLoseFrames) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  SimOptions o;
  o.lost_packets_permil = 5;  // 1 - 0.995^166 packets: ~57% of the frames lose one
  Simulator sim(rig, config.simulation.render_options(), o);
  sim.start();
  // 3.5 s: the lost packets are random (not seeded), and the sanitized builds' 20 Hz gives only
  // ~35 frames in 1.8 s, too few for the two counts below to be safe from chance.
  std::atomic<int64_t> stop_at{sim.origin_ns() + 3'500'000'000};
  GrabOptions g;
  g.address = rig.cameras[0].address;
  const GrabResult r = testing::grab(g, nullptr, &stop_at);
  sim.stop();
  ASSERT_TRUE(r.error.empty()) << r.error;
  std::printf("lost 5 permil: completed %llu, failures %llu, missing packets %llu\n",
              static_cast<unsigned long long>(r.completed),
              static_cast<unsigned long long>(r.failures),
              static_cast<unsigned long long>(r.missing_packets));
  EXPECT_GE(r.failures, 10u);
  EXPECT_GE(r.completed, 10u);
  EXPECT_GT(r.missing_packets, 0u);
}

TEST(SimFaults, LoseDropsPacketsOnlyInsideItsWindow) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  SimOptions o;
  o.clocks = host_clocks(rig);
  // 50 permil of ~166 packets a frame: 1 - 0.95^166, every frame loses some, from 1 s to 2 s.
  o.losses.push_back({{0, 1.0, 1.0}, 50});
  Simulator sim(rig, config.simulation.render_options(), o);
  sim.start();
  const int64_t origin = sim.origin_ns();
  std::atomic<int64_t> stop_at{origin + 3'000'000'000};
  GrabOptions g;
  g.address = rig.cameras[0].address;
  g.digests = false;
  GrabResult r;
  std::thread grabber([&] { r = testing::grab(g, nullptr, &stop_at); });
  sleep_until_realtime(origin + 500'000'000);
  EXPECT_FALSE(sim.stats()[0].losing);
  sleep_until_realtime(origin + 1'500'000'000);
  EXPECT_TRUE(sim.stats()[0].losing);
  sleep_until_realtime(origin + 2'500'000'000);
  EXPECT_FALSE(sim.stats()[0].losing);
  grabber.join();
  sim.stop();
  ASSERT_TRUE(r.error.empty()) << r.error;
  // The window's edges are switched by the control thread within about a period: count with a
  // margin of 50 ms on each side.
  size_t before = 0, inside = 0, after = 0;
  for (const GrabbedFrame& f : r.frames) {
    const int64_t t = f.timestamp_ns - origin;
    before += t < 950'000'000;
    inside += t >= 1'050'000'000 && t < 1'950'000'000;
    after += t >= 2'050'000'000;
  }
  std::printf(
      "lose 50 permil from 1 s to 2 s: complete frames before %zu, inside %zu, after %zu; "
      "failures %llu, missing packets %llu\n",
      before, inside, after, static_cast<unsigned long long>(r.failures),
      static_cast<unsigned long long>(r.missing_packets));
  EXPECT_LE(inside, 2u);  // each frame survives with probability 0.95^166 = 0.0002
  EXPECT_GE(before, frames_in(0.3));
  EXPECT_GE(after, frames_in(0.6));
  EXPECT_GE(r.failures, frames_in(0.3));
  EXPECT_GT(r.missing_packets, 0u);
}

// A camera's own clock: its frames carry its counter, from its offset at the simulator's start
// and at its own rate, in ticks of its own frequency (bootstrap registers), as a real camera's.
TEST(SimClock, FramesCarryTheCamerasOwnCounterAtItsRateAndTickFrequency) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  SimOptions o;
  CameraClock clock;
  clock.offset_s = 500.5;
  clock.drift_ppm = 40;
  clock.tick_hz = 125'000'000;
  o.clocks = {{0, clock}};
  Simulator sim(rig, config.simulation.render_options(), o);
  sim.start();
  std::atomic<int64_t> stop_at{sim.origin_ns() + 1'500'000'000};
  GrabOptions g;
  g.address = rig.cameras[0].address;
  g.digests = false;
  const GrabResult r = testing::grab(g, nullptr, &stop_at);
  const int64_t period = sim.period_ns();
  sim.stop();
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_GE(r.frames.size(), frames_in(0.5));
  // Aravis converted the ticks with the camera's 125 MHz: camera seconds since its power-up.
  for (const GrabbedFrame& f : r.frames) {
    EXPECT_GT(f.timestamp_ns, 500'500'000'000);
    EXPECT_LT(f.timestamp_ns, 520'000'000'000);
  }
  // Between two frames: whole periods of the host's grid, 40 ppm longer on the camera's clock,
  // to the tick (8 ns) and the conversion's rounding.
  int checked = 0;
  for (size_t i = 1; i < r.frames.size(); ++i) {
    const int64_t d = r.frames[i].timestamp_ns - r.frames[i - 1].timestamp_ns;
    const double scaled = static_cast<double>(period) * (1 + 40e-6);
    const double n = std::round(static_cast<double>(d) / scaled);
    ASSERT_GE(n, 1.0);
    EXPECT_NEAR(static_cast<double>(d), n * scaled, 17.0) << "frames " << i - 1 << " and " << i;
    ++checked;
  }
  std::printf("camera clock 500.5 s, +40 ppm, 125 MHz: %d frame intervals on its rate\n", checked);
  EXPECT_EQ(sim.stats()[0].clock.tick_hz, 125'000'000u);
}

// A camera on a trigger line (the simulated pulse generator, SimOptions::trigger): set to
// another line it sends nothing; set to its line it exposes on every pulse that reaches it,
// stamped with that pulse's instant (the generator's clock: drift and jitter), and misses
// exactly the pulses --drop-trigger keeps from it, its frame counter not advancing for them;
// a TriggerSoftware is ignored while it listens to a line, and fires it once it listens to
// Software. Its GenICam description lists the lines a real camera has.
TEST(SimTrigger, ACameraExposesOnThePulsesOfItsLineOnlyAndMissesTheDroppedOnes) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  rig.cameras[0].trigger = TriggerMode::kLine0;
  SimOptions o;
  o.clocks = host_clocks(rig);  // frames stamped in host ns: the pulses' instants themselves
  o.trigger = TriggerPulses{.drift_ppm = 8.0, .jitter_us = 20.0};
  constexpr double kDropPermil = 100.0;
  o.drop_triggers = {{0, kDropPermil}};
  Simulator sim(rig, config.simulation.render_options(), o);
  sim.start();
  const int64_t origin = sim.origin_ns(), period = sim.period_ns();

  GError* error = nullptr;
  ArvCamera* probe = arv_camera_new(rig.cameras[0].address.c_str(), &error);
  ASSERT_NE(probe, nullptr) << (error != nullptr ? error->message : "");
  guint n = 0;
  const char** sources =
      arv_camera_dup_available_enumerations_as_strings(probe, "TriggerSource", &n, &error);
  ASSERT_EQ(error, nullptr) << error->message;
  std::vector<std::string> listed(sources, sources + n);
  g_free(sources);
  g_object_unref(probe);
  EXPECT_THAT(listed, ::testing::ElementsAre("Line0", "Line1", "Line2", "Line3", "Software"));

  // Set to Line1 (wired to nothing), then its own Line0, three software triggers there, then
  // Software and two software triggers.
  const int64_t t0 = realtime_ns();
  auto at = [&](double s) { return t0 + std::llround(s * 1e9); };
  GrabOptions g;
  g.address = rig.cameras[0].address;
  g.digests = false;
  // As the daemon chooses here (packet_socket auto, rmem_max below two frames): plain UDP
  // sockets lose the first frames while the fresh buffers fault in.
  g.packet_socket = true;
  g.before = {{0, "TriggerSelector", "FrameStart"},
              {0, "TriggerMode", "On"},
              {0, "TriggerSource", "Line1"}};
  g.steps = {{at(1.0), "TriggerSource", "Line0"},    {at(2.0), "TriggerSoftware", ""},
             {at(2.05), "TriggerSoftware", ""},      {at(2.1), "TriggerSoftware", ""},
             {at(2.6), "TriggerSource", "Software"}, {at(2.8), "TriggerSoftware", ""},
             {at(2.9), "TriggerSoftware", ""}};
  std::atomic<int64_t> stop_at{at(3.2)};
  const GrabResult r = testing::grab(g, nullptr, &stop_at);
  const std::vector<SimCameraStats> st = sim.stats();
  sim.stop();
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_EQ(r.steps_done_ns.size(), g.steps.size());
  const int64_t on_line = r.steps_done_ns[0], on_software = r.steps_done_ns[4];

  // Every frame: a pulse's instant (exactly: the stamp is the pulse, on a host clock) while on
  // Line0, a grid instant once on Software.
  const TriggerPulses pulses = *o.trigger;
  std::vector<int64_t> line_k;
  std::vector<uint64_t> line_ids;
  int software_frames = 0;
  std::string software_seen;  // when each came, after the switch and the triggers' writes
  for (const GrabbedFrame& f : r.frames) {
    ASSERT_GE(f.timestamp_ns, on_line - period) << "a frame while set to the unwired Line1";
    const int64_t k = (f.timestamp_ns - origin + period / 2) / period;
    if (f.timestamp_ns == pulses.at(origin, period, k, o.seed)) {
      ASSERT_LT(f.timestamp_ns, on_software + period) << "a pulse reached it on Software";
      line_k.push_back(k);
      line_ids.push_back(f.frame_id);
    } else {
      EXPECT_EQ(f.timestamp_ns, origin + k * period) << "neither a pulse nor a grid instant";
      EXPECT_GE(f.timestamp_ns, on_software - period);
      ++software_frames;
      software_seen += " frame " + std::to_string(f.frame_id) + " at " +
                       std::to_string((f.timestamp_ns - on_software) / 1000) + " us";
    }
  }
  ASSERT_GE(line_k.size(), frames_in(1.0));
  // Between its first and last frame on the line: a frame for every pulse not dropped, none for
  // a dropped one; its counter steps by one per frame exposed (a frame lost on the way, which
  // the stream counts as failed, would advance it too).
  int dropped = 0, lost = 0;
  size_t i = 0;
  for (int64_t k = line_k.front(); k <= line_k.back(); ++k) {
    const bool drop = trigger_dropped(o.seed, 0, k, kDropPermil);
    const bool got = i < line_k.size() && line_k[i] == k;
    if (drop) {
      ++dropped;
      EXPECT_FALSE(got) << "pulse " << k << " was dropped, yet exposed";
    } else if (!got) {
      ++lost;
      std::printf("pulse %lld (%+.3f s after the switch to Line0): no frame\n",
                  static_cast<long long>(k),
                  static_cast<double>(pulses.at(origin, period, k, o.seed) - on_line) / 1e9);
    }
    if (got) ++i;
  }
  EXPECT_LE(static_cast<uint64_t>(lost), r.failures + r.underruns)
      << "pulses not dropped without their frame";
  for (size_t j = 1; j < line_ids.size(); ++j) {
    uint64_t exposed = 0;  // pulses that reached it after the previous frame, up to this one
    for (int64_t k = line_k[j - 1] + 1; k <= line_k[j]; ++k)
      exposed += trigger_dropped(o.seed, 0, k, kDropPermil) ? 0 : 1;
    EXPECT_EQ(line_ids[j] - line_ids[j - 1], exposed)
        << "frame counter between pulses " << line_k[j - 1] << " and " << line_k[j];
  }
  EXPECT_GT(dropped, 0);
  EXPECT_EQ(st[0].software_ignored, 3);
  EXPECT_GE(st[0].pulses_dropped, dropped);
  EXPECT_EQ(software_frames, 2) << "after the switch to Software:" << software_seen
                                << "; its triggers written at "
                                << (r.steps_done_ns[5] - on_software) / 1000 << " and "
                                << (r.steps_done_ns[6] - on_software) / 1000 << " us";
  std::printf(
      "trigger line: %zu frames on pulses %lld..%lld, %d dropped, %d lost (stream failures "
      "%llu); %d software frames; "
      "%lld TriggerSoftware ignored on the line; %lld pulses overrun; generator %+.1f ppm, "
      "jitter %.0f us\n",
      line_k.size(), static_cast<long long>(line_k.front()), static_cast<long long>(line_k.back()),
      dropped, lost, static_cast<unsigned long long>(r.failures), software_frames,
      static_cast<long long>(st[0].software_ignored), static_cast<long long>(st[0].pulses_overrun),
      pulses.drift_ppm, pulses.jitter_us);
}

// A latch command that reaches the camera while its thread is busy (here held for 0.2 s, as a
// loaded host holds it) lands in its registers only when the thread is back: it is answered
// then, with the counter as it was when the command arrived, as a camera's firmware latches it.
TEST(SimClock, ALatchThatLandsLateIsAnsweredWithTheCounterAtItsArrival) {
  REQUIRE_NETNS();
  const Config config = load_config(kConfig);
  Rig rig = testing::first_camera_only(config.rig);
  SimOptions o;
  o.clocks = host_clocks(rig);
  constexpr double kHoldStartS = 1.0, kHoldS = 0.2;
  o.holds.push_back({0, kHoldStartS, kHoldS});
  Simulator sim(rig, config.simulation.render_options(), o);
  sim.start();
  const int64_t origin = sim.origin_ns();
  const int64_t h0 = origin + std::llround(kHoldStartS * 1e9);
  const int64_t h1 = h0 + std::llround(kHoldS * 1e9);
  std::atomic<int64_t> stop_at{origin + 1'800'000'000};
  GrabOptions g;
  g.address = rig.cameras[0].address;
  g.digests = false;
  // Before the hold, two in it (the second sent once the first is through, after the hold),
  // and after it.
  for (int64_t t = origin + 500'000'000; t < origin + 1'700'000'000; t += 50'000'000)
    g.latch_at_ns.push_back(t);
  g.latch_at_ns.push_back(h0 + 50'000'000);
  g.latch_at_ns.push_back(h0 + 100'000'000);
  std::sort(g.latch_at_ns.begin(), g.latch_at_ns.end());
  const GrabResult r = testing::grab(g, nullptr, &stop_at);
  const SimCameraStats st = sim.stats()[0];
  EXPECT_TRUE(sim.error().empty()) << sim.error();
  sim.stop();
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_GE(st.late_max_ns, std::llround(kHoldS * 1e9) - 2 * kPeriodNs) << "not held";
  int held = 0;
  int64_t longest_ns = 0;
  for (const GrabLatch& l : r.latches) {
    ASSERT_TRUE(l.error.empty()) << l.error;
    EXPECT_NE(l.answered_ns, 0) << "the latch sent " << (l.sent_ns - origin) / 1e6
                                << " ms after the origin was not answered";
    if (l.answered_ns == 0) continue;
    // The counter (the host's clock here) at the command's arrival: between its sending and its
    // acknowledgement, which came only once the held thread took the command.
    EXPECT_GE(l.camera_ns, l.sent_ns);
    EXPECT_LE(l.camera_ns, l.acked_ns);
    if (l.sent_ns >= h0 && l.sent_ns < h1) {
      ++held;
      longest_ns = std::max(longest_ns, l.acked_ns - l.sent_ns);
    }
  }
  std::printf(
      "%zu latches, %d sent while the camera was held, the longest of those waited "
      "%.1f ms for its acknowledgement; the simulator answered %lld\n",
      r.latches.size(), held, static_cast<double>(longest_ns) / 1e6,
      static_cast<long long>(st.latches));
  EXPECT_EQ(r.latches.size(), g.latch_at_ns.size());
  EXPECT_GE(held, 1);
  EXPECT_GE(longest_ns, h1 - (h0 + 50'000'000) - 2 * kPeriodNs)
      << "no latch waited for the held camera";
  EXPECT_EQ(st.latches, static_cast<int64_t>(r.latches.size()));
}

}  // namespace
}  // namespace planepose

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "--grab-child") == 0)
    return planepose::grab_child(argv[2], std::atof(argv[3]));
  return planepose::testing::run_tests_in_private_netns(argc, argv);
}
