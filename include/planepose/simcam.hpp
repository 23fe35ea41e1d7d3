// The simulated cameras of `planepose sim` (issue 3): one Aravis ArvGvFakeCamera per camera of
// the rig, each serving the Renderer's frames over real GigE Vision (GVCP/GVSP) on the camera's
// configured address, plus the ground truth of every frame instant and the faults of the
// reliability tests (lost packets, a camera that is unplugged for a while, a frozen image).
//
// This is an I/O and threads layer above the pure renderer: each fake camera runs its own Aravis
// thread, which renders in its fill-pattern callback; one control thread hands out the truth and
// drives the fault schedule; one waker thread sends every camera a GVCP register read just after
// each grid instant, which works around an Aravis 0.8.26 fake-camera bug that otherwise stalls a
// camera for 100 ms now and then (simulator.cpp, run_waker). Camera and waker threads run
// SCHED_RR where the process may. LCM and CSV stay with the caller (a TruthSink).
//
// Time grid: free-running fake cameras fire at whole multiples of their frame period since the
// Unix epoch, so all of them fire together. Every frame is snapped to that grid (the instant at
// or before its real firing time; the first frame after AcquisitionStart fires off the grid,
// and the simulator holds it until the next grid instant, as a real camera exposes its first
// frame at its next tick), rendered for that trigger instant and stamped with it, so the frames
// of all cameras for one instant carry the same timestamp. Trajectory time 0 is the origin, the
// first grid instant at or after start(); instant k triggers at origin + k * period, and its
// frames carry GVSP frame id k % 65535 + 1. A rig on trigger lines (TriggerPulses below) is
// fired by the simulator's pulse generator instead: instant k is pulse k, on the generator's
// own clock, and a camera's frame id counts the frames it exposed.
//
// The camera's own registers: Width, Height, PixelFormat, the frame period (AcquisitionFrameRate)
// and ExposureTime start from the config and the GVSP packet size from its packet_size. A client
// that changes ExposureTime gets frames exposed that long (the truth keeps the configured
// exposure's mid-instant); one that changes the size or format gets black frames (counted); the
// grid stays the configured rate's. Gain is the config's gain_db, whatever GainRaw says.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "planepose/core.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/render.hpp"
#include "planepose/rig.hpp"
#include "planepose/trajectory.hpp"

namespace planepose {

// One camera's fault window, in seconds from the origin: [start_s, start_s + length_s).
struct FaultWindow {
  int camera = -1;  // index into Rig::cameras
  double start_s = 0.0;
  double length_s = 0.0;
};

// Parses CAMERA:START:LENGTH, CAMERA a camera id of the rig or its 0-based index, START >= 0
// and LENGTH > 0 in seconds. Throws std::invalid_argument whose message starts with "--FLAG"
// and says what was expected.
FaultWindow parse_fault_window(const std::string& flag, const std::string& value, const Rig& rig);

// Parses a lost-packet rate in permil (per thousand packets, fractional allowed, 0..1000).
// Throws std::invalid_argument whose message starts with "--lost-packets".
double parse_lost_packets(const std::string& value);

// A packet-loss burst (--lose): one camera's fault window in which its packets are dropped
// with probability permil / 1000 instead of the --lost-packets rate.
struct LossWindow {
  FaultWindow window;
  double permil = 0.0;
};

// Parses CAMERA:START:LENGTH:PERMIL: the window as parse_fault_window, then a rate as
// parse_lost_packets. Throws std::invalid_argument whose message starts with "--lose VALUE:".
LossWindow parse_loss_window(const std::string& value, const Rig& rig);

// A simulated camera's clock (--camera-clock). A GigE Vision camera stamps its frames with a tick
// counter of its own, from its power-up, at its quartz's rate; each simulated one does the same
// and answers latches of that counter (the timestamp control register, bit 1) with its value at
// the instant the latch command reached it, after a variable delay of 0.2-4 ms before the latch
// bit clears, as real cameras take up to a few ms. A camera back from a pause was powered up
// afresh: its counter starts again from 0 (a host clock goes on).
// PTP port states as the simulated cameras report them (PtpStatus, GevIEEE1588Status): the
// values of their enumeration entries, in SFNC's order.
enum class SimPtpStatus : uint32_t {
  kInitializing = 0,
  kFaulty = 1,
  kDisabled = 2,
  kListening = 3,
  kPreMaster = 4,
  kMaster = 5,
  kPassive = 6,
  kUncalibrated = 7,
  kSlave = 8,
};
const char* to_string(SimPtpStatus s);  // the enumeration entry's name: "Slave", ...

// TAI - UTC of the simulated PTP grandmaster (and of the host: the simulator's host clock is
// the master's UTC), seconds.
constexpr int64_t kSimTaiMinusUtcS = 37;

struct CameraClock {
  bool host = false;     // stamp host time (CLOCK_REALTIME) in ns, as Aravis' fake camera does
  double offset_s = 0;   // the counter at the simulator's start, seconds
  double drift_ppm = 0;  // camera seconds per host second, minus 1, in ppm
  uint64_t tick_hz = 1'000'000'000;
  double jitter_ns = 0;  // 1-sigma noise of each frame's stamp

  // PTP (IEEE 1588) with a grandmaster on the network (--ptp, or ptp=1): from the moment a
  // client enables PTP on the camera (PtpEnable, GevIEEE1588) it is Listening for ptp_listen_s,
  // then steps its clock to the master's time (TAI, kSimTaiMinusUtcS ahead of the host's UTC)
  // but for ptp_step_error_ns, which its servo then removes with time constant kSimPtpServoTauS
  // (Uncalibrated), and it is a Slave once the servo error is under kSimPtpSlaveNs. Its time
  // stays ptp_error_ns off the master's: the path's asymmetry and timestamping, which its offset
  // from master (the servo's error as the camera measures it) never shows. Without a master
  // (ptp false) a camera whose PTP is enabled listens forever and keeps its own counter. PTP
  // disabled again: the counter of its own (the daemon never disables it).
  bool ptp = false;
  double ptp_error_ns = 0;
  double ptp_listen_s = 2.0;
  double ptp_step_error_ns = 100'000;

  // The counter, in ticks, at host time `host_ns`; `start_ns` is the simulator's start (or the
  // camera's latest power-up), `ptp_enabled_ns` when its PTP was enabled (0: it is not).
  uint64_t ticks_at(int64_t host_ns, int64_t start_ns, int64_t ptp_enabled_ns = 0) const;
  // Its PTP port state, and the servo's error in ns (0 before the step), at `host_ns`.
  SimPtpStatus ptp_status(int64_t host_ns, int64_t ptp_enabled_ns, double* servo_error_ns) const;
};
constexpr double kSimPtpServoTauS = 0.25;
constexpr double kSimPtpSlaveNs = 1000.0;

// Parses CAMERA:host or CAMERA:offset_s=X,drift_ppm=Y,tick_hz=F,jitter_ns=J,ptp=0|1,
// ptp_error_ns=E,ptp_listen_s=L,ptp_step_error_ns=S (any of them; those not given: offset 0,
// 0 ppm, 1 GHz, no jitter, no PTP, and with ptp=1 an error of 0, 2 s listening, a 100 us step
// error), CAMERA an id or 0-based index. Throws std::invalid_argument whose message starts with
// "--camera-clock VALUE:".
std::pair<int, CameraClock> parse_camera_clock(const std::string& value, const Rig& rig);

// The default clock of camera `index`: an offset of 100-1000 s since its power-up and a drift of
// 20-50 ppm either way, from `seed`, at 1 GHz; with `ptp`, PTP with a master: an error of 1-5 us
// either way, 1.5-2.5 s listening, a step error of 50-200 us either way.
CameraClock default_camera_clock(uint64_t seed, int index, bool ptp = false);

// The simulated trigger generator. A rig whose cameras are set to a trigger line
// (`trigger: line0`..`line3`) is wired to one pulse generator that fires every camera at once
// at rate_hz, on the generator's own clock: pulse k fires at
//   origin + k * period * (1 + drift_ppm * 1e-6) + jitter_k,
// jitter_k a normal draw of 1-sigma jitter_us keyed by (seed, k) (cut at 4 sigma). Each camera
// is wired to the line its config names and exposes only on pulses of that line while its
// TriggerMode is On and its TriggerSource is that line; a dropped pulse (--drop-trigger) never
// reaches that camera, as through a loose connector, and its frame counter does not advance.
struct TriggerPulses {
  double drift_ppm = 0.0;
  double jitter_us = 0.0;
  // The instant pulse k fires, host CLOCK_REALTIME ns.
  int64_t at(int64_t origin_ns, int64_t period_ns, int64_t k, uint64_t seed) const;
};

// The generator's default clock error, from `seed`: 1-10 ppm fast or slow.
double default_trigger_drift_ppm(uint64_t seed);

// Whether pulse k is dropped for `camera` at `permil` per thousand (keyed by seed, camera, k).
bool trigger_dropped(uint64_t seed, int camera, int64_t k, double permil);

// Parses CAMERA:PERMIL (--drop-trigger), CAMERA an id or 0-based index, PERMIL in [0, 1000].
// Throws std::invalid_argument whose message starts with "--drop-trigger VALUE:".
std::pair<int, double> parse_drop_trigger(const std::string& value, const Rig& rig);

// The GenICam description the simulated cameras serve: Aravis' fake camera's own, with what a
// real camera has and it lacks: TriggerSource Line0..Line3 and Software in a register of the
// simulator's (kSimTriggerSourceRegister, indexed by TriggerSelector as the fake camera's
// trigger registers are) and TriggerSoftware on a register of the simulator's, so that a
// software trigger fires only a camera whose source is Software (the simulator passes it on).
// Throws std::runtime_error when `stock` lacks a node it rewrites (another Aravis version).
// PTP: `legacy_ptp` serves the older GigE Vision names (GevIEEE1588, GevIEEE1588Status,
// GevIEEE1588OffsetFromMaster, read live), else SFNC's (PtpEnable, PtpStatus,
// PtpOffsetFromMaster, valid after a PtpDataSetLatch), on the same registers.
std::string sim_genicam_xml(const std::string& stock, bool legacy_ptp = false);
constexpr uint32_t kSimTriggerSourceRegister = 0x4000;    // + 0x20 per TriggerSelector entry
constexpr uint32_t kSimTriggerSoftwareRegister = 0x4040;  // TriggerSoftware writes 1 here
constexpr uint32_t kSimTriggerSourceSoftware = 4;         // its value for Software; LineN is N
constexpr uint32_t kSimPtpEnableRegister = 0x4100;        // 1: PTP enabled
constexpr uint32_t kSimPtpStatusRegister = 0x4104;        // SimPtpStatus
constexpr uint32_t kSimPtpOffsetRegister = 0x4108;  // offset from master, ns, signed 64-bit BE
constexpr uint32_t kSimPtpLatchRegister = 0x4110;   // PtpDataSetLatch writes 1 here
// Which cameras serve the older PTP names: every second one (index 1, 3, ...), so that a rig of
// two exercises both schemes.
inline bool sim_legacy_ptp_names(int camera_index) {
  return camera_index % 2 == 1;
}

struct SimOptions {
  Trajectory trajectory{TrajectoryKind::kPaper52};
  uint64_t seed = 1;
  // 0 = unbounded; else the truth covers the instants triggered before origin + duration.
  double duration_s = 0.0;
  // Every GVSP packet of every camera is dropped with probability permil / 1000 (the fake
  // camera does not answer resend requests, so each lost packet loses its frame).
  double lost_packets_permil = 0.0;
  std::vector<FaultWindow> pauses;   // the camera is unplugged: no GVCP, no GVSP, no sockets
  std::vector<FaultWindow> freezes;  // frames keep coming with fresh timestamps, same image
  // The camera's thread stands still for the window, as a host's vCPU that the hypervisor
  // stopped: it then sends the frames it owes, late, each for its own instant (SimCameraStats).
  std::vector<FaultWindow> holds;
  std::vector<LossWindow> losses;  // packet-loss bursts at their own rate
  // --camera-clock: (camera, clock); the cameras not listed get default_camera_clock(), with PTP
  // where `ptp` (--ptp).
  std::vector<std::pair<int, CameraClock>> clocks;
  bool ptp = false;
  // The trigger generator of a rig on trigger lines (--trigger-jitter-us, --trigger-drift-ppm;
  // none given: default_trigger_drift_ppm(seed), no jitter).
  std::optional<TriggerPulses> trigger;
  std::vector<std::pair<int, double>> drop_triggers;  // --drop-trigger: (camera, permil)

  // Empty when fine, else what is wrong, naming the option as the command line spells it
  // ("--pause cam1:...: ..."). Also checks what the fake camera can serve of the rig.
  std::string check(const Rig& rig) const;
};

// The truth of one frame instant.
struct TruthSample {
  int64_t seq = 0;  // instant index k since the origin
  // origin + k * period, or pulse k's instant on a trigger line: the instant's exposure start.
  int64_t trigger_ns = 0;
  int64_t mid_exposure_ns = 0;  // trigger + exposure / 2, the instant the pose refers to
  Rigid3 ground_from_body;      // at mid-exposure
  BodyRates rates;              // at mid-exposure
};

// Called from the control thread once per instant, in order, as soon as the instant has
// triggered; it must not block for long. An exception stops the truth and is reported by
// Simulator::error().
using TruthSink = std::function<void(const TruthSample&)>;

// Scheduling of a fake camera's thread (see SimCameraStats::priority).
enum class ThreadPriority : int { kNormal = 0, kHigh = 1, kRealtime = 2 };
const char* to_string(ThreadPriority p);  // "normal", "nice -10", "SCHED_RR 20"

struct SimCameraStats {
  std::string id;
  int64_t frames = 0;         // fill-pattern callbacks (frames handed to the GVSP sender)
  int64_t frozen = 0;         // of these, repeated images of a freeze
  int64_t skipped = 0;        // grid instants never sent (more than 0.5 s behind while streaming)
  int64_t late = 0;           // frames sent a period or more after their instant (catching up)
  int64_t late_max_ns = 0;    // the latest a frame went out after its instant
  int64_t bad_geometry = 0;   // frames a client asked in another size/format/binning: black
  int64_t render_ns = 0;      // total render time
  int64_t render_max_ns = 0;  // slowest render
  bool paused = false;        // unplugged now
  bool losing = false;        // in a --lose window now
  int64_t unplugged_ns = 0;  // host time its latest pause had closed it (no packet after); 0: never
  int64_t restarts = 0;      // times it came back after a pause
  int priority = -1;         // ThreadPriority its thread got; -1 before its first frame
  int64_t latches = 0;       // latches of its counter answered
  int64_t pulses = 0;        // trigger pulses that reached it while set to its line and acquiring
  int64_t pulses_dropped = 0;  // pulses --drop-trigger kept from it
  // Pulses it never exposed because its thread was more than 8 pulses behind (a host that did
  // not run it): none on a machine that keeps up.
  int64_t pulses_overrun = 0;
  int64_t software_ignored = 0;  // TriggerSoftware commands while its source was not Software
  CameraClock clock;
  SimPtpStatus ptp_status = SimPtpStatus::kDisabled;  // now
  bool legacy_ptp_names = false;                      // GevIEEE1588*, else SFNC's Ptp*
};

class Simulator {
 public:
  // Builds the renderer (its warm-up takes a fraction of a second). Throws std::invalid_argument
  // when options.check(rig) or the render options fail.
  Simulator(const Rig& rig, const RenderOptions& render, SimOptions options);
  ~Simulator();  // stop()
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  // Fixes the origin, creates the fake cameras and starts the control thread. Throws
  // std::runtime_error naming the camera and address when one cannot be served (no interface
  // with that address, GVCP port taken).
  void start(TruthSink sink = {});
  // Destroys the fake cameras (joining their threads, closing their sockets) and joins the
  // control thread. Idempotent; safe to call at any time after construction.
  void stop();

  // After start(): unplugs `camera` from now for length_s, as a --pause window would; for a
  // test that must unplug a camera once its client streams, whenever that is. Any thread.
  // Throws std::invalid_argument for a camera the rig does not have or a length not > 0, and
  // std::logic_error before start(), after stop(), or when the window overlaps another pause of
  // that camera.
  void pause(int camera, double length_s);

  // After start(): the grid and the time origin.
  int64_t origin_ns() const;
  int64_t period_ns() const;
  int64_t exposure_ns() const;  // of camera 0, the exposure the truth's mid-instant refers to
  // True once the truth of every instant of a bounded run has been handed out.
  bool finished() const;
  int64_t truth_count() const;  // instants handed to the sink so far
  // The pulse generator of a rig on trigger lines; null when its cameras are on none.
  const TriggerPulses* trigger_pulses() const;
  std::string error() const;  // first failure of the sink or of a camera restart; empty if none

  std::vector<SimCameraStats> stats() const;
  const Renderer& renderer() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// A FrameSource without a network: renders the rig's frames with the project's renderer on its
// own thread and hands them to the pipeline directly, as if the cameras had delivered them (the
// pipeline tests, and the live latency of `planepose bench`). Instant k triggers at
// origin + k * period, the origin being the first period boundary after start(); its frames are
// rendered for trajectory time k * period (their noise keyed by that, so a run's images do not
// depend on when it started). Not real-time (the default), it delivers as fast as the pipeline
// takes frames from a small pool per camera, waiting for a free buffer rather than dropping (a
// replay does the same); real-time, it delivers each instant when its exposure has ended on the
// host clock and a full queue drops the frame, as a camera's would.
class RenderSource final : public FrameSource {
 public:
  RenderSource(const Rig& rig, const RenderOptions& render, Trajectory trajectory, int frames,
               int64_t period_ns, uint64_t seed, int buffers = 6);
  ~RenderSource() override;  // stop()
  RenderSource(const RenderSource&) = delete;
  RenderSource& operator=(const RenderSource&) = delete;

  // Frames k of `camera` in [first, last) are not delivered (a camera that missed triggers).
  void skip(int camera, int first, int last);  // before start()
  // Frames first..last-1 of `camera` state their time uncertain by sigma_ns (1-sigma), as a
  // live camera's do while its clock mapping is in doubt; the others exact. Before start().
  void state_time_sigma(int camera, int first, int last, double sigma_ns);
  void set_realtime(bool on);  // before start()
  // Renders every frame now (one thread per camera) and keeps them, so that delivering costs
  // no rendering: what a real-time run then measures is the pipeline, not the renderer. Needs
  // frames x cameras x image size of memory. Before start(); every start() delivers them.
  void prerender();
  void set_disconnected(int camera, bool disconnected);  // health's `connected`; any time

  int64_t origin_ns() const;  // after start()
  const Trajectory& trajectory() const;
  FrameSink* sink() const;
  // CPU time its delivering thread has used since start(), for separating the source's cost
  // from the pipeline's (any thread; updated once per instant).
  int64_t thread_cpu_ns() const;
  // The host clock of FrameInfo::host_complete_ns and PoseOutput's times (CLOCK_REALTIME).
  static int64_t clock_ns();

  int camera_count() const override;
  // Starts delivering from instant 0; after a stop() it starts over (with a new origin).
  void start(FrameSink* sink) override;
  void stop() override;
  void health(std::vector<CameraHealth>* out) const override;
  bool finished() const override;
  bool realtime() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Frame period of the simulated rig: the cameras' common rate as the fake camera runs it (a
// whole number of microseconds). Throws std::invalid_argument when the rig has no cameras, their
// rates differ or 1e6 / rate is not a whole number of microseconds.
int64_t sim_period_ns(const Rig& rig);

}  // namespace planepose
