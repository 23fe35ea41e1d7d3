// AravisSource: the rig's GigE Vision cameras through Aravis 0.8 (see acquire.hpp for the
// threads and the contract).
//
// Aravis facts this file relies on (0.8.26, checked against its fake camera):
//  - arv_camera_new() takes a device id ("Vendor-Model-Serial"), a user-defined name or an
//    address, not a bare serial number: serials are mapped to ids with arv_update_device_list()
//    (a 1 s discovery) and arv_get_device_serial_nbr(). Opening an address that does not answer
//    costs 2.5 s of GVCP retries, so an address is first probed with one GVCP READREG.
//  - Every GVCP transaction with a dead camera costs 2.5 s (5 x 500 ms): AcquisitionStop,
//    finalising the stream (~5 s) and the device (~5 s: leave control). Those objects are
//    finalised on reaper threads, so that reconnecting does not wait for them.
//  - Setting Width beyond its maximum "succeeds" and reads back as asked unless the range check
//    policy is on; with it the set fails with "greater than allowed maximum".
//  - The stream callback runs on Aravis' receive thread: INIT once (its priority is raised
//    there), START_BUFFER when the first packet of a frame takes a buffer (the watchdog's sign
//    of life for a camera whose frames all fail).
#include <arpa/inet.h>
#include <arv.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <variant>
#include <vector>

#include "planepose/acquire.hpp"
#include "planepose/timebase.hpp"

namespace planepose {

namespace {

constexpr guint16 kGvcpPort = 3956;
// Aravis' stream thread wakes our pop this often when nothing arrives (stop latency).
constexpr guint64 kPopTimeoutUs = 20'000;
// Discovery (arv_update_device_list) waits 1 s for answers: it is only started with this much
// time left before the open deadline.
constexpr int64_t kDiscoveryNs = 1'300'000'000;
// GVCP probe of a camera at teardown (is it still there?) and per reconnect attempt.
constexpr int kProbeTeardownMs = 100;
constexpr int kProbeReconnectMs = 100;
constexpr int64_t kProbeIntervalNs = 20'000'000;  // between two unanswered probes
// A camera past its loss deadline is looked at again this much later before it counts as lost
// (run_watchdog).
constexpr int64_t kSecondLookNs = 2'000'000;
// A new stream's check for stray packets (open_stream): Aravis' packet socket hands its ring
// blocks over at least every 5 ms; this long after the stream is made, what it took in before
// its filter has been counted.
constexpr int kStreamSettleMs = 30;
constexpr int kStreamAttempts = 5;
constexpr int64_t kPageBytes = 4096;
// The PTP features a camera has: SFNC's (PtpEnable, PtpStatus, PtpOffsetFromMaster, valid after
// PtpDataSetLatch) or the older GigE Vision ones (GevIEEE1588, GevIEEE1588Status,
// GevIEEE1588OffsetFromMaster, read live; some cameras have no offset).
struct PtpNames {
  const char* enable = nullptr;  // null: the camera has no PTP
  const char* status = nullptr;
  const char* offset = nullptr;  // null: the camera does not report it
  const char* latch = nullptr;   // null: its data set is read live
};

// time_source ptp: how often the PTP data set is read; a read older than kPtpStaleNs no longer
// vouches for the camera; while not synchronised (or stale) a camera that was is in holdover,
// its time stated less certain by kPtpHoldoverPpm of the time since (a camera oscillator's
// worst), and a frame whose PTP time is more than kPtpArrivalBeforeNs before its arrival, or
// after it, is not on the master's timescale (a counter that restarted at a power cycle).
constexpr int64_t kPtpReadNs = 100'000'000;
constexpr int64_t kPtpStaleNs = 1'000'000'000;
constexpr double kPtpHoldoverPpm = 100.0;
constexpr int64_t kPtpArrivalBeforeNs = 1'000'000'000;

// time_source host: a frame's arrival, less its exposure, is late by its readout and the way of
// its leader packet to the host, which no register tells; stated as 1 ms (1-sigma), the order
// by which such times of two cameras differ.
constexpr double kHostTimeSigmaNs = 1e6;

int64_t mono_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::chrono::steady_clock::time_point steady_at(int64_t ns) {
  return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(ns));
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// The message of a GError (cleared), or empty when there is none.
std::string take_error(GError** error) {
  if (*error == nullptr) return {};
  std::string m = (*error)->message != nullptr ? (*error)->message : "failed";
  g_clear_error(error);
  return m.empty() ? "failed" : m;
}

// Arv's process-wide device list and the interfaces' device tables are not meant for
// concurrent use: discovery and opening are serialised.
std::mutex& arv_open_mutex() {
  static std::mutex mu;
  return mu;
}

// One Aravis discovery (~1 s): the device id and address of the camera with this serial number,
// empty when none answered with it; `devices` is how many did answer.
struct Discovered {
  std::string device_id, address;
  unsigned devices = 0;
};
Discovered discover_serial(const std::string& serial) {
  Discovered d;
  std::lock_guard<std::mutex> lock(arv_open_mutex());
  arv_update_device_list();
  d.devices = arv_get_n_devices();
  for (unsigned i = 0; i < d.devices; ++i) {
    const char* s = arv_get_device_serial_nbr(i);
    if (s == nullptr || serial != s) continue;
    const char* id = arv_get_device_id(i);
    const char* a = arv_get_device_address(i);
    d.device_id = id != nullptr ? id : "";
    d.address = a != nullptr ? a : "";
    break;
  }
  return d;
}

// One GVCP READREG of bootstrap register 0 to address:3956, acknowledged within timeout_ms:
// "does anything answer there" without Aravis' 2.5 s of retries.
bool gvcp_answers(const std::string& address, int timeout_ms) {
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(kGvcpPort);
  if (inet_pton(AF_INET, address.c_str(), &to.sin_addr) != 1) return false;
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  const uint8_t cmd[12] = {0x42, 0x01, 0x00, 0x80, 0x00, 0x04, 0x12, 0x34, 0, 0, 0, 0};
  bool answered = false;
  if (sendto(fd, cmd, sizeof cmd, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) ==
      static_cast<ssize_t>(sizeof cmd)) {
    const int64_t until = mono_ns() + static_cast<int64_t>(timeout_ms) * 1'000'000;
    for (;;) {
      const int64_t left_ms = (until - mono_ns()) / 1'000'000;
      if (left_ms <= 0) break;
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left_ms)) != 1) break;
      uint8_t ack[64];
      const ssize_t n = recv(fd, ack, sizeof ack, 0);
      if (n >= 8 && ack[2] == 0x00 && ack[3] == 0x81 && ack[6] == 0x12 && ack[7] == 0x34) {
        answered = true;
        break;
      }
    }
  }
  close(fd);
  return answered;
}

int64_t read_rmem_max() {
  std::ifstream in("/proc/sys/net/core/rmem_max");
  int64_t v = -1;
  in >> v;
  return in ? v : -1;
}

const char* pixel_format_name(PixelFormat f) {
  return f == PixelFormat::kMono16 ? "Mono16" : "Mono8";
}

// Buffers lent out keep their stream's context alive; once the stream is retired (reconnect,
// stop) a late release frees the buffer instead of pushing it back.
struct StreamContext {
  std::mutex mu;
  ArvStream* stream = nullptr;  // borrowed; nullptr once retired
  std::atomic<int> refs{1};     // the owner + one per lent buffer
  // The camera's count of buffers lent out now; kept alive by `lent_owner` beyond the source.
  std::atomic<int>* lent = nullptr;
  std::shared_ptr<std::atomic<int>> lent_owner;
};

void unref_context(StreamContext* ctx) {
  if (ctx->refs.fetch_sub(1, std::memory_order_acq_rel) == 1) delete ctx;
}

void release_buffer(void* context, void* token) {
  auto* ctx = static_cast<StreamContext*>(context);
  auto* buffer = static_cast<ArvBuffer*>(token);
  {
    std::lock_guard<std::mutex> lock(ctx->mu);
    if (ctx->stream != nullptr) {
      arv_stream_push_buffer(ctx->stream, buffer);
      buffer = nullptr;
    }
  }
  if (buffer != nullptr) g_object_unref(buffer);
  ctx->lent->fetch_sub(1, std::memory_order_relaxed);
  unref_context(ctx);
}

// A stream buffer's memory: its own mapping, unmapped when Aravis finalises the buffer. From
// malloc, the 64 frames of each reconnection's new pool (1.3 MB each, above glibc's mmap
// threshold only until the first such free raises it) landed in the heap, which the old pool's
// frees, seconds later on a reaper thread, fragmented: a 60-minute soak with 64 reconnections
// ended with the daemon's RSS 136 MB above its warm-up. Unmapped, a retired pool's memory goes
// back to the system whole.
struct FrameMapping {
  void* data;
  size_t bytes;
};

void unmap_frame(gpointer mapping) {
  auto* m = static_cast<FrameMapping*>(mapping);
  munmap(m->data, m->bytes);
  delete m;
}

// A buffer of `bytes` in its own mapping, every page touched (see add_buffers); nullptr when the
// system has no memory for it.
ArvBuffer* new_mapped_buffer(size_t bytes) {
  void* data = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (data == MAP_FAILED) return nullptr;
  auto* bytes_of = static_cast<volatile uint8_t*>(data);
  for (size_t at = 0; at < bytes; at += static_cast<size_t>(kPageBytes)) bytes_of[at] = 0;
  return arv_buffer_new_full(bytes, data, new FrameMapping{data, bytes}, unmap_frame);
}

// Stream info ids (arv_stream_get_info_uint64) of the figures health() reports; -1 if absent.
struct InfoIds {
  int underruns = -1, missing_packets = -1, resend_requests = -1, received_packets = -1;
};

InfoIds find_info_ids(ArvStream* stream) {
  InfoIds ids;
  const guint n = arv_stream_get_n_infos(stream);
  for (guint i = 0; i < n; ++i) {
    const char* name = arv_stream_get_info_name(stream, i);
    if (name == nullptr || arv_stream_get_info_type(stream, i) != G_TYPE_UINT64) continue;
    if (std::strcmp(name, "n_underruns") == 0) ids.underruns = static_cast<int>(i);
    if (std::strcmp(name, "n_missing_packets") == 0) ids.missing_packets = static_cast<int>(i);
    if (std::strcmp(name, "n_resend_requests") == 0) ids.resend_requests = static_cast<int>(i);
    if (std::strcmp(name, "n_received_packets") == 0) ids.received_packets = static_cast<int>(i);
  }
  return ids;
}

int64_t info_value(ArvStream* stream, int id) {
  return id < 0 ? 0
                : static_cast<int64_t>(arv_stream_get_info_uint64(stream, static_cast<guint>(id)));
}

// One open camera with its stream: what start() and a reconnect build.
struct Connection {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  StreamContext* ctx = nullptr;
  InfoIds info;
  bool acquiring = false;
};

// --- the camera's settings as data (configure() applies them in table order) ---

// A GenICam value: integer, float, enumeration entry or string, boolean.
using FeatureValue = std::variant<int64_t, double, std::string, bool>;

// What a camera that lacks a feature, refuses a value or reads back another one leads to.
enum class OnFault { kIgnore, kWarn, kFail };

// How a setting reaches the camera: its feature as named, or the Aravis call that maps the SFNC
// feature to a vendor's (ExposureTimeAbs, GainRaw, AcquisitionFrameRateAbs, GevSCPD in ticks)
// or that sets several features at once.
enum class Via {
  kFeature,
  kExposureTime,   // arv_camera_set/get_exposure_time
  kGain,           // arv_camera_set/get_gain
  kFrameRate,      // arv_camera_set/get_frame_rate (clamped to the camera's bounds)
  kPacketSize,     // arv_camera_gv_set/get_packet_size
  kPacketDelay,    // arv_camera_gv_set/get_packet_delay (ns)
  kClearTriggers,  // TriggerMode Off for every TriggerSelector; read back as the feature
  // TriggerSelector FrameStart, TriggerMode On, TriggerActivation RisingEdge, then the
  // TriggerSource; read back as the feature
  kTrigger,
};

// kRecord: the readback goes to Applied uncompared (the camera rounds it, or may keep its own).
enum class Readback { kCompare, kRecord, kNone };

// A numeric readback passes within absolute + relative * |asked|; others must be equal.
struct Tolerance {
  double absolute = 0, relative = 0;
};

// Where a setting's readback is recorded.
using AppliedField = std::variant<std::monostate, std::string AravisSource::Applied::*,
                                  double AravisSource::Applied::*, int AravisSource::Applied::*,
                                  int64_t AravisSource::Applied::*>;

// One row of the table: checked where the feature has bounds or entries, set, read back and
// compared; each fault (absent, refused, read back otherwise) fails start-up, warns or passes
// as the row says.
struct Setting {
  const char* name;  // the SFNC feature, as messages name it
  FeatureValue want;
  const char* unit = "";
  Via via = Via::kFeature;
  // Applied only where the camera has all of these (absent: `absent`); none: always tried.
  std::vector<const char*> needs = {};
  OnFault absent = OnFault::kFail;
  bool set = true;  // false: only read back (an earlier row's Aravis call set it)
  // The set failed, the camera's bounds or entries exclude the value, or it reads back another.
  OnFault refused = OnFault::kFail;
  Readback read_back = Readback::kCompare;
  Tolerance tolerance = {};
  AppliedField into = {};
  const char* fallback = nullptr;  // what the camera does instead where it is not applied
  // Where given, the value from the camera's state when the row's turn comes (the centred ROI
  // depends on the binning applied); nullopt skips the row.
  std::function<std::optional<FeatureValue>()> want_now = {};
};

std::string to_text(const FeatureValue& v) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::string>)
          return x;
        else if constexpr (std::is_same_v<T, bool>)
          return x ? "true" : "false";
        else if constexpr (std::is_same_v<T, double>)
          return fmt("%g", x);
        else
          return std::to_string(x);
      },
      v);
}

// " (within 0.05 dB + 1%)", empty for an exact comparison.
std::string tolerance_text(const Tolerance& t, const char* unit) {
  if (t.absolute == 0 && t.relative == 0) return {};
  std::string s = " (within ";
  if (t.absolute != 0) s += fmt("%g", t.absolute) + unit + (t.relative != 0 ? " + " : "");
  if (t.relative != 0) s += fmt("%g", t.relative * 100) + "%";
  return s + ")";
}

bool matches(const FeatureValue& got, const FeatureValue& want, const Tolerance& t) {
  const auto number = [](const FeatureValue& v) -> std::optional<double> {
    if (const auto* i = std::get_if<int64_t>(&v)) return static_cast<double>(*i);
    if (const auto* d = std::get_if<double>(&v)) return *d;
    return std::nullopt;
  };
  const std::optional<double> g = number(got), w = number(want);
  if (g && w) return std::abs(*g - *w) <= t.absolute + t.relative * std::abs(*w);
  return got == want;
}

void record(AravisSource::Applied* a, const AppliedField& into, const FeatureValue& got) {
  std::visit(
      [&](auto field) {
        if constexpr (!std::is_same_v<decltype(field), std::monostate>) {
          auto& to = a->*field;
          using To = std::decay_t<decltype(to)>;
          std::visit(
              [&](const auto& v) {
                using From = std::decay_t<decltype(v)>;
                if constexpr (std::is_same_v<To, std::string> == std::is_same_v<From, std::string>)
                  to = static_cast<To>(v);
              },
              got);
        }
      },
      into);
}

// Whether the camera has `feature`; where Aravis maps an SFNC feature to vendors' ones, asked
// the way it does.
bool camera_has(ArvCamera* camera, const char* feature) {
  const std::string f = feature;
  GError* error = nullptr;
  bool has = false;
  if (f == "Gain")
    has = arv_camera_is_gain_available(camera, &error);
  else if (f == "AcquisitionFrameRate")
    has = arv_camera_is_frame_rate_available(camera, &error);
  else if (f == "TriggerSoftware")
    has = arv_camera_is_software_trigger_supported(camera, &error);
  else if (f == "OffsetX" || f == "OffsetY")
    has = arv_camera_is_region_offset_available(camera, &error);
  else
    has = arv_camera_is_feature_available(camera, feature, &error);
  g_clear_error(&error);
  // Aravis names the bootstrap register's GevSCPD ArvGevSCPD where the camera's XML lacks it.
  return has || (f == "GevSCPD" && camera_has(camera, "ArvGevSCPD"));
}

void write_value(ArvCamera* camera, Via via, const char* name, const FeatureValue& v,
                 GError** error) {
  switch (via) {
    case Via::kExposureTime:
      return arv_camera_set_exposure_time(camera, std::get<double>(v), error);
    case Via::kGain:
      return arv_camera_set_gain(camera, std::get<double>(v), error);
    case Via::kFrameRate:
      return arv_camera_set_frame_rate(camera, std::get<double>(v), error);
    case Via::kPacketSize:
      return arv_camera_gv_set_packet_size(camera, static_cast<gint>(std::get<int64_t>(v)), error);
    case Via::kPacketDelay:
      return arv_camera_gv_set_packet_delay(camera, std::get<int64_t>(v), error);
    case Via::kClearTriggers:
      return arv_camera_clear_triggers(camera, error);
    case Via::kTrigger:
      return arv_camera_set_trigger(camera, std::get<std::string>(v).c_str(), error);
    case Via::kFeature:
      break;
  }
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, int64_t>)
          arv_camera_set_integer(camera, name, x, error);
        else if constexpr (std::is_same_v<T, double>)
          arv_camera_set_float(camera, name, x, error);
        else if constexpr (std::is_same_v<T, std::string>)
          arv_camera_set_string(camera, name, x.c_str(), error);
        else
          arv_camera_set_boolean(camera, name, x ? TRUE : FALSE, error);
      },
      v);
}

// The camera's value, of the kind of `like`.
FeatureValue read_value(ArvCamera* camera, Via via, const char* name, const FeatureValue& like,
                        GError** error) {
  switch (via) {
    case Via::kExposureTime:
      return arv_camera_get_exposure_time(camera, error);
    case Via::kGain:
      return arv_camera_get_gain(camera, error);
    case Via::kFrameRate:
      return arv_camera_get_frame_rate(camera, error);
    case Via::kPacketSize:
      return static_cast<int64_t>(arv_camera_gv_get_packet_size(camera, error));
    case Via::kPacketDelay:
      return static_cast<int64_t>(arv_camera_gv_get_packet_delay(camera, error));
    case Via::kClearTriggers:
    case Via::kTrigger:
    case Via::kFeature:
      break;
  }
  return std::visit(
      [&](const auto& x) -> FeatureValue {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, int64_t>) {
          return static_cast<int64_t>(arv_camera_get_integer(camera, name, error));
        } else if constexpr (std::is_same_v<T, double>) {
          return arv_camera_get_float(camera, name, error);
        } else if constexpr (std::is_same_v<T, std::string>) {
          const char* s = arv_camera_get_string(camera, name, error);
          return std::string(s != nullptr ? s : "");
        } else {
          return arv_camera_get_boolean(camera, name, error) != FALSE;
        }
      },
      like);
}

// Why the camera's bounds, increment or enumeration entries exclude `v`; empty where they allow
// it or cannot be read (the set then says).
std::string excluded(ArvCamera* camera, const char* name, const FeatureValue& v, const char* unit) {
  GError* error = nullptr;
  if (const auto* i = std::get_if<int64_t>(&v)) {
    gint64 lo = 0, hi = 0;
    arv_camera_get_integer_bounds(camera, name, &lo, &hi, &error);
    if (!take_error(&error).empty()) return {};
    const gint64 inc = arv_camera_get_integer_increment(camera, name, &error);
    g_clear_error(&error);
    if (*i < lo || *i > hi)
      return "the camera allows " + std::to_string(lo) + ".." + std::to_string(hi) + unit;
    if (inc > 1 && (*i - lo) % inc != 0)
      return "the camera takes steps of " + std::to_string(inc) + unit + " from " +
             std::to_string(lo);
  } else if (const auto* s = std::get_if<std::string>(&v)) {
    guint n = 0;
    const char** entries =
        arv_camera_dup_available_enumerations_as_strings(camera, name, &n, &error);
    std::string offered;
    bool has = false;
    for (guint k = 0; entries != nullptr && k < n; ++k) {
      if (entries[k] == nullptr) continue;
      offered += (offered.empty() ? "" : ", ") + std::string(entries[k]);
      has = has || *s == entries[k];
    }
    g_free(entries);
    if (take_error(&error).empty() && n > 0 && !has) return "the camera offers " + offered;
  }
  return {};
}

constexpr OptionChoice kPtpTimescaleChoices[] = {
    {"tai", static_cast<int>(PtpTimescale::kTai)},
    {"utc", static_cast<int>(PtpTimescale::kUtc)},
    {"arbitrary", static_cast<int>(PtpTimescale::kArbitrary)}};

constexpr OptionChoice kPacketSocketChoices[] = {{"auto", static_cast<int>(PacketSocket::kAuto)},
                                                 {"true", static_cast<int>(PacketSocket::kOn)},
                                                 {"false", static_cast<int>(PacketSocket::kOff)}};

// Whether this process may open a packet socket (CAP_NET_RAW in its network namespace), as
// Aravis' packet-socket stream does.
bool packet_socket_permitted() {
  const int fd = socket(AF_PACKET, SOCK_RAW | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  close(fd);
  return true;
}

// The interface through which the kernel routes to `address` (IPv4), and its MTU: a UDP socket
// connected there (no packet is sent) has the route's source address. False where there is no
// route or the interface cannot be told.
bool interface_towards(const std::string& address, std::string* name, int* mtu) {
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(3956);
  if (inet_pton(AF_INET, address.c_str(), &to.sin_addr) != 1) return false;
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in local{};
  socklen_t len = sizeof local;
  bool found = false;
  if (connect(fd, reinterpret_cast<const sockaddr*>(&to), sizeof to) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&local), &len) == 0) {
    ifaddrs* list = nullptr;
    if (getifaddrs(&list) == 0) {
      for (const ifaddrs* i = list; i != nullptr && !found; i = i->ifa_next) {
        if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET) continue;
        if (reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr.s_addr !=
            local.sin_addr.s_addr)
          continue;
        ifreq req{};
        std::snprintf(req.ifr_name, sizeof req.ifr_name, "%s", i->ifa_name);
        if (ioctl(fd, SIOCGIFMTU, &req) == 0) {
          *name = i->ifa_name;
          *mtu = req.ifr_mtu;
          found = true;
        }
      }
      freeifaddrs(list);
    }
  }
  close(fd);
  return found;
}

// A float feature's readback passes within this share of the value asked (cameras quantise).
constexpr double kFeatureFloatTolerance = 1e-3;

// One entry of the camera's `features` list, as `arv-tool control` applies it (Aravis'
// set-from-string: an integer in decimal or 0x hex, a float, true/false/1/0, an enumeration
// entry, a string) and then read back and compared; a command is executed. Empty when it
// was, else what went wrong; *readback: NAME=VALUE as read back, or NAME for a command.
std::string apply_feature(ArvCamera* camera, const std::string& text, std::string* readback) {
  FeatureSetting f;
  if (std::string why = parse_feature_setting(text, &f); !why.empty()) return why;
  const std::string entry = "features entry \"" + text + "\"";
  ArvGcNode* node = arv_device_get_feature(arv_camera_get_device(camera), f.name.c_str());
  if (node == nullptr || !ARV_IS_GC_FEATURE_NODE(node))
    return entry + ": the camera has no feature " + f.name;
  auto* feature = ARV_GC_FEATURE_NODE(node);
  GError* error = nullptr;
  const bool available = arv_gc_feature_node_is_available(feature, &error) != FALSE;
  if (std::string e = take_error(&error); !e.empty() || !available)
    return entry + ": " + f.name + " is not available on the camera now" +
           (e.empty() ? "" : " (" + e + ")");
  if (ARV_IS_GC_COMMAND(node)) {
    if (f.value) return entry + ": " + f.name + " is a command; give it without a value";
    arv_gc_command_execute(ARV_GC_COMMAND(node), &error);
    if (std::string e = take_error(&error); !e.empty()) return entry + ": refused: " + e;
    *readback = f.name;
    return {};
  }
  if (!f.value) return entry + ": " + f.name + " is no command; give it a value, NAME=VALUE";
  // Aravis writes a read-only feature's register unless told to check; a camera would refuse.
  const ArvGcAccessMode access = arv_gc_feature_node_get_actual_access_mode(feature);
  if (access == ARV_GC_ACCESS_MODE_RO)
    return entry + ": refused: " + f.name + " is read-only on the camera";
  arv_gc_feature_node_set_value_from_string(feature, f.value->c_str(), &error);
  if (std::string e = take_error(&error); !e.empty()) return entry + ": refused: " + e;
  const char* got_c = arv_gc_feature_node_get_value_as_string(feature, &error);
  if (std::string e = take_error(&error); !e.empty() || got_c == nullptr)
    return entry + ": the camera does not read it back (" + e + ")";
  const std::string got = got_c;
  bool same = got == *f.value;
  if (ARV_IS_GC_INTEGER(node) && !ARV_IS_GC_ENUMERATION(node)) {
    same =
        g_ascii_strtoll(got.c_str(), nullptr, 0) == g_ascii_strtoll(f.value->c_str(), nullptr, 0);
  } else if (ARV_IS_GC_FLOAT(node)) {
    const double want = g_ascii_strtod(f.value->c_str(), nullptr);
    same = std::abs(g_ascii_strtod(got.c_str(), nullptr) - want) <=
           kFeatureFloatTolerance * std::abs(want);
  } else if (ARV_IS_GC_BOOLEAN(node)) {
    const auto truth = [](const std::string& v) {
      return g_ascii_strcasecmp(v.c_str(), "true") == 0 || v == "1";
    };
    same = truth(got) == truth(*f.value);
  }
  if (!same)
    return entry + ": " + f.name + " expected " + *f.value +
           (ARV_IS_GC_FLOAT(node) ? fmt(" (within %g%%)", kFeatureFloatTolerance * 100) : "") +
           ", the camera reports " + got;
  *readback = f.name + "=" + got;
  return {};
}

}  // namespace

StreamSocketChoice choose_stream_socket(PacketSocket mode, int64_t payload_bytes,
                                        int64_t socket_buffer_bytes, int64_t rmem_max,
                                        bool permitted) {
  const std::string no_cap = "no packet socket without CAP_NET_RAW";
  if (mode == PacketSocket::kOff) return {false, "UDP sockets (packet_socket false)"};
  if (mode == PacketSocket::kOn)
    return permitted ? StreamSocketChoice{true, "a packet socket (packet_socket true)"}
                     : StreamSocketChoice{false, "UDP sockets: packet_socket true, but " + no_cap};
  const int64_t asked = socket_buffer_bytes > 0 ? socket_buffer_bytes : payload_bytes;
  const int64_t buffer = rmem_max >= 0 ? std::min(asked, rmem_max) : asked;
  const std::string sizes =
      "a receive buffer of " + std::to_string(buffer) + " bytes (socket_buffer_bytes " +
      std::to_string(socket_buffer_bytes) + ", net.core.rmem_max " +
      (rmem_max >= 0 ? std::to_string(rmem_max) : std::string("unknown")) + ")";
  const std::string frames = "two frames of " + std::to_string(payload_bytes) + " bytes";
  if (buffer >= 2 * payload_bytes)
    return {false, "UDP sockets (packet_socket auto): " + sizes + " holds " + frames +
                       ", and they add none of the packet socket's up to 5 ms of latency"};
  const std::string raise = "; sysctl net.core.rmem_max=" + std::to_string(2 * payload_bytes) +
                            " would let UDP sockets take them";
  if (permitted)
    return {true, "a packet socket (packet_socket auto): " + sizes + " holds less than " + frames +
                      raise + ", without the packet socket's up to 5 ms of latency"};
  return {false, "UDP sockets (packet_socket auto), although " + sizes + " holds less than " +
                     frames + ": " + no_cap + "; expect lost frames" + raise};
}

int64_t pulses_missed(int64_t dt_ns, int64_t period_ns, uint64_t previous_id, uint64_t id) {
  constexpr int64_t kMaxSpan = 30000;  // periods: below the 16-bit counter's 65535
  if (period_ns <= 0 || dt_ns <= 0 || dt_ns / period_ns > kMaxSpan) return 0;
  const int64_t pulses = (dt_ns + period_ns / 2) / period_ns;
  int64_t exposed = 0;
  if (previous_id > 65535 || id > 65535) {
    if (id <= previous_id) return 0;
    exposed = static_cast<int64_t>(std::min<uint64_t>(id - previous_id, kMaxSpan + 1));
  } else {
    // 1..65535, 0 skipped: one step past 65535 is 1.
    exposed = (static_cast<int64_t>(id) - static_cast<int64_t>(previous_id) + 65535) % 65535;
  }
  return std::max<int64_t>(0, pulses - exposed);
}

std::string packet_size_problem(int packet_size, int mtu, const std::string& interface_name) {
  if (packet_size <= mtu) return {};
  return "packet_size " + std::to_string(packet_size) + " does not fit the MTU " +
         std::to_string(mtu) + " of " + interface_name +
         ", the interface that reaches the camera: every stream packet would be lost. Enable "
         "jumbo frames (ip link set " +
         interface_name + " mtu " + std::to_string(packet_size) +
         ", and on every switch between) or set packet_size to at most " + std::to_string(mtu);
}

const OptionSection<AcquisitionOptions>& acquisition_options_section() {
  using O = AcquisitionOptions;
  static const OptionSection<O> section{
      "acquisition",
      {
          option<O>("packet_delay_ns", &O::packet_delay_ns, at_least(0),
                    "inter-packet delay (GevSCPD)"),
          option<O>("socket_buffer_bytes", &O::socket_buffer_bytes,
                    at_least(0, "0: Aravis' auto mode"),
                    "stream socket receive buffer (0: Aravis' auto mode, one frame, which loses "
                    "frames of two cameras on plain UDP sockets); the kernel clamps it to "
                    "`net.core.rmem_max`",
                    "integer >= 0"),
          option<O>("packet_resend", &O::packet_resend, any_value(),
                    "ask the camera to resend missing packets"),
          option<O>("packet_timeout_ms", &O::packet_timeout_ms, positive(),
                    "Aravis' packet timeout before a resend request (less than "
                    "`frame_retention_ms`, or no resend is ever asked)"),
          option<O>("frame_retention_ms", &O::frame_retention_ms, positive(),
                    "how long Aravis keeps an incomplete frame; it completes frames in order, so "
                    "an incomplete frame holds back the frames after it this long"),
          option<O>("open_timeout_s", &O::open_timeout_s, positive(),
                    "how long a camera may take to answer at start-up (then exit 2 naming it)"),
          option<O>("first_frame_timeout_s", &O::first_frame_timeout_s, positive(),
                    "how long a (re)started camera may take to send its first frame"),
          option<O>("reconnect_initial_s", &O::reconnect_initial_s, positive(),
                    "first reconnect backoff; doubles per attempt"),
          option<O>("reconnect_max_s", &O::reconnect_max_s, positive(), "longest reconnect backoff",
                    "number >= `reconnect_initial_s`"),
          option<O>("rediscover_after_s", &O::rediscover_after_s, positive(),
                    "a camera configured by serial that has not answered at its last address for "
                    "this long is looked for by serial (a ~1 s discovery, repeated at this "
                    "interval) and reopened wherever it answers"),
          option<O>("lost_after_periods", &O::lost_after_periods, at_least(1),
                    "a camera that sends nothing for this many frame periods, and still nothing "
                    "at a second look 2 ms later, is lost: DEGRADED health at once, then "
                    "reconnected"),
          option<O>("thread_priority", &O::thread_priority, in_range(0, 99),
                    "SCHED_RR priority of the stream threads (nice -10 where not permitted; 0 "
                    "leaves them alone)"),
          choice_option("packet_socket", &O::packet_socket, kPacketSocketChoices,
                        "how Aravis receives the streams: `true` through a packet socket where "
                        "it may (CAP_NET_RAW): no socket buffer to size, less CPU, but Aravis "
                        "hands the socket's packets over in 2 MiB blocks, a partly filled block "
                        "after a 5 ms timer, so a frame reaches the pipeline up to 5 ms after "
                        "its last packet; `false` through plain UDP sockets, which need a "
                        "receive buffer (`socket_buffer_bytes`, clamped to "
                        "`net.core.rmem_max`) of two frames per camera; `auto` chooses per "
                        "camera: UDP sockets where that buffer holds two frames, else the packet "
                        "socket, and logs which and why"),
          option<O>("center_roi", &O::center_roi, any_value(),
                    "centre the sensor ROI (the configured resolution) on the sensor, else at "
                    "offset 0, 0"),
          choice_option("ptp_timescale", &O::ptp_timescale, kPtpTimescaleChoices,
                        "cameras on `time_source: ptp`: the PTP master's timescale: `tai` (a "
                        "grandmaster with a TAI reference; frame time = camera time - "
                        "`tai_minus_utc_s`), `utc`, or `arbitrary` (no reference: each camera's "
                        "PTP clock is mapped to the host by latches, as `time_source: latch` "
                        "does)"),
          option<O>("tai_minus_utc_s", &O::tai_minus_utc_s, in_range(0, 100),
                    "TAI - UTC in seconds (37 since 2017), for `ptp_timescale: tai`"),
          option<O>("ptp_max_offset_us", &O::ptp_max_offset_us, positive(),
                    "a PTP camera is synchronised while it is a Slave whose |offset from master| "
                    "is below this; no pose before every PTP camera is, and its poses are "
                    "DEGRADED (CLOCK_IN_DOUBT) while it is not"),
          option<O>("ptp_uncertainty_us", &O::ptp_uncertainty_us, at_least(0),
                    "1-sigma of a synchronised PTP camera's time beyond its offset from master "
                    "(path asymmetry and timestamping, which the offset does not show)"),
      },
      [](const O& o) -> OptionError {
        if (!(o.reconnect_max_s >= o.reconnect_initial_s))
          return {"reconnect_max_s", "expected a number >= reconnect_initial_s = " +
                                         format_number(o.reconnect_initial_s) + ", found " +
                                         format_number(o.reconnect_max_s)};
        return {};
      }};
  return section;
}

std::string AcquisitionOptions::check() const {
  return check_options(acquisition_options_section(), *this);
}

namespace {

struct CameraState {
  AravisSource::Impl* impl = nullptr;
  int index = 0;
  Camera cfg;
  std::string label;  // "camera cam1 (serial SIM-CAM1, address 127.0.0.1)"
  int64_t period_ns = 0;
  int64_t lost_after_ns = 0;

  // The connection: built and torn down by start(), the keeper and stop(); the camera pointer
  // is also read by the camera's software-trigger thread under control_mu.
  Connection conn;
  std::mutex control_mu;
  std::string address;  // where reconnects go (the address it was found at)

  // Geometry of the frames the stream thread expects (set before it starts).
  int width = 0, height = 0;
  PixelFormat format = PixelFormat::kMono8;
  ArvPixelFormat arv_format = ARV_PIXEL_FORMAT_MONO_8;
  int64_t exposure_ns = 0;

  std::thread stream_thread;
  std::atomic<bool> stream_run{false};
  // Software trigger: its own thread per camera, so that one camera's slow acknowledgement
  // never costs another camera its instants.
  std::thread trigger_thread;
  std::atomic<int64_t> missed_triggers{0};
  std::thread keeper;
  std::mutex keeper_mu;
  std::condition_variable keeper_cv;
  bool lost_pending = false;  // keeper_mu
  double backoff_s = 0;       // keeper only

  mutable std::mutex applied_mu;
  AravisSource::Applied applied;

  // Watchdog.
  std::atomic<bool> streaming{false};
  std::atomic<ArvStream*> watch_stream{nullptr};
  std::atomic<int64_t> last_frame_mono{0};     // complete frame popped
  std::atomic<int64_t> last_activity_mono{0};  // a frame started (Aravis' receive thread)
  std::atomic<int64_t> grace_until_mono{0};    // first frame after (re)start
  std::atomic<bool> got_frame{false};          // since the last (re)start
  int64_t watch_underruns = 0;                 // watchdog only
  int64_t silent_seen_mono = 0;                // watchdog only: first look past the deadline

  // Health.
  std::atomic<bool> connected{false};
  std::atomic<int64_t> frames{0}, incomplete{0}, timeouts{0}, other_failures{0}, queue_drops{0};
  // (missed_triggers, above, also counts as a drop.)
  std::atomic<int64_t> underruns{0}, missing_packets{0}, resend_requests{0};
  std::atomic<int64_t> last_frame_ns{0};
  std::atomic<int32_t> reconnects{0};
  // Stream statistics of the streams retired so far (stream thread / keeper, never at once).
  int64_t base_underruns = 0, base_missing = 0, base_resend = 0;

  // Buffers of this camera lent out now (all its streams).
  std::shared_ptr<std::atomic<int>> lent = std::make_shared<std::atomic<int>>(0);

  // The camera's clock (time_source latch): ticks per second, the fit of host against camera
  // time (the clock thread latches, the stream thread maps), latches that failed.
  std::atomic<uint64_t> tick_hz{0};  // set by each (re)connection's sync, read by the latches
  mutable std::mutex clock_mu;
  ClockMap clock_map;  // clock_mu
  std::thread clock_thread;
  std::atomic<int64_t> latch_failures{0}, unsynced_frames{0};

  // PTP (time_source ptp): the names the camera gives it (found at each connection), and its
  // data set as the PTP thread last read it (every kPtpReadNs).
  PtpNames ptp_names;  // ptp_names_mu: set at each connection, read by the PTP thread
  std::thread ptp_thread;
  std::atomic<bool> ptp_synced{false};     // the latest read: Slave within ptp_max_offset_us
  std::atomic<int64_t> ptp_read_ns{0};     // host time of the latest read (0: none yet)
  std::atomic<int64_t> ptp_synced_ns{0};   // ... of the latest synchronised one (0: none yet)
  std::atomic<double> ptp_offset_ns{0.0};  // offset from master, the latest read
  std::atomic<int64_t> ptp_failures{0};    // reads that failed
  // Frames whose PTP time was far from their arrival (a camera whose clock is not, or no longer,
  // on the master's timescale; a host whose clock is not on it): left out, as unsynced ones.
  std::atomic<int64_t> ptp_wrong_time{0};
  std::mutex ptp_names_mu;

  // Priority of Aravis' receive thread, from the INIT callback: 0 unknown, 1 raised, 2 not.
  std::atomic<int> arv_thread_priority{0};
  std::string arv_thread_priority_text;  // written before arv_thread_priority (release)
  bool priority_logged = false;          // stream thread only
};

}  // namespace

struct AravisSource::Impl {
  Rig rig;
  AcquisitionOptions options;
  LogFunction log_fn;
  std::mutex log_mu;
  std::vector<std::unique_ptr<CameraState>> cams;
  FrameSink* sink = nullptr;
  bool started = false;
  std::atomic<bool> stopping{false};

  std::thread watchdog;
  std::mutex watchdog_mu;
  std::condition_variable watchdog_cv;

  std::mutex trigger_mu;  // the software-trigger threads' sleeps (stop wakes them)
  std::condition_variable trigger_cv;

  std::mutex event_mu;  // one event at a time to the sink

  // Threads finalising the Aravis objects of connections to cameras that no longer answer
  // (reap()). Each says when it is done; the next reap() joins the finished ones, stop() all.
  struct Reaper {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::mutex reaper_mu;
  std::vector<Reaper> reapers;  // guarded by reaper_mu

  // Takes the reapers out of `reapers` (the finished ones only, unless `all`) and joins them.
  void join_reapers(bool all) {
    std::vector<Reaper> joining;
    {
      std::lock_guard<std::mutex> lock(reaper_mu);
      for (auto it = reapers.begin(); it != reapers.end();) {
        if (all || it->done->load(std::memory_order_acquire)) {
          joining.push_back(std::move(*it));
          it = reapers.erase(it);
        } else {
          ++it;
        }
      }
    }
    if (all && !joining.empty())
      log(kLogInfo, "waiting for the Aravis teardown of " + std::to_string(joining.size()) +
                        " lost connection(s) (GVCP timeouts)");
    for (Reaper& r : joining) r.thread.join();
  }

  void log(int level, const std::string& line) {
    std::lock_guard<std::mutex> lock(log_mu);
    if (log_fn) {
      log_fn(level, line);
    } else {
      std::fprintf(stderr, "<%d>%s\n", level, line.c_str());
      std::fflush(stderr);
    }
  }

  void emit(int camera, CameraEvent e) {
    std::lock_guard<std::mutex> lock(event_mu);
    if (sink != nullptr) sink->on_camera_event(camera, e);
  }

  // --- opening and configuring (throw std::runtime_error; the caller names the camera) ---
  ArvCamera* open_at_start(CameraState& c, int64_t deadline_mono);
  void configure(CameraState& c, ArvCamera* camera);
  void apply(CameraState& c, ArvCamera* camera, const Setting& s, Applied* a);
  void open_stream(CameraState& c, Connection* conn);
  void create_stream(CameraState& c, Connection* conn);
  void add_buffers(CameraState& c, Connection* conn);
  void start_acquisition(CameraState& c, Connection* conn);
  bool reconnect_once(CameraState& c, std::string* why);
  void install(CameraState& c, Connection conn);
  // Whether the camera still answers GVCP: find out (kProbe) or already known.
  enum class Liveness { kProbe, kAlive, kDead };
  void teardown(CameraState& c, Connection conn, Liveness liveness);

  static void stream_callback(void* user_data, ArvStreamCallbackType type, ArvBuffer* buffer);
  void run_stream(CameraState* c, ArvStream* stream, StreamContext* ctx, InfoIds info);
  void update_stats(CameraState& c, ArvStream* stream, const InfoIds& info);
  void run_keeper(CameraState* c);
  void run_watchdog();
  void run_trigger(CameraState* c);
  // Latches of the camera's counter (time_source latch): one, bracketed by host reads; the
  // initial burst of a (re)connection (throws std::runtime_error when the camera answers too
  // few); the clock thread's latches four times a second.
  bool latch_once(CameraState& c, ArvCamera* camera, LatchSample* out, std::string* why);
  // Whether the camera's clock is mapped by latches: time_source latch, or ptp on an arbitrary
  // timescale.
  bool latches_clock(const CameraState& c) const {
    return c.cfg.time_source == TimeSource::kLatch ||
           (c.cfg.time_source == TimeSource::kPtp &&
            options.ptp_timescale == PtpTimescale::kArbitrary);
  }
  // time_source ptp: at each (re)connection, finds the camera's PTP names and enables PTP
  // (throws std::runtime_error naming the camera when it has none or refuses); the PTP thread
  // reads its data set; a frame's time and 1-sigma from its PTP stamp (false: not on the
  // master's timescale, or never synchronised since the connection).
  void setup_ptp(CameraState& c, ArvCamera* camera);
  bool read_ptp(CameraState& c, ArvCamera* camera, std::string* status, double* offset_ns,
                std::string* why);
  void run_ptp(CameraState* c);
  bool ptp_frame_time(CameraState& c, int64_t camera_ns, int64_t arrival_ns, int64_t* host_ns,
                      double* sigma_ns) const;
  double ptp_sigma_ns(const CameraState& c, int64_t at_ns) const;
  void sync_clock(CameraState& c, ArvCamera* camera);
  void run_clock(CameraState* c);
  void log_clock(CameraState& c, const char* what);
  void reap(ArvStream* stream, ArvCamera* camera, const std::string& label);
};

// --- opening ---

ArvCamera* AravisSource::Impl::open_at_start(CameraState& c, int64_t deadline) {
  const Camera& cam = c.cfg;
  std::string serial_note, user_note, address_note;
  for (;;) {
    GError* error = nullptr;
    if (!cam.serial.empty() && deadline - mono_ns() >= kDiscoveryNs) {
      const Discovered found = discover_serial(cam.serial);
      const std::string& id = found.device_id;
      if (!id.empty() && !found.address.empty() && !cam.address.empty() &&
          cam.address != found.address)
        log(kLogWarning, c.label + ": serial " + cam.serial + " found at " + found.address +
                             ", not at the configured address " + cam.address +
                             "; using the serial's");
      if (!id.empty()) {
        ArvCamera* camera = nullptr;
        {
          std::lock_guard<std::mutex> lock(arv_open_mutex());
          camera = arv_camera_new(id.c_str(), &error);
        }
        if (camera != nullptr) {
          std::lock_guard<std::mutex> lock(c.applied_mu);
          c.applied.device_id = id;
          c.applied.opened_by = "serial";
          return camera;
        }
        serial_note = "serial " + cam.serial + ": device " + id +
                      " found but not opened: " + take_error(&error);
      } else {
        serial_note = "serial " + cam.serial + ": not among the " + std::to_string(found.devices) +
                      " devices Aravis discovered";
      }
    }
    if (!cam.user_id.empty() && deadline - mono_ns() >= kDiscoveryNs) {
      ArvCamera* camera = nullptr;
      {
        std::lock_guard<std::mutex> lock(arv_open_mutex());
        camera = arv_camera_new(cam.user_id.c_str(), &error);
      }
      if (camera != nullptr) {
        std::lock_guard<std::mutex> lock(c.applied_mu);
        c.applied.device_id = cam.user_id;
        c.applied.opened_by = "user id";
        return camera;
      }
      user_note = "user id " + cam.user_id + ": " + take_error(&error);
    }
    if (!cam.address.empty()) {
      const int64_t left_ms = (deadline - mono_ns()) / 1'000'000;
      const int probe_ms = static_cast<int>(std::clamp<int64_t>(left_ms, 1, 300));
      if (gvcp_answers(cam.address, probe_ms)) {
        ArvCamera* camera = nullptr;
        {
          std::lock_guard<std::mutex> lock(arv_open_mutex());
          camera = arv_camera_new(cam.address.c_str(), &error);
        }
        if (camera != nullptr) {
          std::lock_guard<std::mutex> lock(c.applied_mu);
          c.applied.device_id = cam.address;
          c.applied.opened_by = "address";
          return camera;
        }
        address_note = "address " + cam.address + ": answers GVCP but " + take_error(&error);
      } else {
        address_note = "address " + cam.address + ": no answer to GVCP (UDP " +
                       std::to_string(kGvcpPort) + ")";
      }
    }
    const int64_t now = mono_ns();
    if (now >= deadline) break;
    std::this_thread::sleep_for(
        std::chrono::nanoseconds(std::min<int64_t>(deadline - now, 100'000'000)));
  }
  std::string why;
  for (const std::string* n : {&serial_note, &user_note, &address_note})
    if (!n->empty()) why += (why.empty() ? "" : "; ") + *n;
  throw std::runtime_error(c.label + " did not answer within " +
                           fmt("%.1f", options.open_timeout_s) + " s (open_timeout_s): " + why);
}

void AravisSource::Impl::configure(CameraState& c, ArvCamera* camera) {
  using enum OnFault;
  const Camera& cam = c.cfg;
  GError* error = nullptr;
  auto fail = [&](const std::string& what) { throw std::runtime_error(c.label + ": " + what); };

  arv_camera_set_range_check_policy(camera, ARV_RANGE_CHECK_POLICY_ENABLE);
  // A camera left streaming (a crashed client) locks its transport-layer parameters.
  arv_camera_stop_acquisition(camera, &error);
  g_clear_error(&error);

  Applied a;
  {
    std::lock_guard<std::mutex> lock(c.applied_mu);
    a.device_id = c.applied.device_id;
    a.opened_by = c.applied.opened_by;
  }
  ArvDevice* device = arv_camera_get_device(camera);
  if (ARV_IS_GV_DEVICE(device)) {
    GSocketAddress* sa = arv_gv_device_get_device_address(ARV_GV_DEVICE(device));
    if (sa != nullptr && G_IS_INET_SOCKET_ADDRESS(sa)) {
      gchar* s =
          g_inet_address_to_string(g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(sa)));
      if (s != nullptr) a.address = s;
      g_free(s);
    }
  }
  if (a.address.empty()) a.address = cam.address;

  const bool gv = ARV_IS_GV_DEVICE(device);
  if (gv) {
    // Host-side (used when the stream is made). Keep the configured packet size: Aravis'
    // negotiation would shrink it where test packets are not answered (the fake camera ignores
    // them) rather than say so.
    arv_camera_gv_set_packet_size_adjustment(camera, ARV_GV_PACKET_SIZE_ADJUSTMENT_NEVER);
    // Jumbo packets on an interface without jumbo frames never arrive: say so now, not as a
    // camera that streams nothing.
    std::string interface_name;
    int mtu = 0;
    if (interface_towards(a.address, &interface_name, &mtu))
      if (std::string p = packet_size_problem(cam.packet_size, mtu, interface_name); !p.empty())
        fail(p);
  }

  const char* want_format = pixel_format_name(cam.pixel_format);
  const bool free_run = cam.trigger == TriggerMode::kFreeRun;
  if (free_run) a.trigger_mode = "Off";  // also what a camera without TriggerMode does
  // A camera without binning is unbinned; without Gain, at 0 dB.
  const OnFault binning_absent = cam.binning == 1 ? kIgnore : kFail;
  const OnFault gain_absent = cam.gain_db == 0.0 ? kIgnore : kWarn;
  struct Axis {
    const char *binning, *offset, *size;
    int Applied::*binning_at;
    int Applied::*offset_at;
    int Applied::*size_at;
    int size_px;
  };
  const Axis axes[2] = {
      {"BinningHorizontal", "OffsetX", "Width", &Applied::binning_x, &Applied::offset_x,
       &Applied::width, cam.model.width},
      {"BinningVertical", "OffsetY", "Height", &Applied::binning_y, &Applied::offset_y,
       &Applied::height, cam.model.height},
  };
  // The camera's own control off where it has one: it would override the value set next.
  const auto auto_off = [](const char* name, std::vector<const char*> needs) {
    return Setting{.name = name,
                   .want = std::string("Off"),
                   .needs = std::move(needs),
                   .absent = kIgnore,
                   .refused = kWarn,
                   .read_back = Readback::kNone};
  };
  std::vector<Setting> table = {
      {.name = "PixelFormat", .want = std::string(want_format), .into = &Applied::pixel_format}};
  // Binning before the ROI: it sets how many delivered pixels the sensor has (SFNC: Width's
  // bounds and the offsets count binned pixels). A camera left binned by an earlier client is
  // reset to the configured binning, 1 included.
  for (const Axis& x : axes)
    table.push_back({.name = x.binning,
                     .want = int64_t{cam.binning},
                     .needs = {"BinningHorizontal", "BinningVertical"},
                     .absent = binning_absent,
                     .into = x.binning_at});
  // Offsets 0 first: Width's maximum is what OffsetX leaves of the sensor.
  std::vector<Setting> offsets;
  for (const Axis& x : axes)
    offsets.push_back({.name = x.offset,
                       .want = int64_t{0},
                       .needs = {x.offset},
                       .absent = kIgnore,
                       .refused = kIgnore,
                       .read_back = Readback::kRecord,
                       .into = x.offset_at});
  table.insert(table.end(), offsets.begin(), offsets.end());
  // The sensor ROI is the configured resolution.
  for (const Axis& x : axes)
    table.push_back({.name = x.size, .want = int64_t{x.size_px}, .into = x.size_at});
  if (options.center_roi) {
    for (size_t i = 0; i < offsets.size(); ++i) {
      Setting& o = offsets[i];
      const Axis& x = axes[i];
      o.refused = kWarn;
      o.fallback = "the ROI is left at offset 0, not centred";
      // In delivered (binned) pixels, from the binning applied; none where the sensor size
      // cannot be read.
      o.want_now = [&, i]() -> std::optional<FeatureValue> {
        GError* e = nullptr;
        gint sensor[2] = {0, 0};
        arv_camera_get_sensor_size(camera, &sensor[0], &sensor[1], &e);
        if (!take_error(&e).empty()) return std::nullopt;
        const int64_t inc =
            std::max<int64_t>(arv_camera_get_integer_increment(camera, x.offset, &e), 1);
        g_clear_error(&e);
        const int free_px = sensor[i] / a.*x.binning_at - x.size_px;
        return std::max(0, free_px / 2) / inc * inc;
      };
    }
    table.insert(table.end(), offsets.begin(), offsets.end());
  }
  if (free_run) {
    table.push_back({.name = "TriggerMode",
                     .want = std::string("Off"),
                     .via = Via::kClearTriggers,
                     .needs = {"TriggerMode"},
                     .absent = kIgnore,
                     .into = &Applied::trigger_mode});
    table.push_back({.name = "AcquisitionFrameRateEnable",
                     .want = true,
                     .needs = {"AcquisitionFrameRate", "AcquisitionFrameRateEnable"},
                     .absent = kIgnore,
                     .refused = kIgnore,
                     .read_back = Readback::kNone});
    table.push_back({.name = "AcquisitionFrameRate",
                     .want = cam.rate_hz,
                     .unit = " Hz",
                     .via = Via::kFrameRate,
                     .needs = {"AcquisitionFrameRate"},
                     .absent = kWarn,
                     .refused = kWarn,
                     .tolerance = {.relative = 0.005},
                     .into = &Applied::frame_rate_hz,
                     .fallback = "it free-runs at its own rate"});
  } else {
    const bool software = cam.trigger == TriggerMode::kSoftware;
    std::vector<const char*> needs = {"TriggerMode"};
    if (software) needs.push_back("TriggerSoftware");
    table.push_back({.name = "TriggerSource",
                     .want = software ? std::string("Software")
                                      : "Line" + std::to_string(trigger_line(cam.trigger)),
                     .via = Via::kTrigger,
                     .needs = needs});
    table.push_back({.name = "TriggerMode",
                     .want = std::string("On"),
                     .set = false,
                     .into = &Applied::trigger_mode});
    if (!software)
      table.push_back({.name = "TriggerActivation",
                       .want = std::string("RisingEdge"),
                       .needs = {"TriggerActivation"},
                       .absent = kIgnore,
                       .set = false,
                       .refused = kWarn});
  }
  table.push_back(auto_off("ExposureAuto", {"ExposureAuto"}));
  table.push_back({.name = "ExposureTime",
                   .want = cam.exposure_us,
                   .unit = " us",
                   .via = Via::kExposureTime,
                   .tolerance = {.relative = 0.01},
                   .into = &Applied::exposure_us});
  table.push_back(auto_off("GainAuto", {"Gain", "GainAuto"}));
  // dB; a camera with only GainRaw takes the number as it is.
  table.push_back({.name = "Gain",
                   .want = cam.gain_db,
                   .unit = " dB",
                   .via = Via::kGain,
                   .needs = {"Gain"},
                   .absent = gain_absent,
                   .refused = kWarn,
                   .tolerance = {.absolute = 0.05, .relative = 0.01},
                   .into = &Applied::gain_db});
  if (gv) {
    table.push_back({.name = "GevSCPSPacketSize",
                     .want = int64_t{cam.packet_size},
                     .via = Via::kPacketSize,
                     .refused = kWarn,
                     .into = &Applied::packet_size});
    // A delay asked for is tried whatever the camera lists; 0 is set where the camera has the
    // feature (undoing an earlier client's delay). Only recorded: ticks round it.
    const bool delay = options.packet_delay_ns > 0;
    table.push_back({.name = "GevSCPD",
                     .want = options.packet_delay_ns,
                     .unit = " ns",
                     .via = Via::kPacketDelay,
                     .needs = delay ? std::vector<const char*>{} : std::vector{"GevSCPD"},
                     .absent = kIgnore,
                     .refused = delay ? kWarn : kIgnore,
                     .read_back = Readback::kRecord,
                     .into = &Applied::packet_delay_ns});
  }
  table.push_back(
      {.name = "AcquisitionMode", .want = std::string("Continuous"), .read_back = Readback::kNone});
  for (const Setting& s : table) apply(c, camera, s, &a);
  // The user's own settings last, in their order (they may depend on one another: a selector,
  // then the feature it selects).
  for (const std::string& text : cam.features) {
    std::string readback;
    if (std::string why = apply_feature(camera, text, &readback); !why.empty()) fail(why);
    a.features.push_back(std::move(readback));
  }

  a.payload_bytes = arv_camera_get_payload(camera, &error);
  if (std::string e = take_error(&error); !e.empty()) fail("PayloadSize: " + e);
  if (gv) {
    // Host-side, used when the stream is made: it depends on the frame size.
    const StreamSocketChoice choice =
        choose_stream_socket(options.packet_socket, a.payload_bytes, options.socket_buffer_bytes,
                             read_rmem_max(), packet_socket_permitted());
    arv_camera_gv_set_stream_options(camera, choice.packet_socket
                                                 ? ARV_GV_STREAM_OPTION_NONE
                                                 : ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
    a.packet_socket = choice.packet_socket;
    a.stream_socket = choice.why;
  }
  const int64_t image_bytes =
      static_cast<int64_t>(cam.model.width) * cam.model.height * bytes_per_pixel(cam.pixel_format);
  if (a.payload_bytes < image_bytes)
    fail("PayloadSize " + std::to_string(a.payload_bytes) + " bytes is less than the " +
         std::to_string(image_bytes) + " bytes of a " + std::to_string(cam.model.width) + "x" +
         std::to_string(cam.model.height) + " " + want_format + " image");

  c.width = cam.model.width;
  c.height = cam.model.height;
  c.format = cam.pixel_format;
  c.arv_format =
      cam.pixel_format == PixelFormat::kMono16 ? ARV_PIXEL_FORMAT_MONO_16 : ARV_PIXEL_FORMAT_MONO_8;
  c.exposure_ns = std::llround(a.exposure_us * 1000.0);
  c.address = a.address;
  std::lock_guard<std::mutex> lock(c.applied_mu);
  c.applied = a;
}

// One row of configure()'s table: needs, value, checked, set, read back, compared.
void AravisSource::Impl::apply(CameraState& c, ArvCamera* camera, const Setting& s, Applied* a) {
  // `instead`: the row's fallback is what the camera does where the setting was not applied.
  const auto fault = [&](OnFault f, std::string what, bool instead) {
    if (f == OnFault::kIgnore) return;
    if (f == OnFault::kFail) throw std::runtime_error(c.label + ": " + what);
    if (instead && s.fallback != nullptr) what += std::string("; ") + s.fallback;
    log(kLogWarning, c.label + ": " + what);
  };
  FeatureValue want = s.want;
  const auto asked = [&] { return std::string(s.name) + " " + to_text(want) + s.unit; };
  for (const char* feature : s.needs)
    if (!camera_has(camera, feature))
      return fault(s.absent, asked() + " not applied: the camera has no " + feature, true);
  if (s.want_now) {
    std::optional<FeatureValue> now = s.want_now();
    if (!now) return;
    want = std::move(*now);
  }
  GError* error = nullptr;
  if (s.set) {
    std::string why = s.via == Via::kFeature ? excluded(camera, s.name, want, s.unit) : "";
    if (why.empty()) {
      write_value(camera, s.via, s.name, want, &error);
      why = take_error(&error);
    }
    if (!why.empty()) fault(s.refused, asked() + " refused: " + why, true);
  }
  if (s.read_back == Readback::kNone) return;
  const FeatureValue got = read_value(camera, s.via, s.name, want, &error);
  const std::string e = take_error(&error);
  if (e.empty()) record(a, s.into, got);
  if (s.read_back == Readback::kCompare && (!e.empty() || !matches(got, want, s.tolerance)))
    fault(s.refused,
          std::string(s.name) + ": expected " + to_text(want) + s.unit +
              tolerance_text(s.tolerance, s.unit) + ", the camera reports " +
              (e.empty() ? to_text(got) + s.unit : "nothing (" + e + ")"),
          false);
}

void AravisSource::Impl::open_stream(CameraState& c, Connection* conn) {
  // Aravis 0.8's packet-socket stream opens its socket for every packet of every interface and
  // attaches its address filter only later: a packet that comes in between (a GigE Vision
  // control packet to any camera on the link, say) is taken as the stream's first, and the
  // block id read from it (128 for a READREG command) makes the stream discard every frame
  // whose id lies up to 100 below it as "late". A real camera's block ids start at 1 after
  // AcquisitionStart, so that loses its first second of frames. Before acquisition starts no
  // packet belongs to the stream: one that it has taken in means a stream to be made anew.
  for (int attempt = 1;; ++attempt) {
    create_stream(c, conn);
    if (conn->info.received_packets < 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(kStreamSettleMs));
    const int64_t stray = info_value(conn->stream, conn->info.received_packets);
    if (stray == 0) break;
    if (attempt == kStreamAttempts) {
      log(kLogWarning, c.label + ": the new stream took in " + std::to_string(stray) +
                           " packets before acquisition started, " +
                           std::to_string(kStreamAttempts) +
                           " times in a row; keeping it (its first frames may be discarded)");
      break;
    }
    log(kLogInfo, c.label + ": the new stream took in " + std::to_string(stray) +
                      " packet(s) before acquisition started (not its own); making it anew");
    g_object_unref(conn->stream);
    conn->stream = nullptr;
  }
  add_buffers(c, conn);
  conn->ctx = new StreamContext;
  conn->ctx->stream = conn->stream;
  conn->ctx->lent = c.lent.get();
  conn->ctx->lent_owner = c.lent;
}

void AravisSource::Impl::create_stream(CameraState& c, Connection* conn) {
  GError* error = nullptr;
  conn->stream = arv_camera_create_stream(conn->camera, &Impl::stream_callback, &c, &error);
  if (conn->stream == nullptr)
    throw std::runtime_error(c.label + ": cannot create the stream: " + take_error(&error));
  g_clear_error(&error);
  if (ARV_IS_GV_STREAM(conn->stream)) {
    if (options.socket_buffer_bytes == 0)
      g_object_set(conn->stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, nullptr);
    else
      g_object_set(conn->stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED,
                   "socket-buffer-size", options.socket_buffer_bytes, nullptr);
    g_object_set(conn->stream, "packet-resend",
                 options.packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS
                                       : ARV_GV_STREAM_PACKET_RESEND_NEVER,
                 "packet-timeout",
                 static_cast<guint>(std::llround(options.packet_timeout_ms * 1e3)),
                 "frame-retention",
                 static_cast<guint>(std::llround(options.frame_retention_ms * 1e3)), nullptr);
  }
  conn->info = find_info_ids(conn->stream);
}

// The stream's pool, once the stream is the one kept (a pool costs time: ~1 s under a
// sanitizer).
void AravisSource::Impl::add_buffers(CameraState& c, Connection* conn) {
  int64_t payload = 0;
  {
    std::lock_guard<std::mutex> lock(c.applied_mu);
    payload = c.applied.payload_bytes;
  }
  const int n = std::max(1, c.cfg.buffers);
  for (int i = 0; i < n; ++i) {
    // Touched as they are made, a byte a page, before acquisition starts: a fresh pool is
    // untouched memory, and the first write of every page (~20 000 per camera) would otherwise
    // fall on Aravis' receive thread during the first frames (measured: it took most of the
    // daemon's CPU in its first 0.5 s, and the cameras' frames of those instants came late or
    // not at all).
    ArvBuffer* buffer = new_mapped_buffer(static_cast<size_t>(payload));
    if (buffer == nullptr)
      throw std::runtime_error(c.label + ": no memory for stream buffer " + std::to_string(i + 1) +
                               " of " + std::to_string(n) + " (" + std::to_string(payload) +
                               " bytes each): " + std::strerror(errno));
    arv_stream_push_buffer(conn->stream, buffer);
  }
}

void AravisSource::Impl::start_acquisition(CameraState& c, Connection* conn) {
  GError* error = nullptr;
  arv_camera_start_acquisition(conn->camera, &error);
  if (std::string e = take_error(&error); !e.empty())
    throw std::runtime_error(c.label + ": AcquisitionStart refused: " + e);
  conn->acquiring = true;
  // The first frame's deadline counts from here, not from when the stream thread starts (after
  // every camera has been started).
  c.grace_until_mono.store(mono_ns() + static_cast<int64_t>(options.first_frame_timeout_s * 1e9));
  std::lock_guard<std::mutex> lock(c.applied_mu);
  c.applied.acquisition_start_ns = realtime_ns();
}

// Makes `conn` the camera's connection and starts its stream thread; the watchdog then
// watches it.
void AravisSource::Impl::install(CameraState& c, Connection conn) {
  {
    std::lock_guard<std::mutex> lock(c.control_mu);
    c.conn = conn;
  }
  c.got_frame.store(false);
  c.last_frame_mono.store(0);
  c.last_activity_mono.store(0);
  c.watch_underruns = 0;
  c.silent_seen_mono = 0;
  c.stream_run.store(true);
  c.stream_thread = std::thread(&Impl::run_stream, this, &c, conn.stream, conn.ctx, conn.info);
  c.watch_stream.store(conn.stream);
  c.connected.store(true);
  c.streaming.store(true, std::memory_order_release);
  { std::lock_guard<std::mutex> lock(watchdog_mu); }
  watchdog_cv.notify_all();
}

// Stops the stream thread (when running) and releases `conn`. A camera that no longer answers
// GVCP (kDead, or found so by kProbe) is not asked to stop, and its Aravis objects are finalised
// on a reaper thread (each of their GVCP transactions costs Aravis 2.5 s with a dead camera).
void AravisSource::Impl::teardown(CameraState& c, Connection conn, Liveness liveness) {
  if (c.stream_thread.joinable()) {
    c.stream_run.store(false);
    c.stream_thread.join();
  }
  if (conn.stream != nullptr) {
    // Fold this stream's statistics into the camera's totals.
    c.base_underruns += info_value(conn.stream, conn.info.underruns);
    c.base_missing += info_value(conn.stream, conn.info.missing_packets);
    c.base_resend += info_value(conn.stream, conn.info.resend_requests);
    c.underruns.store(c.base_underruns);
    c.missing_packets.store(c.base_missing);
    c.resend_requests.store(c.base_resend);
  }
  if (conn.ctx != nullptr) {
    {
      std::lock_guard<std::mutex> lock(conn.ctx->mu);
      conn.ctx->stream = nullptr;
    }
    unref_context(conn.ctx);
  }
  if (conn.stream == nullptr && conn.camera == nullptr) return;
  const bool alive = liveness == Liveness::kAlive ||
                     (liveness == Liveness::kProbe &&
                      (c.address.empty() || gvcp_answers(c.address, kProbeTeardownMs)));
  if (alive) {
    if (conn.acquiring && conn.camera != nullptr) {
      GError* error = nullptr;
      arv_camera_stop_acquisition(conn.camera, &error);
      g_clear_error(&error);
    }
    if (conn.stream != nullptr) g_object_unref(conn.stream);
    if (conn.camera != nullptr) g_object_unref(conn.camera);
  } else if (conn.stream != nullptr || conn.camera != nullptr) {
    log(kLogInfo, c.label + ": does not answer; its Aravis objects are released in the background");
    reap(conn.stream, conn.camera, c.label);
  }
}

void AravisSource::Impl::reap(ArvStream* stream, ArvCamera* camera, const std::string& label) {
  // Finished reapers are joined here, not only at stop(): a daemon running for days would
  // otherwise keep every one (and its stack) to the end; a 60-minute soak ended with 64.
  join_reapers(false);
  auto done = std::make_shared<std::atomic<bool>>(false);
  std::lock_guard<std::mutex> lock(reaper_mu);
  reapers.push_back({std::thread([this, stream, camera, label, done] {
                       const int64_t t0 = mono_ns();
                       if (stream != nullptr) g_object_unref(stream);
                       if (camera != nullptr) g_object_unref(camera);
                       log(kLogDebug,
                           label + ": released the lost connection's Aravis objects in " +
                               fmt("%.1f", static_cast<double>(mono_ns() - t0) / 1e9) + " s");
                       done->store(true, std::memory_order_release);
                     }),
                     done});
}

// One reconnect attempt: open by the known address, reapply the config, new stream.
bool AravisSource::Impl::reconnect_once(CameraState& c, std::string* why) {
  std::string target = c.address;
  if (target.empty() && !c.cfg.user_id.empty()) {
    target = c.cfg.user_id;
  } else if (target.empty()) {
    std::lock_guard<std::mutex> lock(c.applied_mu);
    target = c.applied.device_id;
  }
  Connection conn;
  GError* error = nullptr;
  {
    std::lock_guard<std::mutex> lock(arv_open_mutex());
    conn.camera = arv_camera_new(target.c_str(), &error);
  }
  if (conn.camera == nullptr) {
    *why = "cannot open " + target + ": " + take_error(&error);
    return false;
  }
  try {
    configure(c, conn.camera);
    setup_ptp(c, conn.camera);   // a camera back from a power cycle has PTP off
    sync_clock(c, conn.camera);  // a camera back from a power cycle counts from 0 again
    open_stream(c, &conn);
    start_acquisition(c, &conn);
  } catch (const std::exception& e) {
    *why = e.what();
    teardown(c, conn, Liveness::kAlive);
    return false;
  }
  install(c, conn);
  return true;
}

// --- the stream thread ---

void AravisSource::Impl::stream_callback(void* user_data, ArvStreamCallbackType type, ArvBuffer*) {
  auto* c = static_cast<CameraState*>(user_data);
  if (type == ARV_STREAM_CALLBACK_TYPE_START_BUFFER) {
    c->last_activity_mono.store(mono_ns(), std::memory_order_relaxed);
  } else if (type == ARV_STREAM_CALLBACK_TYPE_EXIT) {
    tsan_check_this_thread();
  } else if (type == ARV_STREAM_CALLBACK_TYPE_INIT) {
    // Aravis' receive thread copies every packet into our buffers and hands them over through
    // a GAsyncQueue (futexes TSan cannot see): unordered, each packet's copy would be reported
    // (and suppressed, at milliseconds each). TSan builds leave this thread's accesses unchecked.
    tsan_ignore_this_thread();
    bool raised = false;
    const int priority = c->impl->options.thread_priority;
    std::string text = raise_thread_priority(priority, &raised);
    if (c->arv_thread_priority.load(std::memory_order_acquire) == 0) {
      c->arv_thread_priority_text = std::move(text);
      c->arv_thread_priority.store(raised ? 1 : 2, std::memory_order_release);
    }
  }
}

void AravisSource::Impl::update_stats(CameraState& c, ArvStream* stream, const InfoIds& info) {
  c.underruns.store(c.base_underruns + info_value(stream, info.underruns),
                    std::memory_order_relaxed);
  c.missing_packets.store(c.base_missing + info_value(stream, info.missing_packets),
                          std::memory_order_relaxed);
  c.resend_requests.store(c.base_resend + info_value(stream, info.resend_requests),
                          std::memory_order_relaxed);
}

void AravisSource::Impl::run_stream(CameraState* cp, ArvStream* stream, StreamContext* ctx,
                                    InfoIds info) {
  CameraState& c = *cp;
  bool raised = false;
  const std::string priority = raise_thread_priority(options.thread_priority, &raised);
  if (!c.priority_logged)
    log(raised || options.thread_priority == 0 ? kLogInfo : kLogWarning,
        c.label + ": stream thread at " + priority);
  const int bpp = bytes_per_pixel(c.format);
  const size_t image_bytes =
      static_cast<size_t>(c.width) * static_cast<size_t>(c.height) * static_cast<size_t>(bpp);
  int64_t since_stats = 0;
  // On a trigger line: the previous frame of this stream, for the pulses missed between.
  const bool on_line = trigger_line(c.cfg.trigger) >= 0;
  int64_t previous_ns = INT64_MIN;
  uint64_t previous_id = 0;
  while (c.stream_run.load(std::memory_order_relaxed)) {
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream, kPopTimeoutUs);
    if (buffer != nullptr) {
      const ArvBufferStatus status = arv_buffer_get_status(buffer);
      if (status == ARV_BUFFER_STATUS_SUCCESS) {
        size_t size = 0;
        const void* data = arv_buffer_get_image_data(buffer, &size);
        if (data == nullptr || size < image_bytes ||
            arv_buffer_get_image_width(buffer) != c.width ||
            arv_buffer_get_image_height(buffer) != c.height ||
            arv_buffer_get_image_pixel_format(buffer) != c.arv_format) {
          // Not the image configured (another payload type, size or format).
          c.other_failures.fetch_add(1, std::memory_order_relaxed);
          arv_stream_push_buffer(stream, buffer);
        } else {
          FrameInfo fi;
          fi.camera = c.index;
          const auto camera_ns = static_cast<int64_t>(arv_buffer_get_timestamp(buffer));
          if (c.cfg.time_source == TimeSource::kHost) {
            fi.timestamp_ns =
                static_cast<int64_t>(arv_buffer_get_system_timestamp(buffer)) - c.exposure_ns;
            fi.time = FrameTime::kHost;
            fi.time_sigma_ns = kHostTimeSigmaNs;
          } else if (c.cfg.time_source == TimeSource::kPtp && !latches_clock(c)) {
            fi.time = FrameTime::kPtp;
            if (!ptp_frame_time(c, camera_ns,
                                static_cast<int64_t>(arv_buffer_get_system_timestamp(buffer)),
                                &fi.timestamp_ns, &fi.time_sigma_ns))
              fi.timestamp_ns = INT64_MIN;
          } else {
            std::lock_guard<std::mutex> lock(c.clock_mu);
            // A PTP camera on an arbitrary timescale: its latches map it, once its PTP settled.
            const bool mapped = c.clock_map.fit().valid && (c.cfg.time_source != TimeSource::kPtp ||
                                                            c.ptp_synced_ns.load() != 0);
            fi.timestamp_ns = mapped ? c.clock_map.fit().to_host_ns(camera_ns) : INT64_MIN;
            fi.time = c.cfg.time_source == TimeSource::kPtp ? FrameTime::kPtp : FrameTime::kLatch;
            fi.time_sigma_ns = mapped ? c.clock_map.uncertainty_ns(camera_ns) : 0.0;
          }
          fi.exposure_ns = c.exposure_ns;
          fi.host_complete_ns = realtime_ns();
          fi.frame_id = arv_buffer_get_frame_id(buffer);
          if (fi.timestamp_ns == INT64_MIN) {
            // No mapping of its clock yet (a reconnection's burst failed): no time, no frame.
            c.unsynced_frames.fetch_add(1, std::memory_order_relaxed);
            arv_stream_push_buffer(stream, buffer);
            continue;
          }
          if (on_line) {
            // A pulse that never reached the camera (a loose connector) leaves a gap in time
            // but none in its frame counter: counted as a missed trigger.
            if (previous_ns != INT64_MIN)
              if (const int64_t missed = pulses_missed(fi.timestamp_ns - previous_ns, c.period_ns,
                                                       previous_id, fi.frame_id))
                c.missed_triggers.fetch_add(missed, std::memory_order_relaxed);
            previous_ns = fi.timestamp_ns;
            previous_id = fi.frame_id;
          }
          const ImageView view{static_cast<uint8_t*>(const_cast<void*>(data)), c.width, c.height,
                               static_cast<std::ptrdiff_t>(c.width) * bpp, c.format};
          c.last_frame_mono.store(mono_ns(), std::memory_order_relaxed);
          c.last_frame_ns.store(fi.host_complete_ns, std::memory_order_relaxed);
          c.got_frame.store(true, std::memory_order_relaxed);
          ctx->refs.fetch_add(1, std::memory_order_relaxed);
          ctx->lent->fetch_add(1, std::memory_order_relaxed);
          if (sink->on_frame(FrameHandle(view, fi, &release_buffer, ctx, buffer)))
            c.frames.fetch_add(1, std::memory_order_relaxed);
          else
            c.queue_drops.fetch_add(1, std::memory_order_relaxed);
        }
      } else {
        if (status == ARV_BUFFER_STATUS_MISSING_PACKETS)
          c.incomplete.fetch_add(1, std::memory_order_relaxed);
        else if (status == ARV_BUFFER_STATUS_TIMEOUT)
          c.timeouts.fetch_add(1, std::memory_order_relaxed);
        else
          c.other_failures.fetch_add(1, std::memory_order_relaxed);
        arv_stream_push_buffer(stream, buffer);
      }
    }
    if (buffer == nullptr || ++since_stats >= 8) {
      update_stats(c, stream, info);
      since_stats = 0;
      if (!c.priority_logged && c.arv_thread_priority.load(std::memory_order_acquire) != 0) {
        const bool ok = c.arv_thread_priority.load() == 1 || options.thread_priority == 0;
        log(ok ? kLogInfo : kLogWarning,
            c.label + ": Aravis receive thread at " + c.arv_thread_priority_text);
        c.priority_logged = true;
      }
    }
  }
  update_stats(c, stream, info);
}

// --- watchdog, keeper, software triggers ---

void AravisSource::Impl::run_watchdog() {
  // Above the stream threads: it must wake on time while they (and, on the simulated rig, the
  // cameras' render threads) keep the cores busy; it uses almost no CPU itself.
  bool raised = false;
  const std::string priority = raise_thread_priority(
      options.thread_priority > 0 ? std::min(options.thread_priority + 1, 99) : 0, &raised);
  if (!raised && options.thread_priority > 0) log(kLogWarning, "watchdog thread at " + priority);
  std::unique_lock<std::mutex> lock(watchdog_mu);
  while (!stopping.load()) {
    const int64_t now = mono_ns();
    int64_t next = now + 100'000'000;
    for (auto& cp : cams) {
      CameraState& c = *cp;
      if (!c.streaming.load(std::memory_order_acquire)) continue;
      // Until its first frame a (re)started camera has first_frame_timeout_s; then
      // lost_after_periods after its last complete frame or frame start.
      const int64_t last = std::max(c.last_frame_mono.load(), c.last_activity_mono.load());
      int64_t deadline = c.got_frame.load()
                             ? last + c.lost_after_ns
                             : std::max(c.grace_until_mono.load(), last + c.lost_after_ns);
      // An underrun (a frame came while every buffer was lent out) is a sign of life, dated
      // at the look that sees it: underruns from long ago (start-up, say) do not keep a
      // camera that has just gone alive for another deadline, and one seen between two
      // deadlines is not forgotten.
      ArvStream* s = c.watch_stream.load();
      guint64 completed = 0, failures = 0, underruns = 0;
      if (s != nullptr) arv_stream_get_statistics(s, &completed, &failures, &underruns);
      if (static_cast<int64_t>(underruns) != c.watch_underruns) {
        c.watch_underruns = static_cast<int64_t>(underruns);
        c.last_activity_mono.store(now);
        deadline = std::max(deadline, now + c.lost_after_ns);
      }
      // The watchdog may be the first thread a host runs after it stood still (a hypervisor
      // that stopped the vCPUs; seen here: 33 ms, and the frames of that time came 0 ms after
      // the loss), ahead of the stream threads that hold what came meanwhile: a camera is lost
      // only when it is still silent at a second look, kSecondLookNs after the first.
      if (now < deadline) {
        c.silent_seen_mono = 0;
      } else if (c.silent_seen_mono == 0 || now < c.silent_seen_mono + kSecondLookNs) {
        if (c.silent_seen_mono == 0) c.silent_seen_mono = now;
        deadline = c.silent_seen_mono + kSecondLookNs;
      } else {
        c.silent_seen_mono = 0;
        c.streaming.store(false);
        c.connected.store(false);
        const double silent_ms = static_cast<double>(now - std::max(c.last_frame_mono.load(),
                                                                    c.last_activity_mono.load())) /
                                 1e6;
        emit(c.index, CameraEvent::kLost);
        log(kLogWarning,
            c.label + ": lost (" +
                (c.got_frame.load()
                     ? "no frame for " + fmt("%.1f", silent_ms) + " ms"
                     : std::string("no frame since acquisition start") +
                           (trigger_line(c.cfg.trigger) >= 0
                                ? "; is the Line" + std::to_string(trigger_line(c.cfg.trigger)) +
                                      " trigger running?"
                                : std::string())) +
                ")");
        {
          std::lock_guard<std::mutex> kl(c.keeper_mu);
          c.lost_pending = true;
        }
        c.keeper_cv.notify_all();
        continue;
      }
      next = std::min(next, deadline);
    }
    watchdog_cv.wait_until(lock, steady_at(next));
  }
}

void AravisSource::Impl::run_keeper(CameraState* cp) {
  CameraState& c = *cp;
  c.backoff_s = options.reconnect_initial_s;
  // Waits up to `ns` unless stopping; true when stopping.
  auto wait_stopping = [&](int64_t ns) {
    std::unique_lock<std::mutex> lock(c.keeper_mu);
    return c.keeper_cv.wait_for(lock, std::chrono::nanoseconds(std::max<int64_t>(ns, 0)),
                                [&] { return stopping.load(); });
  };
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(c.keeper_mu);
      c.keeper_cv.wait(lock, [&] { return c.lost_pending || stopping.load(); });
      if (stopping.load()) return;
      c.lost_pending = false;
    }
    const int64_t t_lost = mono_ns();
    const int64_t last_frame_at_loss = c.last_frame_mono.load();
    // A camera that still answers GVCP may only have stalled (a descheduled sender, a burst
    // of lost frames): its stream keeps running, and if complete frames come again within
    // first_frame_timeout_s it is back without a reconnect (kReconnected, reconnects
    // unchanged). A reconnect would cost it ~0.2 s of frames.
    // Two tries, as GVCP itself retries a command: a camera that stalled (a frozen process, a
    // paused sender) may resume during the first and answer only a fresh request.
    const bool alive = c.address.empty() || gvcp_answers(c.address, kProbeTeardownMs) ||
                       gvcp_answers(c.address, kProbeTeardownMs);
    if (alive && c.got_frame.load()) {
      const int64_t until = t_lost + static_cast<int64_t>(options.first_frame_timeout_s * 1e9);
      bool resumed = false;
      while (!resumed && mono_ns() < until) {
        if (wait_stopping(5'000'000)) return;
        resumed = c.last_frame_mono.load() > last_frame_at_loss;
      }
      if (resumed) {
        c.connected.store(true);
        c.streaming.store(true, std::memory_order_release);
        { std::lock_guard<std::mutex> lock(watchdog_mu); }
        watchdog_cv.notify_all();
        log(kLogNotice,
            c.label + ": frames again after " +
                fmt("%.0f",
                    static_cast<double>(c.last_frame_mono.load() - last_frame_at_loss) / 1e6) +
                " ms without one; it answered GVCP throughout, so no reconnect");
        emit(c.index, CameraEvent::kReconnected);
        continue;
      }
    }
    // A connection that delivered frames resets the backoff; one that never did (a camera that
    // answers but is not triggered) keeps growing it.
    if (c.got_frame.load()) c.backoff_s = options.reconnect_initial_s;
    Connection old;
    {
      std::lock_guard<std::mutex> lock(c.control_mu);
      old = c.conn;
      c.conn = Connection{};
    }
    c.watch_stream.store(nullptr);
    teardown(c, old, alive ? Liveness::kAlive : Liveness::kDead);
    const int64_t rediscover_ns = static_cast<int64_t>(options.rediscover_after_s * 1e9);
    int64_t next_discovery = t_lost + rediscover_ns;
    int attempts = 0;
    for (;;) {
      // A full attempt (open, configure, stream) at most every backoff_s, doubling per failure;
      // before it, a GVCP READREG every ~0.1 s says when the camera answers again, so that a
      // camera that comes back is reopened within about 0.1 s whatever the backoff. A camera
      // with a serial that stays silent there is looked for by its serial now and then.
      if (wait_stopping(static_cast<int64_t>(c.backoff_s * 1e9))) return;
      if (!c.address.empty()) {
        int64_t next_note = mono_ns() + 10'000'000'000;
        while (!gvcp_answers(c.address, kProbeReconnectMs)) {
          if (stopping.load()) return;
          const int64_t now = mono_ns();
          if (!c.cfg.serial.empty() && now >= next_discovery) {
            const Discovered found = discover_serial(c.cfg.serial);
            next_discovery = mono_ns() + rediscover_ns;
            if (!found.address.empty() && found.address != c.address) {
              log(kLogNotice, c.label + ": serial " + c.cfg.serial + " answers at " +
                                  found.address + ", no longer at " + c.address +
                                  "; reopening it there");
              c.address = found.address;
              break;
            }
            if (found.address.empty())
              log(kLogDebug, c.label + ": serial " + c.cfg.serial + " not among the " +
                                 std::to_string(found.devices) + " devices Aravis discovered");
          }
          if (now >= next_note) {
            log(kLogInfo, c.label + ": still no answer at " + c.address + " after " +
                              fmt("%.0f", static_cast<double>(now - t_lost) / 1e9) + " s");
            next_note += 10'000'000'000;
          }
          if (wait_stopping(kProbeIntervalNs)) return;
        }
      }
      ++attempts;
      std::string why;
      if (reconnect_once(c, &why)) break;
      const double next = std::min(c.backoff_s * 2, options.reconnect_max_s);
      log(attempts <= 3 || attempts % 10 == 0 ? kLogWarning : kLogDebug,
          c.label + ": reconnect attempt " + std::to_string(attempts) + " failed: " + why +
              "; next in " + fmt("%.1f", next) + " s");
      c.backoff_s = next;
    }
    c.backoff_s = std::min(c.backoff_s * 2, options.reconnect_max_s);
    c.reconnects.fetch_add(1);
    log(kLogNotice, c.label + ": reconnected after " +
                        fmt("%.2f", static_cast<double>(mono_ns() - t_lost) / 1e9) + " s (" +
                        std::to_string(attempts) + " attempt" + (attempts == 1 ? "" : "s") + ")");
    emit(c.index, CameraEvent::kReconnected);
  }
}

// --- the camera's clock ---

namespace {

// A latch not answered within this of its acknowledgement is failed (real cameras take up to
// ~4 ms; a loaded host or a sanitized simulator, longer).
constexpr int64_t kLatchTimeoutNs = 50'000'000;
constexpr int kSyncLatches = 8, kSyncMinAccepted = 3;
constexpr int kLatchesPerRound = 3;
constexpr int kLatchPhases = 4;  // of the frame period, run_clock
constexpr int64_t kLatchRoundNs = 250'000'000;
// A fresh mapping (a start, a reconnection, a jump) knows its rate only from the prior, so the
// uncertainty of a frame grows fast with its distance from the burst's latches: for its first
// second the rounds come this often, so that no frame is far from a latch while the rate is
// being measured.
constexpr int64_t kFreshRoundNs = 50'000'000, kFreshNs = 1'000'000'000;

}  // namespace

bool AravisSource::Impl::latch_once(CameraState& c, ArvCamera* camera, LatchSample* out,
                                    std::string* why) {
  ArvDevice* device = arv_camera_get_device(camera);
  GError* error = nullptr;
  LatchSample s;
  s.host_before_ns = realtime_ns();
  arv_device_write_register(device, gev_timestamp::kControl, gev_timestamp::kLatch, &error);
  s.host_after_ns = realtime_ns();
  if (error != nullptr) {
    *why = "latch refused: " + take_error(&error);
    return false;
  }
  // The value is the camera's once the latch bit has cleared; a camera whose control register
  // cannot be read has it at once.
  for (;;) {
    guint32 control = 0;
    arv_device_read_register(device, gev_timestamp::kControl, &control, &error);
    if (error != nullptr) {
      g_clear_error(&error);
      break;
    }
    if ((control & gev_timestamp::kLatch) == 0) break;
    if (realtime_ns() - s.host_after_ns > kLatchTimeoutNs || stopping.load()) {
      *why = "latch not answered within " + std::to_string(kLatchTimeoutNs / 1'000'000) + " ms";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  guint32 high = 0, low = 0;
  arv_device_read_register(device, gev_timestamp::kValueHigh, &high, &error);
  if (error == nullptr) arv_device_read_register(device, gev_timestamp::kValueLow, &low, &error);
  if (error != nullptr) {
    *why = "latched value unreadable: " + take_error(&error);
    return false;
  }
  s.camera_ns = camera_ticks_to_ns((uint64_t{high} << 32) | low, c.tick_hz.load());
  *out = s;
  return true;
}

void AravisSource::Impl::sync_clock(CameraState& c, ArvCamera* camera) {
  if (!latches_clock(c)) return;
  GError* error = nullptr;
  const uint64_t tick_hz = arv_gv_device_get_timestamp_tick_frequency(
      ARV_GV_DEVICE(arv_camera_get_device(camera)), &error);
  c.tick_hz.store(tick_hz);
  if (error != nullptr || tick_hz == 0)
    throw std::runtime_error(
        c.label + ": time_source " + to_string(c.cfg.time_source) +
        " needs the camera's timestamp tick frequency (GigE Vision "
        "bootstrap register 0x093c), " +
        (error != nullptr ? "unreadable: " + take_error(&error) : std::string("which reads 0")));
  // A fresh fit (the camera may have restarted its counter), made aside and then swapped in, so
  // that no frame waits for the latches.
  ClockMap fresh;
  int accepted = 0;
  std::string why;
  for (int i = 0; i < kSyncLatches; ++i) {
    LatchSample s;
    if (latch_once(c, camera, &s, &why)) {
      accepted += fresh.add(s) == LatchVerdict::kAccepted;
    } else {
      c.latch_failures.fetch_add(1, std::memory_order_relaxed);
    }
  }
  {
    std::lock_guard<std::mutex> lock(c.clock_mu);
    c.clock_map = fresh;
  }
  if (accepted < kSyncMinAccepted)
    throw std::runtime_error(c.label + ": its clock answered " + std::to_string(accepted) + " of " +
                             std::to_string(kSyncLatches) + " latches (time_source latch)" +
                             (why.empty() ? "" : ": " + why));
}

void AravisSource::Impl::log_clock(CameraState& c, const char* what) {
  ClockFit f;
  ClockMap::Counts n;
  {
    std::lock_guard<std::mutex> lock(c.clock_mu);
    f = c.clock_map.fit();
    n = c.clock_map.counts();
  }
  log(kLogInfo, c.label + ": clock " + what + ": host - camera " + fmt("%.6f", f.offset_s()) +
                    " s, drift " + fmt("%+.2f", f.drift_ppm()) + " ppm, +-" +
                    fmt("%.1f", f.sigma_ns(f.camera_ref_ns) * 1e-3) + " us from " +
                    std::to_string(f.samples) + " latches (fastest round trip " +
                    fmt("%.0f", static_cast<double>(f.fastest_round_trip_ns) * 1e-3) +
                    " us; slow " + std::to_string(n.slow) + ", outliers " +
                    std::to_string(n.outliers) + ", resets " + std::to_string(n.resets) +
                    ", failed " + std::to_string(c.latch_failures.load()) + ")");
}

void AravisSource::Impl::run_clock(CameraState* cp) {
  CameraState& c = *cp;
  log_clock(c, "synchronised");
  // One latch of the installed connection's camera, held by a reference of its own rather than
  // under control_mu: a latch may wait ms for its answer, which a software trigger must not.
  auto latch = [&] {
    ArvCamera* camera = nullptr;
    {
      std::lock_guard<std::mutex> cl(c.control_mu);
      if (c.conn.camera != nullptr) camera = ARV_CAMERA(g_object_ref(c.conn.camera));
    }
    if (camera == nullptr) return;
    LatchSample s;
    std::string why;
    const bool ok = latch_once(c, camera, &s, &why);
    g_object_unref(camera);
    if (!ok) {
      c.latch_failures.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    LatchVerdict v;
    {
      std::lock_guard<std::mutex> lock(c.clock_mu);
      v = c.clock_map.add(s);
    }
    if (v == LatchVerdict::kReset) log_clock(c, "jumped (re-synchronised)");
  };
  // Each latch between two instants of the epoch grid, never at one (a GVCP transaction a
  // camera answers late would hold up the next software trigger behind it in Aravis' control
  // channel), at phases that go round 1/8, 3/8, 5/8 and 7/8 of the period: a camera that
  // answers GVCP late during part of each period (while it reads out or sends a frame, as the
  // simulated ones while they expose; on a trigger line that part drifts against the host's
  // grid) still gets latches outside that part, which the fit keeps (the slow ones it
  // rejects), whatever the part's phase.
  const int64_t period = c.period_ns;
  int64_t phase = 0;
  int64_t next_round = realtime_ns();  // the first round at once
  // When the mapping was last fresh (no more latches than a (re)connection's burst or a
  // jump's restart give it).
  int64_t fresh_since = realtime_ns();
  int64_t next_log = mono_ns() + 60'000'000'000;
  std::unique_lock<std::mutex> wait_lock(trigger_mu);
  // Sleeps until realtime `at` or stop (true).
  auto sleep_until_realtime = [&](int64_t at) {
    const int64_t mono_at = mono_ns() + (at - realtime_ns());
    return trigger_cv.wait_until(wait_lock, steady_at(mono_at), [this] { return stopping.load(); });
  };
  while (!sleep_until_realtime(next_round)) {
    {
      std::lock_guard<std::mutex> lock(c.clock_mu);
      if (c.clock_map.fit().samples <= kSyncLatches) fresh_since = realtime_ns();
    }
    next_round += realtime_ns() - fresh_since < kFreshNs ? kFreshRoundNs : kLatchRoundNs;
    bool stop = false;
    for (int i = 0; i < kLatchesPerRound && !stop; ++i) {
      const int64_t eighths = 2 * (phase++ % kLatchPhases) + 1;
      stop = sleep_until_realtime((realtime_ns() / period + 1) * period + period * eighths / 8);
      if (stop) break;
      wait_lock.unlock();
      latch();
      wait_lock.lock();
    }
    if (!stop && mono_ns() >= next_log) {
      next_log += 60'000'000'000;
      wait_lock.unlock();
      log_clock(c, "now");
      wait_lock.lock();
    }
  }
}

namespace {

// A feature's value as text (an enumeration's entry name), or empty with *why.
std::string feature_text(ArvDevice* device, const char* name, std::string* why) {
  ArvGcNode* node = arv_device_get_feature(device, name);
  if (node == nullptr || !ARV_IS_GC_FEATURE_NODE(node)) {
    *why = std::string("no ") + name;
    return {};
  }
  GError* error = nullptr;
  const char* v = arv_gc_feature_node_get_value_as_string(ARV_GC_FEATURE_NODE(node), &error);
  if (std::string e = take_error(&error); !e.empty() || v == nullptr) {
    *why = std::string(name) + " unreadable" + (e.empty() ? "" : ": " + e);
    return {};
  }
  return v;
}

}  // namespace

void AravisSource::Impl::setup_ptp(CameraState& c, ArvCamera* camera) {
  if (c.cfg.time_source != TimeSource::kPtp) return;
  ArvDevice* device = arv_camera_get_device(camera);
  PtpNames n;
  if (camera_has(camera, "PtpEnable")) {
    n = {"PtpEnable", "PtpStatus", "PtpOffsetFromMaster", "PtpDataSetLatch"};
  } else if (camera_has(camera, "GevIEEE1588")) {
    n = {"GevIEEE1588", "GevIEEE1588Status", "GevIEEE1588OffsetFromMaster", nullptr};
  } else {
    throw std::runtime_error(c.label +
                             ": time_source ptp, but the camera has no PTP (neither PtpEnable "
                             "nor GevIEEE1588); use time_source latch");
  }
  if (!camera_has(camera, n.status))
    throw std::runtime_error(c.label + ": time_source ptp: the camera has " + n.enable +
                             " but no " + n.status);
  if (!camera_has(camera, n.offset)) n.offset = nullptr;
  if (n.latch != nullptr && !camera_has(camera, n.latch)) n.latch = nullptr;
  GError* error = nullptr;
  arv_device_set_boolean_feature_value(device, n.enable, TRUE, &error);
  if (std::string e = take_error(&error); !e.empty())
    throw std::runtime_error(c.label + ": time_source ptp: " + n.enable + "=true refused: " + e);
  const bool on = arv_device_get_boolean_feature_value(device, n.enable, &error) != FALSE;
  if (std::string e = take_error(&error); !e.empty() || !on)
    throw std::runtime_error(c.label + ": time_source ptp: " + n.enable +
                             (e.empty() ? " reads back false" : " unreadable: " + e));
  // A fresh connection vouches for nothing yet: a camera back from a power cycle counts from 0
  // until its PTP has settled again.
  {
    std::lock_guard<std::mutex> lock(c.ptp_names_mu);
    c.ptp_names = n;
  }
  c.ptp_synced.store(false);
  c.ptp_synced_ns.store(0);
  c.ptp_read_ns.store(0);
  {
    std::lock_guard<std::mutex> lock(c.applied_mu);
    c.applied.ptp_enable_feature = n.enable;
  }
  log(kLogInfo, c.label + ": PTP enabled (" + n.enable + "; status " + n.status +
                    (n.offset != nullptr ? std::string(", offset ") + n.offset : ", no offset") +
                    (n.latch != nullptr ? std::string(", read after ") + n.latch : ", read live") +
                    "); its frames count once it is a Slave within " +
                    fmt("%g", options.ptp_max_offset_us) + " us of its master");
}

bool AravisSource::Impl::read_ptp(CameraState& c, ArvCamera* camera, std::string* status,
                                  double* offset_ns, std::string* why) {
  ArvDevice* device = arv_camera_get_device(camera);
  PtpNames n;
  {
    std::lock_guard<std::mutex> lock(c.ptp_names_mu);
    n = c.ptp_names;
  }
  GError* error = nullptr;
  if (n.latch != nullptr) {
    arv_device_execute_command(device, n.latch, &error);
    if (std::string e = take_error(&error); !e.empty()) {
      *why = std::string(n.latch) + " refused: " + e;
      return false;
    }
  }
  *status = feature_text(device, n.status, why);
  if (status->empty()) return false;
  *offset_ns = 0;
  if (n.offset != nullptr) {
    *offset_ns =
        static_cast<double>(arv_device_get_integer_feature_value(device, n.offset, &error));
    if (std::string e = take_error(&error); !e.empty()) {
      *why = std::string(n.offset) + " unreadable: " + e;
      return false;
    }
  }
  return true;
}

void AravisSource::Impl::run_ptp(CameraState* cp) {
  CameraState& c = *cp;
  const double max_offset_ns = options.ptp_max_offset_us * 1e3;
  std::string last_status;
  int64_t last_log_mono = 0, since_mono = mono_ns();
  int64_t wrong_logged = 0;
  std::unique_lock<std::mutex> wait_lock(trigger_mu);
  for (int64_t next = mono_ns(); !stopping.load(); next += kPtpReadNs) {
    if (trigger_cv.wait_until(wait_lock, steady_at(next), [this] { return stopping.load(); }))
      break;
    wait_lock.unlock();
    ArvCamera* camera = nullptr;
    {
      std::lock_guard<std::mutex> cl(c.control_mu);
      if (c.conn.camera != nullptr) camera = ARV_CAMERA(g_object_ref(c.conn.camera));
    }
    std::string status, why;
    double offset_ns = 0;
    const bool ok = camera != nullptr && read_ptp(c, camera, &status, &offset_ns, &why);
    if (camera != nullptr) g_object_unref(camera);
    const int64_t now = realtime_ns();
    if (ok) {
      // A camera that became the master itself (no other on the network) is the timescale,
      // an arbitrary one: synchronised there, never on a TAI or UTC one.
      const bool synced = (status == "Slave" && std::abs(offset_ns) <= max_offset_ns) ||
                          (status == "Master" && options.ptp_timescale == PtpTimescale::kArbitrary);
      c.ptp_offset_ns.store(offset_ns);
      c.ptp_read_ns.store(now);
      if (synced) c.ptp_synced_ns.store(now);
      c.ptp_synced.store(synced);
      // Each change of state, and while not synchronised once every 10 s, with how long.
      const int64_t mono = mono_ns();
      if (status != last_status || (!synced && mono - last_log_mono >= 10'000'000'000)) {
        if (status != last_status) since_mono = mono;
        log(synced || last_status.empty() ? kLogInfo : kLogWarning,
            c.label + ": PTP " + (last_status.empty() ? "" : last_status + " -> ") + status +
                ", offset from master " + fmt("%+.0f", offset_ns) + " ns" +
                (synced ? std::string(" (synchronised)")
                        : " (not synchronised for " +
                              fmt("%.1f", static_cast<double>(mono - since_mono) * 1e-9) + " s)"));
        last_status = status;
        last_log_mono = mono;
      }
    } else if (camera != nullptr) {
      c.ptp_failures.fetch_add(1, std::memory_order_relaxed);
      c.ptp_synced.store(false);
    }
    if (const int64_t wrong = c.ptp_wrong_time.load();
        wrong > wrong_logged && mono_ns() - last_log_mono >= 10'000'000'000) {
      log(kLogWarning, c.label + ": " + std::to_string(wrong - wrong_logged) +
                           " frame(s) with a PTP time more than 1 s before or after their "
                           "arrival left out (is the host's clock on the PTP master, phc2sys? "
                           "acquisition.ptp_timescale and tai_minus_utc_s right?)");
      wrong_logged = wrong;
      last_log_mono = mono_ns();
    }
    wait_lock.lock();
  }
}

double AravisSource::Impl::ptp_sigma_ns(const CameraState& c, int64_t at_ns) const {
  const double u = options.ptp_uncertainty_us * 1e3, offset = c.ptp_offset_ns.load();
  double sigma = std::sqrt(u * u + offset * offset);
  const bool vouched = c.ptp_synced.load() && at_ns - c.ptp_read_ns.load() < kPtpStaleNs;
  if (!vouched)  // holdover since the latest synchronised read
    sigma += kPtpHoldoverPpm * 1e-6 *
             static_cast<double>(std::max<int64_t>(0, at_ns - c.ptp_synced_ns.load()));
  return sigma;
}

bool AravisSource::Impl::ptp_frame_time(CameraState& c, int64_t camera_ns, int64_t arrival_ns,
                                        int64_t* host_ns, double* sigma_ns) const {
  if (c.ptp_synced_ns.load() == 0) return false;  // not synchronised since the connection
  const int64_t t = camera_ns - (options.ptp_timescale == PtpTimescale::kTai
                                     ? static_cast<int64_t>(options.tai_minus_utc_s) * 1'000'000'000
                                     : 0);
  // Exposed before it arrived, and not long before: else not on the master's timescale.
  if (t > arrival_ns || t < arrival_ns - kPtpArrivalBeforeNs) {
    c.ptp_wrong_time.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  *host_ns = t;
  *sigma_ns = ptp_sigma_ns(c, t);
  return true;
}

void AravisSource::Impl::run_trigger(CameraState* cp) {
  CameraState& c = *cp;
  // Instants on the epoch grid, as a trigger line fires them. An instant whose command cannot
  // go within half a period (the previous command still waited for its acknowledgement, or
  // the thread was not scheduled) is not triggered late, which would expose a frame off the
  // grid and out of pairing tolerance: it is counted as missed, as is a refused command.
  // Triggers go to whatever connection is installed, also while the watchdog counts the
  // camera as lost: a stalled camera can only send frames again if it is triggered.
  const int64_t period = c.period_ns;
  int64_t next = (realtime_ns() / period + 1) * period;
  int64_t missed_logged = 0, last_log_mono = 0;
  std::string refused;
  while (!stopping.load()) {
    const int64_t now = realtime_ns();
    if (now >= next) {
      const int64_t passed = (now - next) / period;  // instants after `next` gone as well
      const bool in_time = now - next - passed * period < period / 2;
      int64_t missed = 0;
      {
        std::lock_guard<std::mutex> cl(c.control_mu);
        if (c.conn.camera != nullptr) {
          missed = in_time ? passed : passed + 1;
          if (in_time) {
            GError* error = nullptr;
            arv_camera_software_trigger(c.conn.camera, &error);
            if (error != nullptr) {
              refused = error->message;
              ++missed;
            }
            g_clear_error(&error);
          }
        }
      }
      if (missed > 0) c.missed_triggers.fetch_add(missed, std::memory_order_relaxed);
      next += (passed + 1) * period;
    }
    // At most one line a second, however many instants go.
    const int64_t missed = c.missed_triggers.load(std::memory_order_relaxed);
    if (missed != missed_logged && mono_ns() - last_log_mono >= 1'000'000'000) {
      last_log_mono = mono_ns();
      log(kLogWarning, c.label + ": " + std::to_string(missed - missed_logged) +
                           " software-trigger instant(s) missed, " + std::to_string(missed) +
                           " in all (" +
                           (refused.empty() ? "the previous TriggerSoftware was still unanswered"
                                            : "TriggerSoftware: " + refused) +
                           ")");
      missed_logged = missed;
      refused.clear();
    }
    // The lock orders this wait with stop()'s notify; the trigger itself runs unlocked.
    std::unique_lock<std::mutex> lock(trigger_mu);
    if (stopping.load()) break;
    const int64_t d = next - realtime_ns();
    if (d > 0) trigger_cv.wait_for(lock, std::chrono::nanoseconds(d));
  }
}

// --- AravisSource ---

AravisSource::AravisSource(const Rig& rig, const AcquisitionOptions& options, LogFunction log)
    : impl_(std::make_unique<Impl>()) {
  if (const std::string e = options.check(); !e.empty())
    throw std::invalid_argument("acquisition options: " + e);
  impl_->rig = rig;
  impl_->options = options;
  impl_->log_fn = std::move(log);
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& cam = rig.cameras[i];
    if (cam.serial.empty() && cam.user_id.empty() && cam.address.empty())
      throw std::invalid_argument("camera " + cam.id +
                                  ": no serial, user id or address to open it by");
    if (!(cam.rate_hz > 0))
      throw std::invalid_argument("camera " + cam.id + ": rate_hz must be > 0");
    auto c = std::make_unique<CameraState>();
    c->impl = impl_.get();
    c->index = static_cast<int>(i);
    c->cfg = cam;
    std::string ids;
    if (!cam.serial.empty()) ids += "serial " + cam.serial;
    if (!cam.user_id.empty())
      ids += std::string(ids.empty() ? "" : ", ") + "user id " + cam.user_id;
    if (!cam.address.empty())
      ids += std::string(ids.empty() ? "" : ", ") + "address " + cam.address;
    c->label = "camera " + cam.id + " (" + ids + ")";
    c->period_ns = std::llround(1e9 / cam.rate_hz);
    c->lost_after_ns = std::llround(options.lost_after_periods * 1e9 / cam.rate_hz);
    c->address = cam.address;
    impl_->cams.push_back(std::move(c));
  }
}

AravisSource::~AravisSource() {
  stop();
}

int AravisSource::camera_count() const {
  return static_cast<int>(impl_->cams.size());
}

void AravisSource::start(FrameSink* sink) {
  Impl& m = *impl_;
  if (m.started) throw std::logic_error("AravisSource::start: already started");
  if (sink == nullptr) throw std::invalid_argument("AravisSource::start: no sink");
  m.sink = sink;
  m.stopping.store(false);
  for (auto& cp : m.cams) {
    std::lock_guard<std::mutex> lock(cp->keeper_mu);
    cp->lost_pending = false;
  }
  std::vector<Connection> conns(m.cams.size());
  auto cleanup = [&] {
    for (size_t i = 0; i < conns.size(); ++i)
      m.teardown(*m.cams[i], conns[i], Impl::Liveness::kProbe);
    m.join_reapers(true);
  };
  try {
    const int64_t rmem_max = read_rmem_max();
    bool clamp_logged = false;
    for (size_t i = 0; i < m.cams.size(); ++i) {
      CameraState& c = *m.cams[i];
      const int64_t t0 = mono_ns();
      conns[i].camera =
          m.open_at_start(c, t0 + static_cast<int64_t>(m.options.open_timeout_s * 1e9));
      m.configure(c, conns[i].camera);
      m.setup_ptp(c, conns[i].camera);
      m.sync_clock(c, conns[i].camera);
      m.open_stream(c, &conns[i]);
      const Applied a = applied(static_cast<int>(i));
      m.log(kLogInfo,
            c.label + ": opened by " + a.opened_by + " (" + a.device_id + " at " + a.address +
                ") in " + fmt("%.2f", static_cast<double>(mono_ns() - t0) / 1e9) +
                " s: " + std::to_string(a.width) + "x" + std::to_string(a.height) + "+" +
                std::to_string(a.offset_x) + "+" + std::to_string(a.offset_y) +
                (a.binning_x > 1 || a.binning_y > 1
                     ? " binned " + std::to_string(a.binning_x) + "x" + std::to_string(a.binning_y)
                     : std::string()) +
                " " + a.pixel_format + ", TriggerMode " + a.trigger_mode + ", exposure " +
                fmt("%g", a.exposure_us) + " us, gain " + fmt("%g", a.gain_db) + ", " +
                (a.frame_rate_hz > 0 ? fmt("%g", a.frame_rate_hz) + " Hz, " : std::string()) +
                "packets " + std::to_string(a.packet_size) + " B, delay " +
                std::to_string(a.packet_delay_ns) + " ns, " + std::to_string(c.cfg.buffers) +
                " buffers of " + std::to_string(a.payload_bytes) + " B" +
                (a.features.empty() ? std::string() : "; features " + join(a.features)) +
                (a.stream_socket.empty() ? std::string() : "; stream through " + a.stream_socket));
      const int64_t want_buffer =
          m.options.socket_buffer_bytes > 0 ? m.options.socket_buffer_bytes : a.payload_bytes;
      if (rmem_max >= 0 && want_buffer > rmem_max && !clamp_logged) {
        clamp_logged = true;
        m.log(a.packet_socket ? kLogNotice : kLogWarning,
              "stream socket buffers of " + std::to_string(want_buffer) +
                  " bytes are clamped to net.core.rmem_max = " + std::to_string(rmem_max) +
                  " (raise it: sysctl net.core.rmem_max=" + std::to_string(want_buffer) + ")" +
                  (a.packet_socket
                       ? "; streams that get a packet socket (CAP_NET_RAW) do not use them"
                       : ""));
      }
    }
    for (size_t i = 0; i < m.cams.size(); ++i) m.start_acquisition(*m.cams[i], &conns[i]);
  } catch (...) {
    cleanup();
    m.sink = nullptr;
    throw;
  }
  m.started = true;
  for (size_t i = 0; i < m.cams.size(); ++i) {
    CameraState& c = *m.cams[i];
    m.install(c, conns[i]);
    c.keeper = std::thread(&Impl::run_keeper, &m, &c);
    if (c.cfg.trigger == TriggerMode::kSoftware)
      c.trigger_thread = std::thread(&Impl::run_trigger, &m, &c);
    if (m.latches_clock(c)) c.clock_thread = std::thread(&Impl::run_clock, &m, &c);
    if (c.cfg.time_source == TimeSource::kPtp) c.ptp_thread = std::thread(&Impl::run_ptp, &m, &c);
  }
  m.watchdog = std::thread(&Impl::run_watchdog, &m);
}

void AravisSource::stop() {
  Impl& m = *impl_;
  if (!m.started) return;
  {
    std::scoped_lock lock(m.watchdog_mu, m.trigger_mu);
    m.stopping.store(true);
  }
  m.watchdog_cv.notify_all();
  m.trigger_cv.notify_all();
  if (m.watchdog.joinable()) m.watchdog.join();
  for (auto& cp : m.cams) {
    if (cp->trigger_thread.joinable()) cp->trigger_thread.join();
    if (cp->clock_thread.joinable()) cp->clock_thread.join();
    if (cp->ptp_thread.joinable()) cp->ptp_thread.join();
  }
  for (auto& cp : m.cams) {
    { std::lock_guard<std::mutex> lock(cp->keeper_mu); }
    cp->keeper_cv.notify_all();
  }
  for (auto& cp : m.cams)
    if (cp->keeper.joinable()) cp->keeper.join();
  for (auto& cp : m.cams) {
    CameraState& c = *cp;
    c.streaming.store(false);
    c.watch_stream.store(nullptr);
    Connection conn;
    {
      std::lock_guard<std::mutex> lock(c.control_mu);
      conn = c.conn;
      c.conn = Connection{};
    }
    m.teardown(c, conn, Impl::Liveness::kProbe);
    c.connected.store(false);
  }
  m.join_reapers(true);
  m.started = false;
  m.sink = nullptr;
}

void AravisSource::health(std::vector<CameraHealth>* out) const {
  out->resize(impl_->cams.size());
  for (size_t i = 0; i < impl_->cams.size(); ++i) {
    const CameraState& c = *impl_->cams[i];
    CameraHealth& h = (*out)[i];
    h.id = c.cfg.id;
    h.connected = c.connected.load();
    h.frames = c.frames.load();
    h.incomplete = c.incomplete.load();
    h.timeouts = c.timeouts.load();
    h.other_failures = c.other_failures.load();
    h.underruns = c.underruns.load();
    h.queue_drops = c.queue_drops.load();
    h.missed_triggers = c.missed_triggers.load();
    h.missing_packets = c.missing_packets.load();
    h.resend_requests = c.resend_requests.load();
    h.reconnects = c.reconnects.load();
    h.last_frame_ns = c.last_frame_ns.load();
    h.clock_offset_s = h.clock_drift_ppm = h.clock_uncertainty_us = 0.0;  // *out is reused
    h.clock_sync_ns = 0;
    if (c.cfg.time_source == TimeSource::kHost) {
      h.clock = ClockState::kHost;
      h.clock_uncertainty_us = kHostTimeSigmaNs * 1e-3;
      continue;
    }
    if (c.cfg.time_source == TimeSource::kPtp) {
      // Synchronised, in holdover (it was, and is not now), or never since the connection; on
      // an arbitrary timescale the latch mapping decides as well.
      const int64_t now = realtime_ns();
      const bool synced_now = c.ptp_synced.load() && now - c.ptp_read_ns.load() < kPtpStaleNs;
      h.clock_sync_ns = c.ptp_synced_ns.load();
      if (h.clock_sync_ns == 0) {
        h.clock = ClockState::kUnsynced;
        continue;
      }
      if (!impl_->latches_clock(c)) {
        h.clock = synced_now ? ClockState::kSynced : ClockState::kInDoubt;
        h.clock_offset_s = impl_->options.ptp_timescale == PtpTimescale::kTai
                               ? -static_cast<double>(impl_->options.tai_minus_utc_s)
                               : 0.0;
        h.clock_uncertainty_us = impl_->ptp_sigma_ns(c, now) * 1e-3;
        continue;
      }
    }
    // A PTP camera on an arbitrary timescale not synchronised now is in doubt, however its
    // latches fit.
    const bool ptp_doubt =
        c.cfg.time_source == TimeSource::kPtp &&
        !(c.ptp_synced.load() && realtime_ns() - c.ptp_read_ns.load() < kPtpStaleNs);
    std::lock_guard<std::mutex> lock(c.clock_mu);
    const ClockFit& f = c.clock_map.fit();
    h.clock = !f.valid                              ? ClockState::kUnsynced
              : c.clock_map.in_doubt() || ptp_doubt ? ClockState::kInDoubt
                                                    : ClockState::kSynced;
    if (!f.valid) continue;
    // As a frame stamped now would be mapped (the rate's part grows with the distance).
    const int64_t camera_now =
        f.camera_ref_ns + static_cast<int64_t>(std::llround(
                              static_cast<double>(realtime_ns() - f.host_ref_ns) / f.rate));
    h.clock_offset_s = f.offset_s();
    h.clock_drift_ppm = f.drift_ppm();
    h.clock_uncertainty_us = c.clock_map.uncertainty_ns(camera_now) * 1e-3;
    h.clock_sync_ns = f.last_latch_host_ns;
  }
}

int AravisSource::lent(int camera) const {
  return impl_->cams.at(static_cast<size_t>(camera))->lent->load();
}

AravisSource::Applied AravisSource::applied(int camera) const {
  const CameraState& c = *impl_->cams.at(static_cast<size_t>(camera));
  std::lock_guard<std::mutex> lock(c.applied_mu);
  return c.applied;
}

}  // namespace planepose
