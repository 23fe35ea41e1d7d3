// The simulated cameras: Aravis fake GigE Vision cameras whose fill-pattern callback renders the
// rig's frames on the common time grid (see simcam.hpp for the grid and the threads).
#include <arpa/inet.h>
#include <arv.h>
#include <linux/filter.h>
#include <linux/if_ether.h>
#include <linux/if_packet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "planepose/simcam.hpp"
#include "planepose/timebase.hpp"

namespace planepose {

namespace {

// GigE Vision bootstrap register SCPS0 (stream channel 0 packet size, in its low 16 bits): the
// fake camera sends GVSP packets of this size. Not in Aravis' public headers.
constexpr guint32 kRegStreamPacketSize = 0x0d04;
// A latch is answered (its bit cleared) this long after it reached the camera, at random.
constexpr int64_t kLatchAnswerMinNs = 200'000;
constexpr int64_t kLatchAnswerMaxNs = 4'000'000;
// How long after a latch command arrived its write may still land in the fake camera's register
// memory (see answer_latch): the client waits at most 50 ms past its acknowledgement.
constexpr int64_t kLatchWriteWaitNs = 1'000'000'000;
constexpr int64_t kLatchLookAgainNs = 100'000;
constexpr guint16 kGvcpPort = 3956;
// A free-running camera that fell behind its grid (its thread did not run: on a virtual machine
// the hypervisor stops whole vCPUs for 20-100 ms under load) sends the frames it owes, each for
// its own instant, as a camera whose exposures went on while the host stood still; at most this
// far back (older instants are counted as skipped), and this many times the rig rate meanwhile.
constexpr int64_t kMaxCatchUpNs = 500'000'000;
constexpr int kCatchUpSpeedUp = 5;
constexpr int64_t kRestartRetryNs = 1'000'000'000;
constexpr int kCameraRtPriority = 20;
// The wake-up datagram goes out this long after each grid instant (see run_waker).
constexpr int64_t kWakeDelayNs = 500'000;
// A triggered fake camera looks for a pending TriggerSoftware only at whole multiples of its
// trigger period since the epoch, and its register holds one trigger. At the rig's own period
// its ticks fall on the instants the host triggers at: a trigger that came just after a tick
// waited a whole period, and the next one landed on it, so one frame went for two instants
// (26 of 28 instants in a TSan run with no trigger missed). A real camera exposes within
// microseconds of a trigger: this one looks this many times a period, so that it fires within
// a tenth of a period, for the instant the trigger was sent at.
constexpr int kTriggerPollsPerPeriod = 10;

int64_t floor_div(int64_t a, int64_t b) {
  const int64_t q = a / b;
  return (a % b != 0 && (a < 0) != (b < 0)) ? q - 1 : q;
}

// Fault windows in ns from the origin, [begin, end), per camera, in start order.
std::vector<std::vector<std::pair<int64_t, int64_t>>> windows_ns(
    const std::vector<FaultWindow>& windows, size_t cameras) {
  std::vector<std::vector<std::pair<int64_t, int64_t>>> out(cameras);
  for (const FaultWindow& w : windows)
    out[static_cast<size_t>(w.camera)].push_back(
        {std::llround(w.start_s * 1e9), std::llround((w.start_s + w.length_s) * 1e9)});
  for (auto& v : out) std::sort(v.begin(), v.end());
  return out;
}

timespec to_timespec(int64_t ns) {
  return {static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
}

// Sleeps until CLOCK_REALTIME reaches `at_ns` (the grid's clock), through signals.
void sleep_until_realtime(int64_t at_ns) {
  const timespec ts = to_timespec(at_ns);
  while (clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// Marks the fake camera's buffer of the current acquisition (see fill()).
GQuark stream_quark() {
  static const GQuark q = g_quark_from_static_string("planepose-sim-stream");
  return q;
}

// GVSP block ids of GigE Vision 1.x are 16 bit and 0 is invalid: derive one from the instant,
// so that the frames of one instant share it too (pair them by timestamp all the same).
guint64 frame_id_of(int64_t k) {
  const int64_t m = ((k % 65535) + 65535) % 65535;
  return static_cast<guint64>(m + 1);
}

// The simulated cameras stand in for hardware, which never waits for a CPU: where the process
// may (root, CAP_SYS_NICE), their threads run SCHED_RR above the priority GigE Vision clients
// give their stream threads (10, arv-viewer's and arv-camera-test's), so that no client thread
// can hold a camera back for a round-robin slice (100 ms); else at nice -10, else as they are
// (the pipeline's raise_thread_priority, which says which it got).
ThreadPriority raise_camera_thread() {
  bool raised = false;
  const std::string got = raise_thread_priority(kCameraRtPriority, &raised);
  if (!raised) return ThreadPriority::kNormal;
  return got.rfind("SCHED_RR", 0) == 0 ? ThreadPriority::kRealtime : ThreadPriority::kHigh;
}

void atomic_max(std::atomic<int64_t>& a, int64_t v) {
  int64_t cur = a.load(std::memory_order_relaxed);
  while (v > cur && !a.compare_exchange_weak(cur, v, std::memory_order_relaxed)) {
  }
}

// The GVCP port of the camera at `address`.
sockaddr_in gvcp_address(const std::string& address) {
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(kGvcpPort);
  inet_pton(AF_INET, address.c_str(), &sa.sin_addr);
  return sa;
}

// The fake camera reports no bind failure (arv_gv_fake_camera_is_running() only says that the
// interface was found), so check beforehand that the GVCP port on the address is free.
std::string gvcp_port_problem(const std::string& address) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return std::string("cannot create a UDP socket: ") + std::strerror(errno);
  const sockaddr_in sa = gvcp_address(address);
  std::string problem;
  if (bind(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) != 0)
    problem = "GVCP port " + std::to_string(kGvcpPort) + " on " + address + " is not free (" +
              std::strerror(errno) + "; another planepose sim or arv-fake-gv-camera?)";
  close(fd);
  return problem;
}

// Writes registers of the fake camera at `address` with GVCP WRITEREG commands, one at a time,
// each acknowledged. Empty when all were, else what went wrong.
std::string write_registers_over_gvcp(const std::string& address,
                                      const std::vector<std::pair<guint32, guint32>>& registers) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return std::string("cannot create a UDP socket: ") + std::strerror(errno);
  const sockaddr_in sa = gvcp_address(address);
  std::string problem;
  if (connect(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) != 0)
    problem = std::string("cannot reach its GVCP port: ") + std::strerror(errno);
  uint16_t id = 0;
  for (const auto& [reg, value] : registers) {
    if (!problem.empty()) break;
    ++id;
    // WRITEREG_CMD: key 0x42, ack wanted, command 0x0082, 8 bytes, request id; address, value.
    uint8_t cmd[16] = {0x42,
                       0x01,
                       0x00,
                       0x82,
                       0x00,
                       0x08,
                       static_cast<uint8_t>(id >> 8),
                       static_cast<uint8_t>(id)};
    const uint32_t be[2] = {htonl(reg), htonl(value)};
    std::memcpy(cmd + 8, be, sizeof be);
    bool acked = false;
    // Loopback does not lose datagrams, but the camera's thread may be busy for a while.
    for (int attempt = 0; attempt < 5 && !acked; ++attempt) {
      if (send(fd, cmd, sizeof cmd, 0) != static_cast<ssize_t>(sizeof cmd)) break;
      pollfd pfd{fd, POLLIN, 0};
      while (!acked && poll(&pfd, 1, 200) > 0) {
        uint8_t ack[64];
        const ssize_t n = recv(fd, ack, sizeof ack, 0);
        // WRITEREG_ACK (0x0083) with our request id.
        acked = n >= 8 && ack[2] == 0x00 && ack[3] == 0x83 && ack[6] == cmd[6] && ack[7] == cmd[7];
      }
    }
    if (!acked) {
      char what[96];
      std::snprintf(what, sizeof what,
                    "it did not acknowledge the write of register 0x%04x over GVCP",
                    static_cast<unsigned>(reg));
      problem = what;
    }
  }
  close(fd);
  return problem;
}

}  // namespace

static void write_file(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  const bool ok = f != nullptr && std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (f != nullptr && std::fclose(f) != 0) f = nullptr;
  if (!ok || f == nullptr) {
    const std::string why = std::strerror(errno);
    std::remove(path.c_str());
    throw std::runtime_error("cannot write " + path + ": " + why);
  }
}

// The cameras' GenICam descriptions (sim_genicam_xml), in a folder of its own under $TMPDIR
// (made by the first call, with *dir empty; the second writes the description with the older
// PTP names beside it): the fake camera reads it from a file, at every creation (a pause's
// camera too).
static void write_genicam_xml(std::string* dir, std::string* path, bool legacy_ptp) {
  ArvFakeCamera* stock = arv_fake_camera_new("planepose");
  size_t size = 0;
  const char* text = arv_fake_camera_get_genicam_xml(stock, &size);
  const std::string xml =
      text == nullptr ? std::string() : sim_genicam_xml(std::string(text, size), legacy_ptp);
  g_object_unref(stock);
  if (xml.empty())
    throw std::runtime_error("the fake camera has no GenICam description to start from");
  if (!dir->empty()) {  // the folder of the other description
    *path = *dir + "/planepose-sim-camera-gev1588.xml";
    write_file(*path, xml);
    return;
  }
  const char* tmp = std::getenv("TMPDIR");
  std::string templ =
      std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/planepose-sim-XXXXXX";
  if (mkdtemp(templ.data()) == nullptr)
    throw std::runtime_error("cannot create a folder for the cameras' GenICam description in " +
                             templ.substr(0, templ.rfind('/')) + ": " + std::strerror(errno));
  *dir = templ;
  *path = templ + "/planepose-sim-camera.xml";
  try {
    write_file(*path, xml);
  } catch (...) {
    rmdir(dir->c_str());
    throw;
  }
}

static void remove_genicam_xml(std::string* dir, std::string* path, std::string* legacy_path) {
  for (std::string* p : {path, legacy_path}) {
    if (!p->empty()) std::remove(p->c_str());
    p->clear();
  }
  if (!dir->empty()) rmdir(dir->c_str());
  dir->clear();
}

struct CameraSlot {
  Simulator::Impl* sim = nullptr;
  int index = 0;
  ArvGvFakeCamera* gv = nullptr;  // start()/stop() and the control thread only
  // Its register memory, for the fill callback (set before the callback is installed).
  std::atomic<ArvFakeCamera*> fake{nullptr};

  // The camera's Aravis thread only (the fill-pattern callback).
  int64_t last_k = INT64_MIN;
  guint32 grid_period_us = 0;         // the frame period register while catching up; 0: not
  guint32 last_trigger_mode = 0;      // TriggerMode at the previous frame
  size_t holds_done = 0;              // --hold windows this thread has stood still for
  int freeze_window = -1;             // the window whose first image `frozen_image` holds
  std::vector<uint8_t> frozen_image;  // sized at start when the camera has freezes

  std::atomic<int64_t> frames{0}, frozen{0}, skipped{0}, bad_geometry{0};
  std::atomic<int64_t> late{0}, late_max_ns{0};
  std::atomic<int64_t> render_ns{0}, render_max_ns{0}, restarts{0};
  std::atomic<bool> paused{false};
  std::atomic<bool> losing{false};  // in a --lose window (set by the control thread)
  std::atomic<int64_t> unplugged_ns{0};
  std::atomic<int> priority{-1};  // ThreadPriority of its thread; -1 before its first frame

  // Its clock and the host time it counts from (the simulator's start, or the end of its latest
  // pause, when it powered up afresh): written by start() and the control thread while the
  // camera is down, under fake_mu for the latch thread.
  CameraClock clock;
  int64_t clock_start = 0;
  std::mt19937_64 stamp_noise{1};   // the camera's Aravis thread only (clock.jitter_ns)
  std::atomic<int64_t> latches{0};  // latches answered (the latch thread)
  // When a client enabled its PTP (the latch thread sees the register; 0: disabled), and which
  // names its GenICam description gives PTP (sim_legacy_ptp_names).
  std::atomic<int64_t> ptp_enabled_ns{0};
  bool legacy_ptp = false;
  // The trigger line: the pulses that reached the camera and it has not exposed yet, oldest
  // first (the waker thread, as pulse generator, adds; the camera's thread takes one per frame).
  // A real camera exposes on each pulse as it comes; the fake camera's one thread may still be
  // sending the previous frame on a loaded host, so a pulse waits here rather than being lost.
  static constexpr int kPulseQueue = 8;
  std::mutex pulse_mu;
  std::array<int64_t, kPulseQueue> pulse_queue{};
  int pulse_head = 0, pulse_count = 0;  // pulse_mu
  std::atomic<int64_t> pulses{0}, pulses_dropped{0}, software_ignored{0}, pulses_overrun{0};
  int64_t line_frames = 0;  // frames exposed on its line (its Aravis thread): the frame counter
  std::mutex fake_mu;       // the latch thread's use of `fake` against its destruction
};

struct Simulator::Impl {
  Rig rig;
  SimOptions options;
  Renderer renderer;
  int64_t period = 0;
  int64_t exposure = 0;
  int64_t origin = 0;
  // The pulse generator of a rig on trigger lines (all cameras on lines, or none).
  bool on_lines = false;
  TriggerPulses pulses;
  std::vector<double> drop_permil;  // per camera
  // The GenICam descriptions the cameras serve (start..stop): SFNC's PTP names, the older ones.
  std::string xml_dir, xml_path, xml_path_legacy;
  PoseFunction world_from_body_at;  // absolute ns -> world_from_body, time 0 at the origin
  std::vector<std::unique_ptr<CameraSlot>> slots;
  // Fault windows in ns from the origin, per camera: [begin, end). `hold_ns` in start order.
  std::vector<std::vector<std::pair<int64_t, int64_t>>> hold_ns;
  std::vector<std::vector<std::pair<int64_t, int64_t>>> freeze_ns;

  TruthSink sink;
  std::thread control;
  std::thread waker;
  std::atomic<bool> waker_stop{false};
  // The latch thread sees GVCP commands on a packet socket.
  int latch_fd = -1;
  std::thread latcher;
  std::mutex mu;
  std::condition_variable cv;
  bool stopping = false;  // guarded by mu
  // Pauses (--pause, Simulator::pause()) not yet taken by the control thread: absolute ns.
  struct PauseRequest {
    int camera;
    int64_t down_ns, up_ns;
  };
  std::vector<PauseRequest> pause_requests;  // guarded by mu
  std::vector<PauseRequest> pause_windows;   // every pause, --pause and pause(); guarded by mu
  bool control_started = false;              // guarded by mu
  bool started = false;
  std::atomic<bool> finished{false};
  std::atomic<int64_t> truth_count{0};
  mutable std::mutex error_mu;
  std::string error;

  Impl(const Rig& r, const RenderOptions& ro, SimOptions o)
      : rig(r), options(std::move(o)), renderer(r, ro, options.seed) {}

  void set_error(const std::string& e) {
    std::lock_guard<std::mutex> lock(error_mu);
    if (error.empty()) error = e;
  }

  static void fill_pattern(ArvBuffer* buffer, void* data, guint32 exposure_us, guint32 gain,
                           ArvPixelFormat format);
  void fill(CameraSlot& slot, ArvBuffer* buffer, guint32 exposure_us, ArvPixelFormat format);
  ArvGvFakeCamera* create_camera(int c);
  void destroy_camera(int c);
  void run_control();
  void run_waker();
  void run_latcher();
  // A latch taken, to be answered: its value, and when its bit is cleared.
  struct PendingLatch {
    bool active = false;
    uint64_t ticks = 0;
    int64_t arrived_ns = 0, answer_at_ns = 0;
  };
  // Answers it, or looks again later (false).
  bool answer_latch(CameraSlot& slot, PendingLatch* p);
  // The latch thread, every pass: camera c's PTP enable register read, and its data set (status,
  // offset from master) written: live for the older names, on a PtpDataSetLatch for SFNC's.
  void update_ptp(size_t c, bool latched, int64_t now, std::mt19937_64& rng);
  bool any_ptp_enabled() const {
    for (const auto& slot : slots)
      if (slot->ptp_enabled_ns.load(std::memory_order_relaxed) != 0) return true;
    return false;
  }
  void emit_truth(int64_t k, bool* sink_ok);
  // Instant k's exposure start: its pulse on a rig on trigger lines, else its grid instant.
  int64_t trigger_of(int64_t k) const {
    return on_lines ? pulses.at(origin, period, k, options.seed) : origin + k * period;
  }
  // On the latch thread: a client's TriggerSoftware reached camera c; passed on to the fake
  // camera's own trigger register only while its TriggerSource is Software, as a real camera
  // ignores a software trigger when set to a line.
  void software_trigger(size_t c);
  // On the waker thread: pulse k on every camera's line.
  void fire_pulse(int64_t k);
};

void Simulator::Impl::fill_pattern(ArvBuffer* buffer, void* data, guint32 exposure_us,
                                   guint32 /*gain: the rig's gain_db is rendered*/,
                                   ArvPixelFormat format) {
  auto* slot = static_cast<CameraSlot*>(data);
  slot->sim->fill(*slot, buffer, exposure_us, format);
}

void Simulator::Impl::fill(CameraSlot& slot, ArvBuffer* buffer, guint32 exposure_us,
                           ArvPixelFormat format) {
  // The Aravis thread is not ours to create; its first frame is the first chance.
  thread_local bool prioritized = false;
  if (!prioritized) {
    prioritized = true;
    slot.priority.store(static_cast<int>(raise_camera_thread()));
  }
  // --hold: the thread stands still until the window's end, once per window.
  const auto& holds = hold_ns[static_cast<size_t>(slot.index)];
  while (slot.holds_done < holds.size() && realtime_ns() - origin >= holds[slot.holds_done].first) {
    sleep_until_realtime(origin + holds[slot.holds_done++].second);
  }
  const auto t_begin = std::chrono::steady_clock::now();
  // Free-running, the fake camera wakes at (or just after) a whole multiple of its period since
  // the epoch; triggered, within a tenth of a period after the trigger (kTriggerPollsPerPeriod).
  // Either way the instant at or before now is the one it fires for, unless it owes frames (a
  // free-running camera that fell behind, below). The first free-running frame after
  // AcquisitionStart wakes off the grid and waits for the next instant; a triggered one is the
  // trigger's.
  guint32 trigger_mode = 0;
  ArvFakeCamera* const fake = slot.fake.load(std::memory_order_acquire);
  if (fake != nullptr)
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, &trigger_mode);
  // TriggerSource (FrameStart's, the simulator's register): LineN, or Software.
  guint32 source = kSimTriggerSourceSoftware;
  if (fake != nullptr && trigger_mode != 0)
    arv_fake_camera_read_register(fake, kSimTriggerSourceRegister, &source);
  const bool on_line = trigger_mode != 0 && source < kSimTriggerSourceSoftware;
  const int64_t k_now = floor_div(realtime_ns() - origin, period);
  // The fake camera gives every acquisition (AcquisitionStart, or the camera created afresh
  // after a pause) a new buffer: one without our mark starts a stream. So does a switch of
  // TriggerMode: the instants not triggered before it are not owed after it.
  GObject* const marked = G_OBJECT(buffer);
  const bool new_stream = g_object_get_qdata(marked, stream_quark()) == nullptr ||
                          slot.last_k == INT64_MIN || trigger_mode != slot.last_trigger_mode;
  g_object_set_qdata(marked, stream_quark(), &slot);
  slot.last_trigger_mode = trigger_mode;
  auto sleep_until_instant = [&](int64_t instant) {
    sleep_until_realtime(origin + instant * period);
  };
  int64_t k = k_now;
  bool behind = false;
  bool pulse_pending = false;
  // Whether this frame exposes a pulse of its line (stamped at the pulse, counted by its line's
  // frame counter), whatever its source register says by now.
  bool pulse_frame = false;
  {
    std::lock_guard<std::mutex> lock(slot.pulse_mu);
    pulse_pending = slot.pulse_count > 0;
  }
  // A pulse that reached it while on its line is exposed at the pulse, whatever its source is
  // by the time the frame is filled (a switch to Software the thread applied in between).
  if (on_line || (trigger_mode != 0 && pulse_pending)) {
    // Fired by a pulse of its line (fire_pulse): the oldest it has not exposed. More waiting
    // (it was late): fire again at once, as the free-running camera catches up.
    bool more = false;
    {
      std::lock_guard<std::mutex> lock(slot.pulse_mu);
      if (new_stream && slot.pulse_count > 1) {
        // The fake camera starts streaming up to 100 ms after AcquisitionStart (its idle poll);
        // a real camera exposes from the first pulse on time. The pulses of that wait are not
        // sent as a late burst: the stream starts with the latest, as the free-running camera
        // starts at the next instant.
        slot.pulse_head = (slot.pulse_head + slot.pulse_count - 1) % CameraSlot::kPulseQueue;
        slot.pulse_count = 1;
      }
      if (slot.pulse_count > 0) {
        k = slot.pulse_queue[static_cast<size_t>(slot.pulse_head)];
        slot.pulse_head = (slot.pulse_head + 1) % CameraSlot::kPulseQueue;
        more = --slot.pulse_count > 0;
        pulse_frame = true;
      } else {
        k = std::max(k_now, slot.last_k + 1);  // a software trigger as it switched to the line
      }
    }
    if (more && fake != nullptr)
      arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOFTWARE, 1);
  } else if (new_stream) {
    if (trigger_mode == 0) {
      // The fake camera fires its first frame at its idle poll, off the grid. A real camera
      // exposes its first frame at its next exposure tick: so does this one, at the next
      // instant, with the next instant after it on time.
      k = k_now + 1;
      sleep_until_instant(k);
    } else if (slot.last_k != INT64_MIN) {
      k = std::max(k_now, slot.last_k + 1);  // never stamp twice
    }
  } else if (trigger_mode != 0) {
    // Triggered, a gap is an instant the host did not trigger, which it counts itself.
    k = std::max(k_now, slot.last_k + 1);  // never stamp twice
  } else {
    k = slot.last_k + 1;
    const int64_t oldest = k_now - kMaxCatchUpNs / period;
    if (k < oldest) {
      slot.skipped.fetch_add(oldest - k, std::memory_order_relaxed);
      k = oldest;
    }
    // Caught up early (the faster period below): this instant has not come yet.
    if (k > k_now) sleep_until_instant(k);
    behind = k < k_now;
  }
  if (fake != nullptr) {
    // While it owes frames its period register is cut, so that its thread comes back soon for
    // the next one; restored once it is on the grid again (or a new stream starts). Its own
    // thread runs this, as it handles the GVCP that reads and writes the register.
    if (behind && slot.grid_period_us == 0) {
      arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                    &slot.grid_period_us);
      if (slot.grid_period_us > 0)
        arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                       std::max<guint32>(1, slot.grid_period_us / kCatchUpSpeedUp));
    } else if (!behind && slot.grid_period_us != 0) {
      arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                     slot.grid_period_us);
      slot.grid_period_us = 0;
    }
  }
  if (behind) slot.late.fetch_add(1, std::memory_order_relaxed);
  // (A pulse taken after a switch to Software is still the pulse's: stamping it on the grid, as
  // the source register would say, gave a clean-clone run a third software frame.)
  const int64_t trigger = pulse_frame ? trigger_of(k) : origin + k * period;
  atomic_max(slot.late_max_ns, realtime_ns() - trigger);
  slot.last_k = k;

  const Camera& cam = rig.cameras[static_cast<size_t>(slot.index)];
  const int width = arv_buffer_get_image_width(buffer);
  const int height = arv_buffer_get_image_height(buffer);
  // arv_buffer_get_data() reports size 0 inside the callback (received_size is set from what
  // the callback fills); fill_buffer() has checked that the allocation holds width x height.
  size_t reported = 0;
  auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &reported)));
  const ArvPixelFormat wanted =
      cam.pixel_format == PixelFormat::kMono16 ? ARV_PIXEL_FORMAT_MONO_16 : ARV_PIXEL_FORMAT_MONO_8;
  const int bpp = bytes_per_pixel(cam.pixel_format);
  const size_t bytes = static_cast<size_t>(width) * static_cast<size_t>(height) *
                       static_cast<size_t>(ARV_PIXEL_FORMAT_BIT_PER_PIXEL(format) / 8);

  // The rig's model is the binned image: a client that asked for other binning would get a
  // different image, which the renderer cannot draw. (The callback runs on the camera's thread,
  // the one that writes its registers.)
  guint32 bin_x = 1, bin_y = 1;
  if (fake != nullptr) {
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_BINNING_HORIZONTAL, &bin_x);
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_BINNING_VERTICAL, &bin_y);
  }
  const auto binning = static_cast<guint32>(cam.binning);
  if (data != nullptr && width == cam.model.width && height == cam.model.height &&
      format == wanted && bin_x == binning && bin_y == binning) {
    const ImageView view{data, width, height, static_cast<std::ptrdiff_t>(width) * bpp,
                         cam.pixel_format};
    // A client may change ExposureTime: render what the camera would then expose.
    const int64_t configured_us = std::llround(cam.exposure_us);
    auto render = [&] {
      if (static_cast<int64_t>(exposure_us) == configured_us || exposure_us == 0)
        renderer.render(slot.index, trigger, world_from_body_at, view);
      else
        renderer.render(slot.index, trigger, trigger + static_cast<int64_t>(exposure_us) * 1000,
                        world_from_body_at, view);
    };
    int window = -1;
    const auto& windows = freeze_ns[static_cast<size_t>(slot.index)];
    for (size_t w = 0; w < windows.size(); ++w)
      if (trigger - origin >= windows[w].first && trigger - origin < windows[w].second)
        window = static_cast<int>(w);
    if (window < 0) {
      slot.freeze_window = -1;
      render();
    } else if (slot.freeze_window != window) {
      // First frame of a freeze: the image that then keeps coming.
      render();
      std::memcpy(slot.frozen_image.data(), data, slot.frozen_image.size());
      slot.freeze_window = window;
    } else {
      std::memcpy(data, slot.frozen_image.data(), slot.frozen_image.size());
      slot.frozen.fetch_add(1, std::memory_order_relaxed);
    }
  } else {
    // A client asked for another size, format or binning than the rig's camera has: no
    // rendering fits, send black rather than garbage, and count it.
    if (data != nullptr) std::memset(data, 0, bytes);
    slot.bad_geometry.fetch_add(1, std::memory_order_relaxed);
  }
  (void)reported;

  // The leader packet is built after the callback from these.
  // In ticks of the camera's own clock: the GVSP leader carries them, the client converts them
  // with the tick frequency of the bootstrap registers.
  int64_t stamp_at = trigger;
  if (slot.clock.jitter_ns > 0)
    stamp_at +=
        std::llround(std::normal_distribution<double>(0.0, slot.clock.jitter_ns)(slot.stamp_noise));
  arv_buffer_set_timestamp(
      buffer, slot.clock.ticks_at(stamp_at, slot.clock_start,
                                  slot.ptp_enabled_ns.load(std::memory_order_acquire)));
  // On a line the counter counts the frames exposed: a pulse that never reached the camera
  // leaves no gap in it (elsewhere the instant, which a real camera's counter is not).
  arv_buffer_set_frame_id(buffer, frame_id_of(pulse_frame ? slot.line_frames++ : k));

  const int64_t ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::steady_clock::now() - t_begin)
                         .count();
  slot.render_ns.fetch_add(ns, std::memory_order_relaxed);
  atomic_max(slot.render_max_ns, ns);
  slot.frames.fetch_add(1, std::memory_order_relaxed);
  // A real camera reads its sensor out only once the exposure has ended: its leader packet
  // leaves then, not before. The fake camera sends as soon as this returns, so it returns no
  // earlier (a frame rendered faster would reach the host before its own mid-exposure, the
  // instant its pose refers to). The data then follows at loopback speed (docs/rig.md).
  const int64_t exposed_us = exposure_us != 0 ? exposure_us : std::llround(cam.exposure_us);
  sleep_until_realtime(trigger + exposed_us * 1000);
}

ArvGvFakeCamera* Simulator::Impl::create_camera(int c) {
  const Camera& cam = rig.cameras[static_cast<size_t>(c)];
  if (const std::string p = gvcp_port_problem(cam.address); !p.empty())
    throw std::runtime_error("camera " + cam.id + ": " + p);
  const std::string serial = cam.serial.empty() ? cam.id : cam.serial;
  // g_object_new rather than arv_gv_fake_camera_new_full(): the lost-packet ratio is a
  // construct property, so it is in place before the camera's thread starts reading it.
  auto* gv = ARV_GV_FAKE_CAMERA(
      g_object_new(ARV_TYPE_GV_FAKE_CAMERA, "interface-name", cam.address.c_str(), "serial-number",
                   serial.c_str(), "genicam-filename",
                   (slots[static_cast<size_t>(c)]->legacy_ptp ? xml_path_legacy : xml_path).c_str(),
                   "gvsp-lost-ratio", options.lost_packets_permil / 1000.0, nullptr));
  if (gv == nullptr || !arv_gv_fake_camera_is_running(gv)) {
    if (gv != nullptr) g_object_unref(gv);
    throw std::runtime_error("camera " + cam.id + ": no network interface has the address " +
                             cam.address +
                             " (a second loopback address needs a private network namespace, "
                             "see docs/network.md: unshare -rn ... ip addr add " +
                             cam.address + "/8 dev lo)");
  }
  ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(gv);
  slots[static_cast<size_t>(c)]->fake.store(fake, std::memory_order_release);
  arv_fake_camera_set_fill_pattern(fake, &Impl::fill_pattern, slots[static_cast<size_t>(c)].get());
  // Read only while triggered (TriggerMode On).
  arv_fake_camera_set_trigger_frequency(fake, cam.rate_hz * kTriggerPollsPerPeriod);
  // The camera's thread already runs and answers GVCP from its register memory, which has no
  // lock: writing it from here would race with any client's reads (a client reconnecting
  // after --pause reads Width at once). Its own GVCP handler writes them instead, on its
  // thread, as any GigE Vision client's writes are.
  const std::vector<std::pair<guint32, guint32>> registers = {
      {ARV_FAKE_CAMERA_REGISTER_WIDTH, static_cast<guint32>(cam.model.width)},
      {ARV_FAKE_CAMERA_REGISTER_HEIGHT, static_cast<guint32>(cam.model.height)},
      {ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT, cam.pixel_format == PixelFormat::kMono16
                                                  ? ARV_PIXEL_FORMAT_MONO_16
                                                  : ARV_PIXEL_FORMAT_MONO_8},
      // Free-running at the rig rate: AcquisitionFrameRate is this period register.
      {ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, 0},
      // Its own trigger source stays Software: the fake camera fires on its trigger register,
      // which the simulator sets for a pulse of the line (fire_pulse) or a TriggerSoftware
      // (software_trigger). What a client sets is the simulator's register.
      {ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE, 1},
      {kSimTriggerSourceRegister, 0},
      {ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US, static_cast<guint32>(period / 1000)},
      {ARV_FAKE_CAMERA_REGISTER_EXPOSURE_TIME_US,
       static_cast<guint32>(std::llround(cam.exposure_us))},
      // Large packets halve the loopback cost (docs/network.md); a client may renegotiate.
      {kRegStreamPacketSize, static_cast<guint32>(cam.packet_size)},
      // The rate of its counter.
      {gev_timestamp::kTickFrequencyHigh,
       static_cast<guint32>(slots[static_cast<size_t>(c)]->clock.tick_hz >> 32)},
      {gev_timestamp::kTickFrequencyLow,
       static_cast<guint32>(slots[static_cast<size_t>(c)]->clock.tick_hz)},
  };
  if (const std::string p = write_registers_over_gvcp(cam.address, registers); !p.empty()) {
    g_object_unref(gv);
    throw std::runtime_error("camera " + cam.id + ": " + p);
  }
  return gv;
}

void Simulator::Impl::destroy_camera(int c) {
  CameraSlot& slot = *slots[static_cast<size_t>(c)];
  if (slot.gv == nullptr) return;
  {
    std::lock_guard<std::mutex> lock(slot.fake_mu);  // no latch being answered on it
    slot.fake.store(nullptr, std::memory_order_release);
  }
  // Finalising joins the camera's thread and closes its sockets.
  g_object_unref(slot.gv);
  slot.gv = nullptr;
}

void Simulator::Impl::emit_truth(int64_t k, bool* sink_ok) {
  TruthSample s;
  s.seq = k;
  s.trigger_ns = trigger_of(k);
  s.mid_exposure_ns = s.trigger_ns + exposure / 2;
  const double t_s = static_cast<double>(s.mid_exposure_ns - origin) * 1e-9;
  s.ground_from_body = options.trajectory.ground_from_body(t_s);
  s.rates = options.trajectory.rates(t_s);
  if (sink && *sink_ok) {
    try {
      sink(s);
    } catch (const std::exception& e) {
      set_error(std::string("truth: ") + e.what());
      *sink_ok = false;
    }
  }
  truth_count.fetch_add(1, std::memory_order_relaxed);
}

void Simulator::Impl::run_control() {
  // The trigger's truth and the fault windows are hardware's too: at normal priority, two CPU
  // hogs held this thread runnable for 0.6 s (sched_switch trace), the truth of 60 instants
  // came late at once and the faults began late.
  raise_camera_thread();
  const int64_t limit =
      options.duration_s > 0.0
          ? static_cast<int64_t>(std::ceil(options.duration_s * 1e9 / static_cast<double>(period)))
          : -1;
  struct Pause {
    int camera;
    int64_t down_ns, up_ns;  // absolute
    bool down = false, done = false;
    int64_t retry_ns = 0;
  };
  std::vector<Pause> pauses;  // --pause's windows and pause()'s, from pause_requests
  // --lose: the camera's lost-packet ratio, the same one --lost-packets sets at construction,
  // switched at the window's edges. The camera's thread reads it for every packet without a
  // lock; GObject's setter stores the double whole, so a frame in flight at an edge is sent
  // partly at the old and partly at the new rate, either of which is right there.
  struct Loss {
    int camera;
    int64_t begin_ns, end_ns;  // absolute
    double permil;
  };
  std::vector<Loss> losses;
  for (const LossWindow& l : options.losses)
    losses.push_back({l.window.camera, origin + std::llround(l.window.start_s * 1e9),
                      origin + std::llround((l.window.start_s + l.window.length_s) * 1e9),
                      l.permil});
  // The rate each camera now sends at (create_camera sets --lost-packets' rate).
  std::vector<double> applied(slots.size(), options.lost_packets_permil);
  std::vector<double> want;  // per control step, sized once
  std::vector<bool> losing;
  bool sink_ok = true;
  int64_t next_k = 0;

  std::unique_lock<std::mutex> lock(mu);
  while (!stopping) {
    for (const PauseRequest& r : pause_requests) pauses.push_back({r.camera, r.down_ns, r.up_ns});
    pause_requests.clear();
    lock.unlock();
    const int64_t now = realtime_ns();
    // Truth: every instant that has triggered, in order, exactly once (a late wake-up catches
    // up rather than skips).
    while ((limit < 0 || next_k < limit) && trigger_of(next_k) <= now)
      emit_truth(next_k++, &sink_ok);
    if (limit >= 0 && next_k >= limit) finished.store(true);

    int64_t wake = limit < 0 || next_k < limit ? trigger_of(next_k) : now + kRestartRetryNs;
    for (Pause& p : pauses) {
      CameraSlot& slot = *slots[static_cast<size_t>(p.camera)];
      if (!p.down && !p.done && now >= p.down_ns) {
        // In its pause from now on, while its thread ends (on a loaded machine that can take a
        // while: it finishes the frame it is sending).
        slot.paused.store(true);
        destroy_camera(p.camera);
        // Its thread has ended: whatever it was sending when the pause came has gone out.
        slot.unplugged_ns.store(realtime_ns());
        p.down = true;
      }
      if (p.down && now >= p.up_ns && now >= p.retry_ns) {
        try {
          // Powered up afresh: its counter starts again from 0 (a host clock goes on).
          {
            std::lock_guard<std::mutex> lock(slot.fake_mu);
            slot.clock_start = now;
            if (!slot.clock.host) slot.clock.offset_s = 0;
            slot.ptp_enabled_ns.store(0, std::memory_order_release);  // its registers are fresh
          }
          slot.gv = create_camera(p.camera);
          applied[static_cast<size_t>(p.camera)] = options.lost_packets_permil;
          slot.paused.store(false);
          slot.restarts.fetch_add(1);
          p.down = false;
          p.done = true;
        } catch (const std::exception& e) {
          // Keep trying: whoever holds the port or address may let go.
          set_error(std::string("after --pause: ") + e.what());
          p.retry_ns = now + kRestartRetryNs;
        }
      }
      if (!p.down && !p.done) wake = std::min(wake, p.down_ns);
      if (p.down) wake = std::min(wake, std::max(p.up_ns, p.retry_ns));
    }
    if (!losses.empty()) {
      want.assign(slots.size(), options.lost_packets_permil);
      losing.assign(slots.size(), false);
      for (const Loss& l : losses) {
        if (now >= l.begin_ns && now < l.end_ns) {
          want[static_cast<size_t>(l.camera)] = l.permil;
          losing[static_cast<size_t>(l.camera)] = true;
        }
        if (now < l.begin_ns) wake = std::min(wake, l.begin_ns);
        if (now < l.end_ns) wake = std::min(wake, l.end_ns);
      }
      for (size_t c = 0; c < slots.size(); ++c) {
        CameraSlot& slot = *slots[c];
        slot.losing.store(losing[c]);
        // An unplugged camera gets its rate when it comes back (above, then here).
        if (slot.gv != nullptr && want[c] != applied[c]) {
          g_object_set(slot.gv, "gvsp-lost-ratio", want[c] / 1000.0, nullptr);
          applied[c] = want[c];
        }
      }
    }
    lock.lock();
    const int64_t wait = wake - realtime_ns();
    if (wait > 0) cv.wait_for(lock, std::chrono::nanoseconds(wait), [this] { return stopping; });
  }
}

// Aravis 0.8.26's fake camera thread computes its poll timeout as
// (guint64 next_timestamp_us - g_get_real_time ()) / 1000. It spins with zero timeouts through
// the last millisecond before a frame; when the clock passes the frame time between its loop
// test and that line, the subtraction wraps, the timeout clamps to 100 ms and the camera sends
// nothing for 100 ms: 10 frames lost, several times a minute on a busy machine. Any datagram on
// the GVCP socket ends such a poll, so this thread, like a trigger line, sends every camera a
// GVCP register read (the bootstrap version register: no effect, and no heartbeat refresh)
// just after each grid instant; a camera that is not stuck merely answers it. A side effect
// that real cameras share: the fake camera checks its heartbeat timeout on every packet, so a
// client that vanished without letting go loses control (and its stream) after that timeout
// instead of being streamed to until some GVCP packet happens to come.
void Simulator::Impl::run_waker() {
  raise_camera_thread();
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) {
    set_error(std::string("waker: cannot create a UDP socket: ") + std::strerror(errno));
    return;
  }
  std::vector<sockaddr_in> targets;
  for (const Camera& cam : rig.cameras) targets.push_back(gvcp_address(cam.address));
  // GVCP READREG_CMD (key 0x42, ack wanted, command 0x0080, 4 bytes, request id 1), register 0.
  const uint8_t read_version[12] = {0x42, 0x01, 0x00, 0x80, 0x00, 0x04, 0x00, 0x01, 0, 0, 0, 0};
  // On trigger lines this thread is the pulse generator too: it wakes at each pulse, fires
  // it, and the read that follows wakes the cameras at once.
  const int64_t delay = on_lines ? 0 : std::min(kWakeDelayNs, period / 10);
  int64_t k = floor_div(realtime_ns() - origin, period) + 1;
  while (!waker_stop.load()) {
    const int64_t t = trigger_of(k) + delay;
    const timespec at{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
    clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &at, nullptr);
    if (waker_stop.load()) break;
    if (on_lines) fire_pulse(k);
    for (size_t c = 0; c < targets.size(); ++c)
      if (!slots[c]->paused.load())
        sendto(fd, read_version, sizeof read_version, 0,
               reinterpret_cast<const sockaddr*>(&targets[c]), sizeof targets[c]);
    uint8_t ack[64];
    while (recv(fd, ack, sizeof ack, 0) > 0) {
    }
    if (on_lines) {
      // A generator fires every pulse: after a late wake the next ones go at once (a camera
      // that is still busy takes the latest).
      ++k;
    } else {
      // After a late wake, go on from the next instant to come rather than catch up.
      k = std::max(k + 1, floor_div(realtime_ns() - origin, period) + 1);
    }
  }
  close(fd);
}

void Simulator::Impl::fire_pulse(int64_t k) {
  for (size_t c = 0; c < slots.size(); ++c) {
    CameraSlot& slot = *slots[c];
    const int line = trigger_line(rig.cameras[c].trigger);
    std::lock_guard<std::mutex> lock(slot.fake_mu);
    ArvFakeCamera* fake = slot.fake.load(std::memory_order_acquire);
    if (fake == nullptr || line < 0) continue;  // unplugged, or wired to no line
    guint32 mode = 0, source = kSimTriggerSourceSoftware;
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, &mode);
    arv_fake_camera_read_register(fake, kSimTriggerSourceRegister, &source);
    // A camera exposes on pulses only while set to the line and acquiring (a real camera
    // waits for a frame trigger only after AcquisitionStart): none kept for later.
    const bool acquiring = arv_fake_camera_get_acquisition_status(fake) != 0;
    if (mode == 0 || source != static_cast<guint32>(line) || !acquiring) {
      std::lock_guard<std::mutex> pl(slot.pulse_mu);
      slot.pulse_count = 0;
      continue;
    }
    if (trigger_dropped(options.seed, static_cast<int>(c), k, drop_permil[c])) {
      slot.pulses_dropped.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    {
      std::lock_guard<std::mutex> pl(slot.pulse_mu);
      if (slot.pulse_count == CameraSlot::kPulseQueue) {
        // Its thread is a whole queue behind: the oldest pulse goes unexposed (counted).
        slot.pulse_head = (slot.pulse_head + 1) % CameraSlot::kPulseQueue;
        --slot.pulse_count;
        slot.pulses_overrun.fetch_add(1, std::memory_order_relaxed);
      }
      slot.pulse_queue[static_cast<size_t>((slot.pulse_head + slot.pulse_count) %
                                           CameraSlot::kPulseQueue)] = k;
      ++slot.pulse_count;
    }
    // The camera's firmware, as for a latch: into its register memory directly.
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOFTWARE, 1);
    slot.pulses.fetch_add(1, std::memory_order_relaxed);
  }
}

void Simulator::Impl::software_trigger(size_t c) {
  CameraSlot& slot = *slots[c];
  std::lock_guard<std::mutex> lock(slot.fake_mu);
  ArvFakeCamera* fake = slot.fake.load(std::memory_order_acquire);
  if (fake == nullptr) return;
  guint32 mode = 0, source = 0;
  arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE, &mode);
  arv_fake_camera_read_register(fake, kSimTriggerSourceRegister, &source);
  if (mode != 0 && source == kSimTriggerSourceSoftware)
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOFTWARE, 1);
  else
    slot.software_ignored.fetch_add(1, std::memory_order_relaxed);
}

namespace {

// A packet socket that sees the GVCP register writes sent to any camera (WRITEREG_CMD to UDP
// port 3956, unfragmented; a kernel filter passes nothing else, so neither the streams nor a
// client's reads cost it anything), each with the time it arrived. A latch is taken at that
// instant, as a camera's firmware takes it when the command reaches it. Needs CAP_NET_RAW (in the
// private network namespace the tests and `sim` use, the namespace's own root has it).
int open_gvcp_watch() {
  const int fd = socket(AF_PACKET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, htons(ETH_P_IP));
  if (fd < 0)
    throw std::runtime_error(
        std::string("the simulated cameras answer latches of their clocks from a packet socket, "
                    "which needs CAP_NET_RAW (run sim inside its network namespace, "
                    "docs/network.md): ") +
        std::strerror(errno));
  // Data starts at the IPv4 header (SOCK_DGRAM).
  sock_filter code[] = {
      {BPF_LD | BPF_B | BPF_ABS, 0, 0, 9},             // 0: protocol
      {BPF_JMP | BPF_JEQ | BPF_K, 0, 8, IPPROTO_UDP},  // 1: not UDP: drop
      {BPF_LD | BPF_H | BPF_ABS, 0, 0, 6},             // 2: fragment offset
      {BPF_JMP | BPF_JSET | BPF_K, 6, 0, 0x1fff},      // 3: a fragment: drop
      {BPF_LDX | BPF_B | BPF_MSH, 0, 0, 0},            // 4: x = IPv4 header length
      {BPF_LD | BPF_H | BPF_IND, 0, 0, 2},             // 5: UDP destination port
      {BPF_JMP | BPF_JEQ | BPF_K, 0, 3, kGvcpPort},    // 6: not GVCP: drop
      {BPF_LD | BPF_H | BPF_IND, 0, 0, 8 + 2},         // 7: GVCP command
      {BPF_JMP | BPF_JEQ | BPF_K, 0, 1, 0x0082},       // 8: not WRITEREG_CMD: drop
      {BPF_RET | BPF_K, 0, 0, 0xffff},                 // 9
      {BPF_RET | BPF_K, 0, 0, 0},                      // 10
  };

  const sock_fprog prog{static_cast<unsigned short>(sizeof code / sizeof code[0]), code};
  const int on = 1;
  if (setsockopt(fd, SOL_SOCKET, SO_ATTACH_FILTER, &prog, sizeof prog) != 0 ||
      setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) != 0) {
    const std::string why = std::strerror(errno);
    close(fd);
    throw std::runtime_error("cannot filter the packet socket that sees latch commands: " + why);
  }
  return fd;
}

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}

// What a GVCP register write does that the simulator answers itself.
struct WatchedWrite {
  bool latch = false;      // the latch bit of the timestamp control register
  bool software = false;   // TriggerSoftware (the simulator's register, sim_genicam_xml)
  bool ptp_latch = false;  // PtpDataSetLatch (the simulator's register)
  uint16_t req_id = 0;     // the command's GVCP request id (a retransmission repeats it)
};

// An IPv4 datagram of the packet socket (n >= 28 bytes): a GVCP WRITEREG_CMD 0x0082, (address,
// value) pairs after the 8-byte header; `dst` is the camera's address, network order.
WatchedWrite watched_write(const uint8_t* packet, size_t n, uint32_t* dst) {
  const size_t ihl = static_cast<size_t>(packet[0] & 0x0f) * 4;
  std::memcpy(dst, packet + 16, sizeof *dst);
  const uint8_t* gvcp = packet + ihl + 8;
  const size_t gvcp_len = n - std::min(n, ihl + 8);
  WatchedWrite w;
  if (gvcp_len < 16 || gvcp[0] != 0x42 || gvcp[2] != 0x00 || gvcp[3] != 0x82) return w;
  w.req_id = static_cast<uint16_t>(gvcp[6] << 8 | gvcp[7]);
  for (size_t at = 8; at + 8 <= gvcp_len; at += 8) {
    const uint32_t address = be32(gvcp + at), value = be32(gvcp + at + 4);
    w.latch |= address == gev_timestamp::kControl && (value & gev_timestamp::kLatch);
    w.software |= address == kSimTriggerSoftwareRegister && value != 0;
    w.ptp_latch |= address == kSimPtpLatchRegister && value != 0;
  }
  return w;
}

}  // namespace

void Simulator::Impl::run_latcher() {
  // A camera's firmware answers at once: this thread at the camera threads' priority.
  raise_camera_thread();
  std::vector<uint32_t> addresses;  // of the cameras, network order
  for (const Camera& cam : rig.cameras) {
    in_addr a{};
    inet_pton(AF_INET, cam.address.c_str(), &a);
    addresses.push_back(a.s_addr);
  }
  // Each camera answers its own latch on its own time: one waiting for its client's write to
  // land (see answer_latch) holds up no other camera's.
  std::vector<PendingLatch> pending(addresses.size());
  // A client that waited too long for an acknowledgement sends the command again with the same
  // request id; a camera executes it once (GigE Vision), so one latch or trigger, not two.
  std::vector<int> last_req_id(addresses.size(), -1);
  std::mt19937_64 rng(options.seed * 977u + 5u);
  uint8_t packet[2048];
  alignas(cmsghdr) char control[256];
  std::vector<char> ptp_latched(addresses.size(), 0);
  while (!waker_stop.load()) {
    // Until the next answer is due; at most 100 ms, to look at waker_stop, and 10 ms while a
    // camera's PTP is enabled (its live data set, sim_legacy_ptp_names).
    int64_t wait_ns = any_ptp_enabled() ? 10'000'000 : 100'000'000;
    const int64_t now = realtime_ns();
    for (const PendingLatch& p : pending)
      if (p.active) wait_ns = std::min(wait_ns, std::max<int64_t>(p.answer_at_ns - now, 0));
    const timespec timeout = to_timespec(wait_ns);
    pollfd pfd{latch_fd, POLLIN, 0};
    if (ppoll(&pfd, 1, &timeout, nullptr) > 0) {
      for (;;) {  // every command that came meanwhile (the socket does not block)
        sockaddr_ll from{};
        iovec iov{packet, sizeof packet};
        msghdr msg{};
        msg.msg_name = &from;
        msg.msg_namelen = sizeof from;
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = control;
        msg.msg_controllen = sizeof control;
        const ssize_t n = recvmsg(latch_fd, &msg, 0);
        if (n < 0) break;
        // On loopback every datagram passes twice, going out and coming in: the one coming in.
        if (n < 28 || from.sll_pkttype != PACKET_HOST) continue;
        int64_t arrived = realtime_ns();
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c))
          if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
            timespec ts{};
            std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
            arrived = static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
          }
        uint32_t dst = 0;
        const WatchedWrite w = watched_write(packet, static_cast<size_t>(n), &dst);
        for (size_t c = 0; c < addresses.size(); ++c) {
          if (addresses[c] != dst || (!w.software && !w.latch && !w.ptp_latch)) continue;
          if (w.req_id == last_req_id[c]) continue;  // a retransmission
          last_req_id[c] = w.req_id;
          if (w.software) software_trigger(c);
          if (w.ptp_latch) ptp_latched[c] = 1;
          if (!w.latch) continue;
          // Latched as it arrives (a latch still unanswered is overtaken: its client gave up).
          PendingLatch& p = pending[c];
          {
            std::lock_guard<std::mutex> lock(slots[c]->fake_mu);
            p.ticks =
                slots[c]->clock.ticks_at(arrived, slots[c]->clock_start,
                                         slots[c]->ptp_enabled_ns.load(std::memory_order_acquire));
          }
          p.active = true;
          p.arrived_ns = arrived;
          p.answer_at_ns = arrived + std::uniform_int_distribution<int64_t>(kLatchAnswerMinNs,
                                                                            kLatchAnswerMaxNs)(rng);
        }
      }
    }
    const int64_t t = realtime_ns();
    for (size_t c = 0; c < slots.size(); ++c) {
      update_ptp(c, ptp_latched[c] != 0, t, rng);
      ptp_latched[c] = 0;
    }
    for (size_t c = 0; c < pending.size(); ++c)
      if (pending[c].active && t >= pending[c].answer_at_ns)
        pending[c].active = !answer_latch(*slots[c], &pending[c]);
  }
}

void Simulator::Impl::update_ptp(size_t c, bool latched, int64_t now, std::mt19937_64& rng) {
  CameraSlot& slot = *slots[c];
  std::lock_guard<std::mutex> lock(slot.fake_mu);
  ArvFakeCamera* fake = slot.fake.load(std::memory_order_acquire);
  if (fake == nullptr) return;  // unplugged
  guint32 enable = 0;
  arv_fake_camera_read_register(fake, kSimPtpEnableRegister, &enable);
  int64_t enabled = slot.ptp_enabled_ns.load(std::memory_order_relaxed);
  if ((enable != 0) != (enabled != 0)) {
    enabled = enable != 0 ? now : 0;
    slot.ptp_enabled_ns.store(enabled, std::memory_order_release);
  }
  if (!slot.legacy_ptp && !latched && enabled != 0) return;  // SFNC: the data set as latched
  double servo_ns = 0;
  const SimPtpStatus status = slot.clock.ptp_status(now, enabled, &servo_ns);
  // The servo's own measurement of its error: a few tens of ns of timestamping noise on it.
  const double measured_ns = status == SimPtpStatus::kUncalibrated || status == SimPtpStatus::kSlave
                                 ? servo_ns + std::normal_distribution<double>(0.0, 20.0)(rng)
                                 : 0.0;
  const auto offset = static_cast<uint64_t>(static_cast<int64_t>(std::llround(measured_ns)));
  arv_fake_camera_write_register(fake, kSimPtpStatusRegister, static_cast<guint32>(status));
  arv_fake_camera_write_register(fake, kSimPtpOffsetRegister, static_cast<guint32>(offset >> 32));
  arv_fake_camera_write_register(fake, kSimPtpOffsetRegister + 4, static_cast<guint32>(offset));
}

bool Simulator::Impl::answer_latch(CameraSlot& slot, PendingLatch* p) {
  std::lock_guard<std::mutex> lock(slot.fake_mu);
  ArvFakeCamera* fake = slot.fake.load(std::memory_order_acquire);
  if (fake == nullptr) return true;  // unplugged meanwhile: never answered
  // The camera's own doing, as its firmware's: into its register memory directly (GVCP writes
  // from here would be refused, a client holding the control channel). The value first, then
  // the latch bit cleared, which is what the client waits for. The client's write of the bit
  // must have landed first: the fake camera applies GVCP commands in the thread that sends its
  // frames, between two of them, which on a loaded machine can be long after the command
  // arrived (a real camera's firmware takes it at once). So it is looked for again 0.1 ms
  // later, as long as the client could wait (it gives up only some time after the write's
  // acknowledgement, which goes out once the bit is in).
  guint32 control = 0;
  arv_fake_camera_read_register(fake, gev_timestamp::kControl, &control);
  if ((control & gev_timestamp::kLatch) == 0) {
    p->answer_at_ns = realtime_ns() + kLatchLookAgainNs;
    return p->answer_at_ns > p->arrived_ns + kLatchWriteWaitNs;  // never landed: given up
  }
  arv_fake_camera_write_register(fake, gev_timestamp::kValueHigh,
                                 static_cast<guint32>(p->ticks >> 32));
  arv_fake_camera_write_register(fake, gev_timestamp::kValueLow, static_cast<guint32>(p->ticks));
  arv_fake_camera_write_register(fake, gev_timestamp::kControl, control & ~gev_timestamp::kLatch);
  slot.latches.fetch_add(1, std::memory_order_relaxed);
  return true;
}

Simulator::Simulator(const Rig& rig, const RenderOptions& render, SimOptions options) {
  if (const std::string e = options.check(rig); !e.empty()) throw std::invalid_argument(e);
  impl_ = std::make_unique<Impl>(rig, render, std::move(options));
  Impl& m = *impl_;
  m.period = sim_period_ns(m.rig);
  m.exposure = std::llround(m.rig.cameras.front().exposure_us * 1e3);
  m.freeze_ns = windows_ns(m.options.freezes, m.rig.cameras.size());
  m.hold_ns = windows_ns(m.options.holds, m.rig.cameras.size());
  m.on_lines = trigger_line(m.rig.cameras.front().trigger) >= 0;  // all or none (check())
  m.pulses = m.options.trigger.value_or(
      TriggerPulses{.drift_ppm = default_trigger_drift_ppm(m.options.seed), .jitter_us = 0.0});
  m.drop_permil.assign(m.rig.cameras.size(), 0.0);
  for (const auto& [camera, permil] : m.options.drop_triggers)
    m.drop_permil[static_cast<size_t>(camera)] = permil;
  for (size_t c = 0; c < m.rig.cameras.size(); ++c) {
    auto slot = std::make_unique<CameraSlot>();
    slot->sim = impl_.get();
    slot->index = static_cast<int>(c);
    slot->legacy_ptp = sim_legacy_ptp_names(static_cast<int>(c));
    slot->clock = default_camera_clock(m.options.seed, static_cast<int>(c), m.options.ptp);
    for (const auto& [camera, clock] : m.options.clocks)
      if (camera == static_cast<int>(c)) slot->clock = clock;
    slot->stamp_noise.seed(m.options.seed * 31u + c);
    if (!m.freeze_ns[c].empty()) {
      const Camera& cam = m.rig.cameras[c];
      slot->frozen_image.resize(static_cast<size_t>(cam.model.width) *
                                static_cast<size_t>(cam.model.height) *
                                static_cast<size_t>(bytes_per_pixel(cam.pixel_format)));
    }
    m.slots.push_back(std::move(slot));
  }
  Rig* rig_ptr = &m.rig;
  const Trajectory* trajectory = &m.options.trajectory;
  const int64_t* origin = &m.origin;
  m.world_from_body_at = [rig_ptr, trajectory, origin](int64_t t_ns) {
    return world_from_body(
        *rig_ptr, trajectory->ground_from_body(static_cast<double>(t_ns - *origin) * 1e-9));
  };
}

Simulator::~Simulator() {
  stop();
}

void Simulator::start(TruthSink sink) {
  Impl& m = *impl_;
  if (m.started) throw std::logic_error("Simulator::start after start() or stop()");
  m.started = true;
  m.sink = std::move(sink);
  // The first grid instant at or after now: no frame can fire before it (the fake camera's
  // first frame comes ~100 ms after a client's AcquisitionStart).
  const int64_t now = realtime_ns();
  m.origin = (floor_div(now, m.period) + (now % m.period != 0 ? 1 : 0)) * m.period;
  for (auto& slot : m.slots) slot->clock_start = now;
  write_genicam_xml(&m.xml_dir, &m.xml_path, false);
  try {
    write_genicam_xml(&m.xml_dir, &m.xml_path_legacy, true);
  } catch (...) {
    remove_genicam_xml(&m.xml_dir, &m.xml_path, &m.xml_path_legacy);
    throw;
  }
  m.latch_fd = open_gvcp_watch();
  try {
    for (size_t c = 0; c < m.slots.size(); ++c)
      m.slots[c]->gv = m.create_camera(static_cast<int>(c));
  } catch (...) {
    for (size_t c = 0; c < m.slots.size(); ++c) m.destroy_camera(static_cast<int>(c));
    throw;
  }
  {
    std::lock_guard<std::mutex> lock(m.mu);
    m.control_started = true;
    for (const FaultWindow& w : m.options.pauses)
      m.pause_windows.push_back({w.camera, m.origin + std::llround(w.start_s * 1e9),
                                 m.origin + std::llround((w.start_s + w.length_s) * 1e9)});
    m.pause_requests = m.pause_windows;  // the control thread takes them before its first step
  }
  m.control = std::thread([&m] { m.run_control(); });
  m.waker = std::thread([&m] { m.run_waker(); });
  m.latcher = std::thread([&m] { m.run_latcher(); });
}

void Simulator::stop() {
  if (!impl_) return;
  Impl& m = *impl_;
  m.started = true;  // a stopped simulator does not start again
  {
    std::lock_guard<std::mutex> lock(m.mu);
    m.stopping = true;
  }
  m.cv.notify_all();
  if (m.control.joinable()) m.control.join();
  m.waker_stop.store(true);  // it sleeps at most one period
  if (m.waker.joinable()) m.waker.join();
  if (m.latcher.joinable()) m.latcher.join();  // it looks at waker_stop every 100 ms
  if (m.latch_fd >= 0) close(m.latch_fd);
  m.latch_fd = -1;
  for (size_t c = 0; c < m.slots.size(); ++c) m.destroy_camera(static_cast<int>(c));
  remove_genicam_xml(&m.xml_dir, &m.xml_path, &m.xml_path_legacy);
}

void Simulator::pause(int camera, double length_s) {
  Impl& m = *impl_;
  if (camera < 0 || camera >= static_cast<int>(m.slots.size()))
    throw std::invalid_argument("Simulator::pause: no camera " + std::to_string(camera));
  if (!(length_s > 0.0) || !std::isfinite(length_s))
    throw std::invalid_argument("Simulator::pause: length must be a positive number of seconds");
  const int64_t now = realtime_ns();
  const Impl::PauseRequest r{camera, now, now + std::llround(length_s * 1e9)};
  {
    std::lock_guard<std::mutex> lock(m.mu);
    if (!m.control_started || m.stopping)
      throw std::logic_error("Simulator::pause before start() or after stop()");
    // Two windows of one camera must not overlap (as SimOptions::check requires of --pause):
    // the first one's end would plug in the camera the second one has unplugged.
    for (const Impl::PauseRequest& w : m.pause_windows)
      if (w.camera == camera && w.down_ns < r.up_ns && r.down_ns < w.up_ns)
        throw std::logic_error("Simulator::pause: camera " + std::to_string(camera) +
                               " is already paused, or will be, in that window");
    m.pause_windows.push_back(r);
    m.pause_requests.push_back(r);
  }
  m.cv.notify_all();
}

int64_t Simulator::origin_ns() const {
  return impl_->origin;
}
int64_t Simulator::period_ns() const {
  return impl_->period;
}
int64_t Simulator::exposure_ns() const {
  return impl_->exposure;
}
bool Simulator::finished() const {
  return impl_->finished.load();
}
const TriggerPulses* Simulator::trigger_pulses() const {
  return impl_->on_lines ? &impl_->pulses : nullptr;
}
int64_t Simulator::truth_count() const {
  return impl_->truth_count.load();
}
std::string Simulator::error() const {
  std::lock_guard<std::mutex> lock(impl_->error_mu);
  return impl_->error;
}
const Renderer& Simulator::renderer() const {
  return impl_->renderer;
}

std::vector<SimCameraStats> Simulator::stats() const {
  std::vector<SimCameraStats> out;
  for (const auto& s : impl_->slots) {
    SimCameraStats st;
    st.id = impl_->rig.cameras[static_cast<size_t>(s->index)].id;
    st.frames = s->frames.load();
    st.frozen = s->frozen.load();
    st.skipped = s->skipped.load();
    st.late = s->late.load();
    st.late_max_ns = s->late_max_ns.load();
    st.bad_geometry = s->bad_geometry.load();
    st.render_ns = s->render_ns.load();
    st.render_max_ns = s->render_max_ns.load();
    st.paused = s->paused.load();
    st.losing = s->losing.load();
    st.unplugged_ns = s->unplugged_ns.load();
    st.restarts = s->restarts.load();
    st.priority = s->priority.load();
    st.latches = s->latches.load();
    st.pulses = s->pulses.load();
    st.pulses_dropped = s->pulses_dropped.load();
    st.pulses_overrun = s->pulses_overrun.load();
    st.software_ignored = s->software_ignored.load();
    {
      std::lock_guard<std::mutex> lock(s->fake_mu);
      st.clock = s->clock;
    }
    double servo_ns = 0;
    st.ptp_status = st.clock.ptp_status(realtime_ns(), s->ptp_enabled_ns.load(), &servo_ns);
    st.legacy_ptp_names = s->legacy_ptp;
    out.push_back(st);
  }
  return out;
}

}  // namespace planepose
