// Live acquisition from GigE Vision cameras through Aravis 0.8 (issue 5, docs/architecture.md,
// docs/network.md): one AravisSource serves every camera of the rig as a FrameSource. Per camera it
// opens the device (serial, user id or address), applies the configured settings and reads back
// what the camera accepted, runs a pool of `Camera::buffers` Aravis buffers and one stream thread
// of its own that lends complete frames to the sink as FrameHandles (the buffer goes back to its
// stream when the handle is released, from any thread, also after stop()). A watchdog reports a
// camera that falls silent (CameraEvent::kLost) within a few ms of its deadline and hands it to
// that camera's keeper thread. A camera that still answers GVCP and streams again within
// first_frame_timeout_s (a stall) is back without a reconnect (kReconnected, reconnects
// unchanged); otherwise the keeper tears its Aravis objects down off the stream thread and opens
// the camera again, with exponential backoff between attempts and a cheap GVCP probe every
// ~0.1 s before them, until it answers (kReconnected, reconnects + 1); a camera configured by
// serial that stays silent at its address is looked for by serial every rediscover_after_s and
// reopened wherever it answers. After start() the source never throws and never gives up on a
// camera.
//
// Threads: per camera a stream thread (pops buffers; raised priority where permitted) and a
// keeper thread (reconnects); one watchdog; one software-trigger thread when a camera is
// software-triggered; short-lived reaper threads that finalise the Aravis objects of a dead
// camera (Aravis spends ~10 s in GVCP timeouts on them). Frames reach the sink on the stream
// threads, kLost on the watchdog thread and kReconnected on the keeper threads; events are
// serialised (one at a time). A sink must not call stop() from its callbacks.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "planepose/pipeline.hpp"
#include "planepose/rig.hpp"

namespace planepose {

enum class PacketSocket { kAuto, kOn, kOff };

// The timescale of the PTP master (time_source ptp): TAI (a grandmaster with a GNSS or other
// TAI reference; the host's CLOCK_REALTIME is UTC, tai_minus_utc_s behind), UTC, or arbitrary
// (no reference: the cameras agree with each other, and each is mapped to the host by latches
// of its PTP clock, as time_source latch maps a counter).
enum class PtpTimescale { kTai, kUtc, kArbitrary };

// Which receive path a camera's stream takes, and why (for the log).
struct StreamSocketChoice {
  bool packet_socket = false;
  std::string why;
};

// kAuto: plain UDP sockets where the socket receive buffer (socket_buffer_bytes, 0: one frame,
// clamped to net.core.rmem_max; rmem_max < 0: unknown) holds two of the camera's frames, since
// Aravis hands a packet socket's packets over in blocks, a partly filled one after a 5 ms timer,
// so that a frame reaches the pipeline up to 5 ms late; else the packet socket, which needs no
// socket buffer, where the process may open one (packet_socket_permitted: CAP_NET_RAW), else UDP
// sockets with a warning that frames will be lost. kOn / kOff: as asked (kOn falls back to UDP
// sockets without CAP_NET_RAW, as Aravis does). Pure: the caller reads rmem_max and the
// permission.
StreamSocketChoice choose_stream_socket(PacketSocket mode, int64_t payload_bytes,
                                        int64_t socket_buffer_bytes, int64_t rmem_max,
                                        bool packet_socket_permitted);

// Empty when a GVSP packet of `packet_size` bytes (IP and UDP headers included, as GigE Vision
// counts it) fits the MTU of the interface `interface_name` that reaches the camera, else the
// problem and its fix.
std::string packet_size_problem(int packet_size, int mtu, const std::string& interface_name);

// Trigger pulses a camera on a trigger line missed between two frames it delivered: the pulses
// the frames' times span (dt_ns / period_ns, rounded) less the frames its counter says it
// exposed (frame ids: 16-bit GVSP block ids 1..65535 that wrap past 0; an id above 65535 is a
// 64-bit extended one, which does not wrap). A frame exposed and lost on the way advances the
// counter and is no missed pulse (the stream counts it); a pulse that never reached the camera
// advances nothing. 0 for spans the counter cannot tell apart (more than 30000 periods, or
// times that go backwards).
int64_t pulses_missed(int64_t dt_ns, int64_t period_ns, uint64_t previous_id, uint64_t id);

// Acquisition settings that Camera (rig.hpp) does not carry; the same for every camera.
struct AcquisitionOptions {
  int64_t packet_delay_ns = 0;  // GevSCPD, inter-packet delay; 0 leaves none
  // Stream socket receive buffer: 0 = Aravis' auto mode (the payload size), else this many bytes
  // (the kernel clamps either to net.core.rmem_max; a packet-socket stream does not use it).
  // Not 0 by default: measured on the simulated rig with plain UDP sockets, auto mode holds less
  // than one burst-sent frame (a 8000-byte datagram takes a 16 kB slab) and lost ~90% of the
  // frames of two cameras, where 16 MiB (clamped to rmem_max = 4 MiB here) lost none.
  int socket_buffer_bytes = 16 << 20;
  bool packet_resend = true;  // ask the camera to resend missing packets
  // Aravis completes frames in order: a frame that waits for resent packets holds back every
  // frame after it. A gap is asked for again after packet_timeout_ms, and an incomplete frame is
  // given up after frame_retention_ms: about two frame periods at 100 Hz.
  double packet_timeout_ms = 5.0;    // Aravis stream "packet-timeout"
  double frame_retention_ms = 20.0;  // Aravis stream "frame-retention": incomplete frame kept
  double open_timeout_s = 5.0;       // start(): how long a camera may take to answer
  // After (re)starting acquisition, how long the first frame may take before the camera counts
  // as lost (the first frame of a stream comes ~0.1 s after AcquisitionStart).
  double first_frame_timeout_s = 1.0;
  double reconnect_initial_s = 0.2;  // backoff of the reconnect attempts: doubles per attempt
  double reconnect_max_s = 5.0;      // ... up to this
  // A camera configured by serial that has not answered at its last address for this long is
  // looked for by its serial (an Aravis discovery, ~1 s, repeated every rediscover_after_s):
  // one that comes back at another address (a DHCP lease, a replaced switch) is reopened there.
  // Not sooner: a cable that is only briefly out comes back faster through the address probe.
  double rediscover_after_s = 5.0;
  // A camera that sends nothing (no complete frame, no frame start, no underrun) for this many
  // frame periods (1 / Camera::rate_hz) is lost.
  double lost_after_periods = 3.0;
  // SCHED_RR priority of the stream threads (and of Aravis' receive threads); where that is not
  // permitted, nice -10; where neither is, they stay as they are and the log says so. 0: leave
  // the threads' scheduling alone.
  int thread_priority = 10;
  // How Aravis receives each camera's stream: kOn through a packet socket where it can
  // (CAP_NET_RAW), kOff through plain UDP sockets (ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED),
  // kAuto as choose_stream_socket() decides per camera. Not kAuto by default yet: the UDP path
  // has one full run of the live tests behind it, the packet socket many (docs/network.md).
  PacketSocket packet_socket = PacketSocket::kOn;
  // Sensor ROI = the configured resolution, centred on the sensor (else at offset 0, 0).
  bool center_roi = true;
  // Cameras on time_source ptp: the master's timescale, TAI - UTC (37 s since 2017; no leap
  // second is scheduled), the largest |offset from master| of a synchronised camera, and the
  // 1-sigma a frame's time is stated with beyond that offset (path asymmetry and timestamping,
  // which no offset from master shows: cameras on one master agree within ~2-10 us).
  PtpTimescale ptp_timescale = PtpTimescale::kTai;
  int tai_minus_utc_s = 37;
  double ptp_max_offset_us = 1.0;
  double ptp_uncertainty_us = 5.0;

  // Empty when fine, else what is wrong, naming the field.
  std::string check() const;
};

// The `acquisition` section of the config (options.hpp).
const OptionSection<AcquisitionOptions>& acquisition_options_section();

// Log levels of the log callback (syslog / sd-daemon numbering).
enum LogLevel : int { kLogError = 3, kLogWarning = 4, kLogNotice = 5, kLogInfo = 6, kLogDebug = 7 };
// One line per call, no timestamp, no trailing newline (journald adds both). May be called from
// any of the source's threads (one at a time).
using LogFunction = std::function<void(int level, const std::string& line)>;

class AravisSource : public FrameSource {
 public:
  // Throws std::invalid_argument when options.check() fails or a camera of the rig has no
  // serial, user id or address. An empty log writes "<level>line" to stderr.
  AravisSource(const Rig& rig, const AcquisitionOptions& options, LogFunction log = {});
  ~AravisSource() override;  // stop()
  AravisSource(const AravisSource&) = delete;
  AravisSource& operator=(const AravisSource&) = delete;

  int camera_count() const override;
  // Opens and configures every camera, then starts them all. Throws std::runtime_error naming
  // the camera (id, serial/address) and the setting when a camera does not answer within
  // open_timeout_s or refuses a setting that matters (pixel format, size, trigger mode; exposure
  // off by more than 1%); nothing is left open then. Gain, frame rate, packet size and packet
  // delay that the camera does not take as asked are logged as warnings. Throws
  // std::logic_error when already started.
  void start(FrameSink* sink) override;
  // Stops acquisition, joins every thread (including the teardown of cameras that died, which
  // can take Aravis several seconds), unrefs everything. Idempotent. Handles still lent out
  // stay valid; releasing them later frees their buffers.
  void stop() override;
  void health(std::vector<CameraHealth>* out) const override;

  // What the camera accepted at the last (re)connection (readback), for logs and tests.
  struct Applied {
    std::string device_id;  // Aravis device id the camera was opened with
    std::string address;    // its IPv4 address (reconnects go there)
    std::string opened_by;  // "serial", "user id" or "address"
    int width = 0, height = 0, offset_x = 0, offset_y = 0;  // delivered (binned) pixels
    int binning_x = 1, binning_y = 1;
    std::string pixel_format;
    std::string trigger_mode;  // TriggerMode readback ("Off", "On")
    double exposure_us = 0, gain_db = 0, frame_rate_hz = 0;
    int packet_size = 0;
    int64_t packet_delay_ns = 0;
    int64_t payload_bytes = 0;
    bool packet_socket = false;  // the stream's receive path (choose_stream_socket)
    std::string stream_socket;   // ... and why, for the log
    // The `features` entries as read back, in order: NAME=VALUE, or NAME for a command.
    std::vector<std::string> features;
    // time_source ptp: the feature that enabled PTP ("PtpEnable", or the older "GevIEEE1588").
    std::string ptp_enable_feature;
    // CLOCK_REALTIME when the camera acknowledged AcquisitionStart (the latest connection's):
    // its first_frame_timeout_s counts from here.
    int64_t acquisition_start_ns = 0;
  };
  // Readback of camera `camera` (empty before start()).
  Applied applied(int camera) const;
  // Frames of camera `camera` lent out now: handles not yet released (any thread).
  int lent(int camera) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace planepose
