// planepose sim: the rig's cameras as simulated GigE Vision cameras, plus the ground truth on LCM.
#include <pthread.h>
#include <signal.h>
#include <time.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/config.hpp"
#include "planepose/simcam.hpp"
#include "planepose/truth_t.hpp"

namespace planepose::app {

namespace {

void print_status(double t_s, const std::vector<SimCameraStats>& now,
                  const std::vector<SimCameraStats>& before, int64_t truth_now,
                  int64_t truth_before, double dt_s, int64_t publish_failures) {
  std::fprintf(stderr, "sim %6.1f s:", t_s);
  for (size_t c = 0; c < now.size(); ++c) {
    const SimCameraStats& a = now[c];
    const SimCameraStats& b = before[c];
    const int64_t frames = a.frames - b.frames;
    const double render_ms = frames > 0 ? static_cast<double>(a.render_ns - b.render_ns) / 1e6 /
                                              static_cast<double>(frames)
                                        : 0.0;
    std::fprintf(stderr, " %s %5.1f fps render %.2f ms (max %.2f)", a.id.c_str(),
                 static_cast<double>(frames) / dt_s, render_ms,
                 static_cast<double>(a.render_max_ns) / 1e6);
    if (a.paused) std::fprintf(stderr, " PAUSED");
    if (a.losing) std::fprintf(stderr, " LOSING");
    if (a.frozen > b.frozen) std::fprintf(stderr, " FROZEN");
    // Frames its thread sent a period or more late (the host stood still; they carry their own
    // instants all the same), and instants it never sent.
    if (a.late > b.late)
      std::fprintf(stderr, " LATE %lld (max %.1f ms)", static_cast<long long>(a.late - b.late),
                   static_cast<double>(a.late_max_ns) / 1e6);
    if (a.skipped > 0) std::fprintf(stderr, " skipped %lld", static_cast<long long>(a.skipped));
    if (a.pulses_dropped > b.pulses_dropped)
      std::fprintf(stderr, " pulses-dropped %lld",
                   static_cast<long long>(a.pulses_dropped - b.pulses_dropped));
    if (a.pulses_overrun > b.pulses_overrun)
      std::fprintf(stderr, " PULSES-OVERRUN %lld",
                   static_cast<long long>(a.pulses_overrun - b.pulses_overrun));
    if (a.software_ignored > b.software_ignored)
      std::fprintf(stderr, " TriggerSoftware-ignored %lld",
                   static_cast<long long>(a.software_ignored - b.software_ignored));
    if (a.bad_geometry > 0)
      std::fprintf(stderr, " wrong-size %lld", static_cast<long long>(a.bad_geometry));
    if (a.ptp_status != SimPtpStatus::kDisabled)
      std::fprintf(stderr, " PTP %s", to_string(a.ptp_status));
    std::fprintf(stderr, " |");
  }
  std::fprintf(stderr, " truth %.0f/s", static_cast<double>(truth_now - truth_before) / dt_s);
  if (publish_failures > 0)
    std::fprintf(stderr, " (%lld LCM publish failures)", static_cast<long long>(publish_failures));
  std::fprintf(stderr, "\n");
}

}  // namespace

int cmd_sim(int argc, char** argv) {
  // Signals are taken synchronously by this thread (sigtimedwait below): block them before any
  // thread exists so that every thread started later inherits the mask.
  const sigset_t stop_signals = block_stop_signals();

  ArgParser args(
      "sim",
      "planepose sim --config FILE [--trajectory NAME|CSV] [--duration S] [--seed S] "
      "[--truth-csv FILE] [--lost-packets PERMIL] [--pause CAMERA:START:LENGTH]... "
      "[--freeze CAMERA:START:LENGTH]... [--hold CAMERA:START:LENGTH]... "
      "[--lose CAMERA:START:LENGTH:PERMIL]... "
      "[--camera-clock CAMERA:SPEC]... [--ptp] [--trigger-jitter-us US] [--trigger-drift-ppm P] "
      "[--drop-trigger CAMERA:PERMIL]...",
      "Serves the rig's cameras as simulated GigE Vision cameras (one Aravis fake camera per\n"
      "camera, on its configured address, with its resolution, pixel format, rate and packet\n"
      "size) whose frames are rendered for the vehicle moving along the trajectory. The cameras\n"
      "free-run on a common grid (whole multiples of the period since the Unix epoch). Each\n"
      "stamps its frames with its own clock, as real cameras do: a tick counter from its\n"
      "power-up at its quartz's rate (default: 100-1000 s since power-up, 20-50 ppm fast or\n"
      "slow, 1 GHz; --camera-clock), whose latches it answers. With --ptp a PTP grandmaster\n"
      "is on the network: a camera whose PTP a client enables (PtpEnable, or GevIEEE1588 on\n"
      "every second camera) listens 1.5-2.5 s, then runs the master's TAI (UTC + 37 s) within\n"
      "1-5 us, and reports Slave once its servo has settled. Ground truth (truth_t, the\n"
      "pose at mid-exposure) goes out on the config's lcm.truth_channel for every instant.\n"
      "Prints one line on stdout once serving:\n"
      "  sim origin_ns=T0 period_ns=P exposure_ns=E seed=S trajectory=NAME\n"
      "(trajectory time 0 = T0; instant k triggers at T0 + k P), then a status line per second\n"
      "on stderr. Runs until --duration or SIGINT/SIGTERM. Faults, in seconds from T0: --pause\n"
      "unplugs a camera (no GVCP/GVSP, sockets closed; it comes back powered up afresh, so a\n"
      "client reconnects), --freeze repeats one image with fresh timestamps, --hold stops the\n"
      "camera's thread as a hypervisor stops a vCPU, --lose drops the camera's packets at\n"
      "PERMIL per thousand instead of the --lost-packets rate. A free-running camera that\n"
      "fell behind (--hold, or a host that did not run it) sends the frames it owes late, each\n"
      "for its own instant, and the status line says LATE.\n"
      "A rig whose cameras are on trigger lines (trigger: line0..line3) is wired to a pulse\n"
      "generator that fires them at rate_hz on its own clock (--trigger-drift-ppm, default\n"
      "1-10 ppm from --seed; --trigger-jitter-us); each camera exposes on the pulses of its\n"
      "line while set to it, and the truth follows the pulses. --drop-trigger keeps PERMIL per\n"
      "thousand of the pulses from one camera, as a loose connector does.\n"
      "Two cameras need two addresses: run inside a private network namespace (docs/network.md).");
  add_config_option(args, Need::kRequired);
  add_trajectory_option(args, "paper-5.2");
  args.option("duration", "S", "seconds to run from T0 (default: until SIGINT/SIGTERM)");
  args.option("seed", "S", "render seed (noise, distractors)", "1");
  args.option("truth-csv", "FILE", "also write the truth to FILE (truth.csv layout)");
  args.option("lost-packets", "PERMIL",
              "drop each GVSP packet with probability PERMIL/1000 (fractions allowed; the fake "
              "camera does not resend, so a lost packet loses its frame)",
              "0");
  args.repeatable("pause", "CAMERA:START:LENGTH",
                  "unplug camera CAMERA (id or index) from START for LENGTH seconds");
  args.repeatable("freeze", "CAMERA:START:LENGTH",
                  "camera CAMERA repeats one image from START for LENGTH seconds");
  args.repeatable("hold", "CAMERA:START:LENGTH",
                  "camera CAMERA's thread stands still from START for LENGTH seconds, then "
                  "sends the frames it owes");
  args.repeatable("lose", "CAMERA:START:LENGTH:PERMIL",
                  "a packet-loss burst: camera CAMERA drops each GVSP packet with probability "
                  "PERMIL/1000 from START for LENGTH seconds");
  args.repeatable("camera-clock", "CAMERA:SPEC",
                  "camera CAMERA's clock: `host` (host time in ns, as Aravis' fake camera), or "
                  "offset_s=S,drift_ppm=P,tick_hz=F,jitter_ns=J,ptp=0|1,ptp_error_ns=E,"
                  "ptp_listen_s=L,ptp_step_error_ns=S (any of them; the others 0 s, 0 ppm, "
                  "1 GHz, 0 ns, no PTP; with ptp=1: 0 ns, 2 s, 100000 ns)");
  args.flag("ptp",
            "a PTP grandmaster on the network: each camera not given by --camera-clock runs PTP "
            "once enabled (its own error, 1-5 us, from --seed)");
  args.option("trigger-jitter-us", "US",
              "1-sigma jitter of each trigger pulse, us (rigs on trigger lines)");
  args.option("trigger-drift-ppm", "P",
              "the pulse generator's clock error against the host's, ppm (default 1-10 ppm "
              "either way, from --seed)");
  args.repeatable("drop-trigger", "CAMERA:PERMIL",
                  "camera CAMERA misses PERMIL per thousand of the trigger pulses");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  const Config config = load_config(args.get("config"));

  SimOptions o;
  o.trajectory = trajectory_from_arg(args.get("trajectory"));
  const long long seed = args.get_int("seed");
  if (seed < 0)
    throw UsageError("sim: --seed expects a whole number >= 0, got " + args.get("seed"));
  o.seed = static_cast<uint64_t>(seed);
  if (args.has("duration")) {
    o.duration_s = args.get_double("duration");
    if (!(o.duration_s > 0.0))
      throw UsageError("sim: --duration expects a number of seconds > 0, got " +
                       args.get("duration"));
  }
  try {
    o.lost_packets_permil = parse_lost_packets(args.get("lost-packets"));
    for (const std::string& v : args.get_all("pause"))
      o.pauses.push_back(parse_fault_window("pause", v, config.rig));
    for (const std::string& v : args.get_all("freeze"))
      o.freezes.push_back(parse_fault_window("freeze", v, config.rig));
    for (const std::string& v : args.get_all("hold"))
      o.holds.push_back(parse_fault_window("hold", v, config.rig));
    for (const std::string& v : args.get_all("lose"))
      o.losses.push_back(parse_loss_window(v, config.rig));
    o.ptp = args.has("ptp");
    for (const std::string& v : args.get_all("camera-clock"))
      o.clocks.push_back(parse_camera_clock(v, config.rig));
    for (const std::string& v : args.get_all("drop-trigger"))
      o.drop_triggers.push_back(parse_drop_trigger(v, config.rig));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("sim: ") + e.what());
  }
  if (args.has("trigger-jitter-us") || args.has("trigger-drift-ppm")) {
    TriggerPulses p;
    p.drift_ppm = args.has("trigger-drift-ppm") ? args.get_double("trigger-drift-ppm")
                                                : default_trigger_drift_ppm(o.seed);
    if (args.has("trigger-jitter-us")) p.jitter_us = args.get_double("trigger-jitter-us");
    o.trigger = p;
  }
  if (const std::string e = o.check(config.rig); !e.empty())
    throw UsageError("sim: " + args.get("config") + ": " + e);
  const RenderOptions render = config.simulation.render_options();
  if (const std::string e = render.check(config.rig); !e.empty())
    throw UsageError("sim: " + args.get("config") + ": simulation." + e);

  std::ofstream csv;
  const std::string csv_path = args.get("truth-csv");
  if (!csv_path.empty()) {
    csv.open(csv_path, std::ios::out | std::ios::trunc);
    if (!csv)
      throw UsageError("sim: --truth-csv " + csv_path + ": cannot open for writing (" +
                       std::strerror(errno) + ")");
    csv << "seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz\n";
  }

  lcm::LCM lcm(config.lcm.url);
  if (!lcm.good())
    throw std::runtime_error("LCM: cannot open '" + config.lcm.url +
                             "' (udpm needs a multicast route, e.g. ip route add 224.0.0.0/4 dev "
                             "lo; see docs/network.md)");
  const std::string channel = config.lcm.truth_channel;
  std::atomic<int64_t> publish_failures{0};  // counted by the control thread
  auto sink = [&](const TruthSample& s) {
    const planepose::truth_t m =
        truth_message(s.seq, s.mid_exposure_ns, s.ground_from_body,
                      s.rates.angular_velocity_in_body, s.rates.velocity_in_ground);
    if (lcm.publish(channel, &m) != 0) publish_failures.fetch_add(1);
    if (csv.is_open()) {
      char line[512];
      std::snprintf(line, sizeof line, "%lld,%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                    static_cast<long long>(s.seq), static_cast<long long>(s.mid_exposure_ns),
                    m.position_mm[0], m.position_mm[1], m.position_mm[2], m.orientation[0],
                    m.orientation[1], m.orientation[2], m.orientation[3]);
      csv << line;
      if (!csv)
        throw std::runtime_error(csv_path + ": write failed (" + std::strerror(errno) + ")");
    }
  };

  Simulator sim(config.rig, render, o);
  sim.start(sink);
  const int64_t origin = sim.origin_ns();
  std::printf("sim origin_ns=%lld period_ns=%lld exposure_ns=%lld seed=%llu trajectory=%s\n",
              static_cast<long long>(origin), static_cast<long long>(sim.period_ns()),
              static_cast<long long>(sim.exposure_ns()), static_cast<unsigned long long>(o.seed),
              o.trajectory.name().c_str());
  std::fflush(stdout);
  for (const Camera& c : config.rig.cameras)
    std::fprintf(stderr, "planepose sim: %s (%s) at %s: %dx%d %s, %.9g Hz, packet size %d\n",
                 c.id.c_str(), c.serial.empty() ? c.id.c_str() : c.serial.c_str(),
                 c.address.c_str(), c.model.width, c.model.height, to_string(c.pixel_format),
                 c.rate_hz, c.packet_size);
  for (const SimCameraStats& st : sim.stats()) {
    if (st.clock.host)
      std::fprintf(stderr, "planepose sim: %s clock: host time (ns)\n", st.id.c_str());
    else
      std::fprintf(stderr,
                   "planepose sim: %s clock: %.3f s since power-up, %+.2f ppm, %llu Hz, "
                   "stamp jitter %.0f ns\n",
                   st.id.c_str(), st.clock.offset_s, st.clock.drift_ppm,
                   static_cast<unsigned long long>(st.clock.tick_hz), st.clock.jitter_ns);
    const char* names = st.legacy_ptp_names ? "GevIEEE1588*" : "Ptp*";
    if (st.clock.ptp)
      std::fprintf(stderr,
                   "planepose sim: %s PTP (%s): master TAI, error %+.0f ns, listening %.2f s, "
                   "step error %+.0f ns\n",
                   st.id.c_str(), names, st.clock.ptp_error_ns, st.clock.ptp_listen_s,
                   st.clock.ptp_step_error_ns);
    else
      std::fprintf(stderr, "planepose sim: %s PTP (%s): no master (listens once enabled)\n",
                   st.id.c_str(), names);
  }

  if (const TriggerPulses* p = sim.trigger_pulses())
    std::fprintf(stderr,
                 "planepose sim: trigger generator: %.9g Hz on its own clock (%+.2f ppm), jitter "
                 "%.3g us; cameras on lines:%s\n",
                 config.rig.cameras.front().rate_hz, p->drift_ppm, p->jitter_us,
                 [&] {
                   std::string s;
                   for (const Camera& c : config.rig.cameras)
                     s += " " + c.id + " " + to_string(c.trigger);
                   return s;
                 }()
                     .c_str());

  std::vector<SimCameraStats> last = sim.stats();
  int64_t last_truth = 0;
  int64_t last_status = origin;
  const int64_t end = o.duration_s > 0.0 ? origin + std::llround(o.duration_s * 1e9) : INT64_MAX;
  std::string stopped_by = "--duration";
  for (;;) {
    const int64_t now = realtime_ns();
    if (now >= end && sim.finished()) break;
    const int64_t next = std::min(last_status + 1'000'000'000, end);
    if (const char* sig = wait_for_stop_signal(stop_signals, next - now)) {
      stopped_by = sig;
      break;
    }
    const int64_t t = realtime_ns();
    if (t >= last_status + 1'000'000'000) {
      const std::vector<SimCameraStats> st = sim.stats();
      for (size_t c = 0; c < st.size(); ++c)
        if (st[c].priority >= 0 && st[c].priority != last[c].priority)
          std::fprintf(stderr, "planepose sim: %s's thread runs at %s%s\n", st[c].id.c_str(),
                       to_string(static_cast<ThreadPriority>(st[c].priority)),
                       st[c].priority == static_cast<int>(ThreadPriority::kNormal)
                           ? " (no CAP_SYS_NICE: frames may come late on a busy machine)"
                           : "");
      for (size_t c = 0; c < st.size(); ++c)
        if (st[c].unplugged_ns != last[c].unplugged_ns)
          std::fprintf(stderr, "planepose sim: %s unplugged at %+.3f s unplugged_ns=%lld\n",
                       st[c].id.c_str(), static_cast<double>(st[c].unplugged_ns - origin) / 1e9,
                       static_cast<long long>(st[c].unplugged_ns));
      const int64_t truth = sim.truth_count();
      const double dt = static_cast<double>(t - last_status) / 1e9;
      print_status(static_cast<double>(t - origin) / 1e9, st, last, truth, last_truth, dt,
                   publish_failures.load());
      last = st;
      last_truth = truth;
      last_status = t;
    }
  }
  sim.stop();

  const std::vector<SimCameraStats> st = sim.stats();
  std::fprintf(stderr, "planepose sim: stopped by %s after %.1f s; %lld truth instants;",
               stopped_by.c_str(), static_cast<double>(realtime_ns() - origin) / 1e9,
               static_cast<long long>(sim.truth_count()));
  for (const SimCameraStats& s : st)
    std::fprintf(stderr,
                 " %s %lld frames (%lld frozen, %lld restarts, %lld late by up to %.1f ms, %lld "
                 "skipped, %lld pulses, %lld pulses dropped)",
                 s.id.c_str(), static_cast<long long>(s.frames), static_cast<long long>(s.frozen),
                 static_cast<long long>(s.restarts), static_cast<long long>(s.late),
                 static_cast<double>(s.late_max_ns) / 1e6, static_cast<long long>(s.skipped),
                 static_cast<long long>(s.pulses), static_cast<long long>(s.pulses_dropped));
  std::fprintf(stderr, "\n");
  if (csv.is_open()) {
    csv.close();
    if (!csv) throw std::runtime_error(csv_path + ": write failed (" + std::strerror(errno) + ")");
  }
  if (const std::string e = sim.error(); !e.empty()) {
    std::fprintf(stderr, "planepose sim: %s\n", e.c_str());
    return kExitRuntime;
  }
  return kExitOk;
}

}  // namespace planepose::app
