#include "grab.hpp"

#include <arpa/inet.h>
#include <arv.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>

#include "planepose/core.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/timebase.hpp"

namespace planepose::testing {

namespace {

uint64_t rotl(uint64_t x, int r) {
  return (x << r) | (x >> (64 - r));
}

constexpr int kSocketBufferBytes = 16 << 20;

// What GigE Vision clients do (arv-viewer, arv-camera-test): the stream thread realtime, else
// high priority, where the process may (root); otherwise it stays as it is. Direct calls, not
// arv_make_thread_realtime(), whose rtkit fallback starts a D-Bus connection and its thread.
// Also leaves the receive thread's accesses unchecked by TSan, as AravisSource does (see
// tsan_ignore_this_thread in core.hpp).
void stream_thread_priority(void*, ArvStreamCallbackType type, ArvBuffer*) {
  if (type == ARV_STREAM_CALLBACK_TYPE_EXIT) tsan_check_this_thread();
  if (type != ARV_STREAM_CALLBACK_TYPE_INIT) return;
  tsan_ignore_this_thread();
  const pid_t tid = static_cast<pid_t>(syscall(SYS_gettid));
  sched_param p{};
  p.sched_priority = 10;
  if (sched_setscheduler(tid, SCHED_RR | SCHED_RESET_ON_FORK, &p) != 0)
    setpriority(PRIO_PROCESS, static_cast<id_t>(tid), -10);
}

int count_packet_sockets() {
  std::ifstream in("/proc/self/net/packet");
  if (!in) return -1;
  std::string line;
  int n = -1;  // the header line
  while (std::getline(in, line)) ++n;
  return n < 0 ? 0 : n;
}

std::string take_error(GError** error, const std::string& what) {
  std::string m = what + ": " + ((*error) != nullptr ? (*error)->message : "failed");
  g_clear_error(error);
  return m;
}

}  // namespace

int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

Digest digest(const uint8_t* data, size_t size) {
  uint64_t a = 0x9e3779b97f4a7c15ull ^ size, b = 0xc2b2ae3d27d4eb4full + size;
  size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    uint64_t w;
    std::memcpy(&w, data + i, 8);
    a = rotl(a ^ w, 27) * 0x9e3779b97f4a7c15ull;
    b = (rotl(b, 31) + w) * 0xff51afd7ed558ccdull;
  }
  for (; i < size; ++i) {
    a = (a ^ data[i]) * 0x100000001b3ull;
    b = (b + data[i]) * 0xc4ceb9fe1a85ec53ull;
  }
  return {a ^ (b >> 29), b ^ (a >> 31)};
}

namespace {

// Latches the counter at each of `at_ns` until `stop` (the control channel is the grab's own:
// Aravis serialises its GVCP transactions across threads).
void latch_loop(ArvDevice* device, const std::vector<int64_t>& at_ns, const std::atomic<bool>* stop,
                std::vector<GrabLatch>* out) {
  GError* error = nullptr;
  guint32 hz_high = 0, hz_low = 0;
  arv_device_read_register(device, gev_timestamp::kTickFrequencyHigh, &hz_high, &error);
  if (error == nullptr)
    arv_device_read_register(device, gev_timestamp::kTickFrequencyLow, &hz_low, &error);
  const uint64_t tick_hz = (uint64_t{hz_high} << 32) | hz_low;
  for (const int64_t at : at_ns) {
    while (realtime_ns() < at && !stop->load())
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    if (stop->load()) return;
    GrabLatch l;
    if (error != nullptr) {
      l.error = take_error(&error, "tick frequency");
      out->push_back(l);
      return;
    }
    l.sent_ns = realtime_ns();
    arv_device_write_register(device, gev_timestamp::kControl, gev_timestamp::kLatch, &error);
    l.acked_ns = realtime_ns();
    if (error == nullptr) {
      for (;;) {
        guint32 control = 0;
        arv_device_read_register(device, gev_timestamp::kControl, &control, &error);
        if (error != nullptr) break;
        if ((control & gev_timestamp::kLatch) == 0) {
          l.answered_ns = realtime_ns();
          break;
        }
        if (realtime_ns() - l.acked_ns > 1'000'000'000) break;
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
    guint32 high = 0, low = 0;
    if (error == nullptr && l.answered_ns != 0) {
      arv_device_read_register(device, gev_timestamp::kValueHigh, &high, &error);
      if (error == nullptr)
        arv_device_read_register(device, gev_timestamp::kValueLow, &low, &error);
      l.camera_ns = camera_ticks_to_ns((uint64_t{high} << 32) | low, tick_hz);
    }
    if (error != nullptr) l.error = take_error(&error, "latch");
    out->push_back(l);
  }
}

}  // namespace

static void apply_step(ArvCamera* camera, const GrabOptions::Step& s, GError** error) {
  if (s.value.empty())
    arv_camera_execute_command(camera, s.name.c_str(), error);
  else
    arv_device_set_features_from_string(arv_camera_get_device(camera),
                                        (s.name + "=" + s.value).c_str(), error);
}

GrabResult grab(const GrabOptions& o, std::atomic<bool>* started,
                const std::atomic<int64_t>* stop_at_ns) {
  // The thread that takes the frames (and digests them) runs as the daemon's stage threads do
  // (pipeline.thread_priority): a busy machine must not keep the buffers from going back.
  bool raised = false;
  raise_thread_priority(PipelineOptions{}.thread_priority, &raised);
  GrabResult r;
  // Packet sockets already open in the namespace (the simulator's, which sees latch commands).
  const int packet_sockets_before = count_packet_sockets();
  GError* error = nullptr;
  ArvCamera* camera = arv_camera_new(o.address.c_str(), &error);
  if (camera == nullptr) {
    r.error = take_error(&error, "arv_camera_new(" + o.address + ")");
    if (started != nullptr) started->store(true);
    return r;
  }
  ArvStream* stream = nullptr;
  bool acquiring = false;
  do {
    // The fake camera ignores test packets: keep the configured size rather than negotiate.
    arv_camera_gv_set_packet_size_adjustment(camera, ARV_GV_PACKET_SIZE_ADJUSTMENT_NEVER);
    arv_camera_gv_set_packet_size(camera, o.packet_size, &error);
    if (error != nullptr) {
      r.error = take_error(&error, "set packet size");
      break;
    }
    arv_camera_gv_set_stream_options(camera, o.packet_socket
                                                 ? ARV_GV_STREAM_OPTION_NONE
                                                 : ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
    arv_camera_set_acquisition_mode(camera, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
    if (error != nullptr) {
      r.error = take_error(&error, "set acquisition mode");
      break;
    }
    for (const GrabOptions::Step& s : o.before) {
      apply_step(camera, s, &error);
      if (error != nullptr) break;
    }
    if (error != nullptr) {
      r.error = take_error(&error, "a setting before the start");
      break;
    }
    stream = arv_camera_create_stream(camera, &stream_thread_priority, nullptr, &error);
    if (stream == nullptr) {
      r.error = take_error(&error, "arv_camera_create_stream");
      break;
    }
    // The default socket buffer (~208 kB) is smaller than one frame; a few frames of room let
    // a descheduled stream thread catch up (the kernel clamps it to net.core.rmem_max).
    g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED, "socket-buffer-size",
                 kSocketBufferBytes, nullptr);
    const guint payload = arv_camera_get_payload(camera, &error);
    if (error != nullptr) {
      r.error = take_error(&error, "get payload");
      break;
    }
    for (int i = 0; i < o.buffers; ++i)
      arv_stream_push_buffer(stream, arv_buffer_new(payload, nullptr));
    arv_camera_start_acquisition(camera, &error);
    if (error != nullptr) {
      r.error = take_error(&error, "start acquisition");
      break;
    }
    acquiring = true;
    r.started_ns = realtime_ns();
    if (started != nullptr) started->store(true);
    r.frames.reserve(1024);
    std::atomic<bool> latch_stop{false};
    std::thread latcher;
    if (!o.latch_at_ns.empty())
      latcher = std::thread(latch_loop, arv_camera_get_device(camera), std::cref(o.latch_at_ns),
                            &latch_stop, &r.latches);
    bool counted_sockets = false;
    size_t next_step = 0;
    while (realtime_ns() < stop_at_ns->load()) {
      while (next_step < o.steps.size() && realtime_ns() >= o.steps[next_step].at_ns) {
        apply_step(camera, o.steps[next_step++], &error);
        r.steps_done_ns.push_back(realtime_ns());
        if (error != nullptr && r.error.empty()) r.error = take_error(&error, "a step");
        g_clear_error(&error);
      }
      ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream, 50'000);
      if (buffer == nullptr) continue;
      if (arv_buffer_get_status(buffer) == ARV_BUFFER_STATUS_SUCCESS) {
        size_t size = 0;
        const auto* data = static_cast<const uint8_t*>(arv_buffer_get_data(buffer, &size));
        GrabbedFrame f;
        f.timestamp_ns = static_cast<int64_t>(arv_buffer_get_timestamp(buffer));
        f.frame_id = arv_buffer_get_frame_id(buffer);
        if (o.digests) f.digest = digest(data, size);
        if (static_cast<int>(r.frames.size()) < o.keep) f.bytes.assign(data, data + size);
        r.frames.push_back(std::move(f));
        if (!counted_sockets) {
          r.packet_sockets_seen = count_packet_sockets() - packet_sockets_before;
          counted_sockets = true;
        }
      }
      arv_stream_push_buffer(stream, buffer);
    }
    latch_stop.store(true);
    if (latcher.joinable()) latcher.join();
  } while (false);

  if (acquiring) arv_camera_stop_acquisition(camera, nullptr);
  if (stream != nullptr) {
    guint64 completed = 0, failures = 0, underruns = 0, resent = 0, missing = 0;
    arv_stream_get_statistics(stream, &completed, &failures, &underruns);
    arv_gv_stream_get_statistics(ARV_GV_STREAM(stream), &resent, &missing);
    r.completed = completed;
    r.failures = failures;
    r.underruns = underruns;
    r.resent = resent;
    r.missing_packets = missing;
    g_object_unref(stream);
  }
  g_object_unref(camera);
  if (started != nullptr) started->store(true);
  return r;
}

bool camera_answers(const std::string& address, std::string* error) {
  GError* e = nullptr;
  ArvCamera* camera = arv_camera_new(address.c_str(), &e);
  if (camera == nullptr) {
    if (error != nullptr) *error = e != nullptr ? e->message : "no camera";
    g_clear_error(&e);
    return false;
  }
  g_object_unref(camera);
  return true;
}

bool gvcp_answers(const std::string& address, int timeout_ms) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(3956);
  inet_pton(AF_INET, address.c_str(), &to.sin_addr);
  // GVCP header (key 0x42, ack required, READREG_CMD 0x0080, 4 bytes, request id 1), then the
  // register: 0x0000, the bootstrap version register every device has.
  const uint8_t cmd[12] = {0x42, 0x01, 0x00, 0x80, 0x00, 0x04, 0x00, 0x01, 0, 0, 0, 0};
  bool answered = false;
  if (sendto(fd, cmd, sizeof cmd, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) ==
      static_cast<ssize_t>(sizeof cmd)) {
    pollfd p{fd, POLLIN, 0};
    uint8_t ack[64];
    answered = poll(&p, 1, timeout_ms) == 1 && recv(fd, ack, sizeof ack, 0) >= 8 &&
               ack[2] == 0x00 && ack[3] == 0x81;  // READREG_ACK
  }
  close(fd);
  return answered;
}

}  // namespace planepose::testing
