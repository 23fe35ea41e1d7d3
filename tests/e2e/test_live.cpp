// End to end, as on a test stand: `planepose sim` serves the default rig's cameras over GigE
// Vision, `planepose run` measures and publishes over LCM multicast, `planepose listen --truth`
// (or this test's own LCM subscriber, where it needs the timing of single messages) checks
// the pose stream against the simulator's truth. Real processes, real sockets, inside a private
// network namespace (docs/network.md). Faults: a camera unplugged for 3 s, lost packets, SIGTERM,
// SIGHUP.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "planepose/health_t.hpp"
#include "planepose/pose_t.hpp"
#include "planepose/simcam.hpp"
#include "support/child_process.hpp"
#include "support/json.hpp"
#include "support/live_test.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

using testing::Child;
using testing::kSanitized;
using testing::sim_late_or_skipped;
using testing::sim_origin;
using testing::slurp;
using testing::spawn;
constexpr int kRateHz = testing::kLiveRateHz;

int64_t realtime_ns() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// This test's own subscriber: every pose and health message with its arrival time.
class Subscriber {
 public:
  struct Pose {
    int64_t utime, seq, arrived_ns;
    int status, reason;
    int time_source;
    float time_uncertainty_us;
  };
  struct Health {
    int64_t utime, arrived_ns;
    int state;
    std::vector<bool> connected;
    int64_t incomplete = 0, frames = 0, drops = 0, stage_drops = 0;
    std::vector<int64_t> missed_triggers;
    std::vector<int> clock_state;
    std::string message;
    bool final_report = false;
  };
  Subscriber() : lcm_("udpm://239.255.76.67:7667?ttl=0") {
    lcm_.subscribe("PLANEPOSE_POSE", &Subscriber::on_pose, this);
    lcm_.subscribe("PLANEPOSE_HEALTH", &Subscriber::on_health, this);
    thread_ = std::thread([this] {
      while (!stop_.load()) lcm_.handleTimeout(50);
    });
  }
  ~Subscriber() {
    stop_.store(true);
    thread_.join();
  }
  bool good() { return lcm_.good(); }
  std::vector<Pose> poses() {
    std::lock_guard<std::mutex> l(mu_);
    return poses_;
  }
  std::vector<Health> health() {
    std::lock_guard<std::mutex> l(mu_);
    return health_;
  }

 private:
  void on_pose(const lcm::ReceiveBuffer*, const std::string&, const pose_t* m) {
    std::lock_guard<std::mutex> l(mu_);
    poses_.push_back({m->utime, m->seq, realtime_ns(), m->status, m->reason, m->time_source,
                      m->time_uncertainty_us});
  }
  void on_health(const lcm::ReceiveBuffer*, const std::string&, const health_t* m) {
    Health h{m->utime,   realtime_ns(),       m->state, {}, 0, 0, 0, 0, {}, {},
             m->message, m->final_report != 0};
    for (int c = 0; c < m->num_cameras; ++c) {
      h.connected.push_back(m->connected[c]);
      h.incomplete += m->incomplete[c];
      h.drops += m->drops[c];
      h.frames += m->frames[c];
      h.missed_triggers.push_back(m->missed_triggers[c]);
      h.clock_state.push_back(m->clock_state[c]);
    }
    for (int s = 0; s < m->num_stages; ++s) h.stage_drops += m->stage_drops[s];
    std::lock_guard<std::mutex> l(mu_);
    health_.push_back(h);
  }
  lcm::LCM lcm_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::vector<Pose> poses_;
  std::vector<Health> health_;
};

// The whole chain's largest errors on the simulated rig (listen's errors.max): every angle
// within 0.05 deg, x and y within 1.5 mm, z (along the walls' normal) within 4 mm.
void expect_within_the_chains_bounds(const testing::Json& mx) {
  EXPECT_LE(mx.at("alpha_deg").get<double>(), 0.05);
  EXPECT_LE(mx.at("beta_deg").get<double>(), 0.05);
  EXPECT_LE(mx.at("gamma_deg").get<double>(), 0.05);
  EXPECT_LE(mx.at("x_mm").get<double>(), 1.5);
  EXPECT_LE(mx.at("y_mm").get<double>(), 1.5);
  EXPECT_LE(mx.at("z_mm").get<double>(), 4.0);
}

// `listen --truth --json` for `seconds` of measurement: from once the daemon has started every
// camera (and their first frames, ~0.1 s after AcquisitionStart, have come), not its start-up;
// then the daemon's end and the simulator's (SIGTERM), each expected to exit 0.
// The live rig's config with both cameras on trigger line0 (and `key`, e.g. "time_source: ptp",
// under each camera's trigger), written to scratch file `name`: its path, or empty when the rig
// has not two free-running cameras.
std::string line0_rig_config(const std::string& name, const std::string& key) {
  std::ifstream in(testing::live_rig_config("e2e"));
  std::ostringstream text;
  text << in.rdbuf();
  std::string yaml = text.str();
  const std::string free_run = "trigger: free-run";
  int lined = 0;
  for (size_t at = yaml.find(free_run); at != std::string::npos; at = yaml.find(free_run, at)) {
    const size_t line = yaml.rfind('\n', at) + 1;
    const std::string with =
        "trigger: line0" + (key.empty() ? "" : "\n" + yaml.substr(line, at - line) + key);
    yaml.replace(at, free_run.size(), with);
    at += with.size();
    ++lined;
  }
  if (lined != 2) return {};
  const std::string cfg = testing::scratch_path(name);
  std::ofstream(cfg) << yaml;
  return cfg;
}

Child listen_while_measuring(Child& sim, Child& run, const std::string& cfg, int seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (slurp(run.err).find("run: measuring") == std::string::npos &&
         std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  Child listen = spawn("listen", {"listen", "--config", cfg, "--truth", "--json", "--duration",
                                  std::to_string(seconds)});
  EXPECT_EQ(listen.wait_exit(30), 0) << slurp(listen.err);
  EXPECT_EQ(run.wait_exit(30), 0) << slurp(run.err);
  kill(sim.pid, SIGTERM);
  EXPECT_EQ(sim.wait_exit(30), 0) << slurp(sim.err);
  return listen;
}

TEST(Live, TenSecondsOfPaper52ThroughTheWholeChain) {
  REQUIRE_NETNS();
  const std::string cfg = testing::live_rig_config("e2e");
  // The simulator serves until the daemon has finished (SIGTERM below), however long the
  // daemon takes to open its cameras (seconds under a sanitizer).
  // Each camera keeps its own clock, as real ones do: counters hundreds of seconds apart, 50
  // ppm fast and slow, at 1 GHz and 125 MHz; the daemon maps both to host time by latching them.
  Child sim = spawn("sim", {"sim", "--config", cfg, "--trajectory", "paper-5.2", "--duration",
                            "120", "--camera-clock", "cam1:offset_s=900.25,drift_ppm=50",
                            "--camera-clock", "cam2:offset_s=100,drift_ppm=-50,tick_hz=125000000"});
  ASSERT_GT(sim_origin(sim, 10), 0) << slurp(sim.err);
  Child run = spawn("run", {"run", "--config", cfg, "--duration", "13"});
  Child listen = listen_while_measuring(sim, run, cfg, 10);
  const testing::Json j = testing::parse_json(slurp(listen.out));
  // The instants of the window the listener saw: what came, and what its seq says is missing.
  const double instants = j.at("poses").get<double>() + j.at("missing").get<double>();
  const double ok = j.at("ok").get<double>();
  const int64_t held = sim_late_or_skipped(slurp(sim.err));
  ASSERT_GE(held, 0) << "no closing line from sim:\n" << slurp(sim.err);
  std::printf("[e2e] simulated cameras' frames sent a period or more late, or never: %lld\n",
              static_cast<long long>(held));
  const testing::Json& mx = j.at("errors").at("max");
  std::printf(
      "[e2e] %d Hz, 10 s: poses %.0f, OK %.0f (%.2f%% of %.0f instants), degraded %.0f, invalid "
      "%.0f, gaps %.0f; latency (mid-exposure -> received) p50 %.3f p99 %.3f ms; max |error| "
      "alpha %.4f beta %.4f gamma %.4f deg, x %.3f y %.3f z %.3f mm; health messages %.0f; "
      "truth matched %.0f; time error (pose - truth utime) p50 %.0f p99 %.0f max %.0f us\n",
      kRateHz, j.at("poses").get<double>(), ok, 100.0 * ok / instants, instants,
      j.at("degraded").get<double>(), j.at("invalid").get<double>(), j.at("gaps").get<double>(),
      j.at("latency_ms").at("p50").get<double>(), j.at("latency_ms").at("p99").get<double>(),
      mx.at("alpha_deg").get<double>(), mx.at("beta_deg").get<double>(),
      mx.at("gamma_deg").get<double>(), mx.at("x_mm").get<double>(), mx.at("y_mm").get<double>(),
      mx.at("z_mm").get<double>(), j.at("health_messages").get<double>(),
      j.at("truth_matched").get<double>(), j.at("time_error_us").at("p50").get<double>(),
      j.at("time_error_us").at("p99").get<double>(), j.at("time_error_us").at("max").get<double>());
  if (!kSanitized) {
    // Every instant but 0.5% is OK, apart from those at which the machine held a simulated
    // camera (a real camera exposes whatever its host does; sim counts its late frames). A
    // machine that held them this often cannot judge the chain at all.
    EXPECT_GE(ok, 0.995 * instants - static_cast<double>(held));
    if (ok < 0.995 * instants) {
      EXPECT_LE(static_cast<double>(held), 0.02 * instants)
          << "the machine held the simulated cameras at too many instants to judge the chain";
    }
  }
  // The mapped clocks put each pose at its instant's mid-exposure.
  EXPECT_LE(j.at("time_error_us").at("p99").get<double>(), 100.0);
  EXPECT_GE(ok, 0.5 * instants);
  EXPECT_GE(instants, 0.8 * 10 * kRateHz);  // the listener saw most of its 10 s
  // Every pose pairs with the truth of its own instant (no pose from mismatched instants),
  // but for those of instants before the first truth the listener heard: their truth went out
  // at their trigger, before it subscribed (as many as the daemon's latency spans instants).
  const double before_truth = j.at("poses_before_truth").get<double>();
  EXPECT_GE(j.at("truth_matched").get<double>(), j.at("poses").get<double>() - before_truth);
  if (!kSanitized) {
    EXPECT_LE(before_truth, 1);
  }
  expect_within_the_chains_bounds(mx);
  EXPECT_GE(j.at("health_messages").get<double>(), 9);
  // The rates (issue 17) against the simulator's analytic ones, over the same OK poses: every
  // OK pose carries them (the filter started before the listener did), within the RMS and bias
  // bounds of the pipeline test (tests/pipeline/test_pipeline_ml.cpp). That test judges the
  // covariance's honesty (NEES within 20 % of 3); one live 10-s window of an adapting filter
  // scatters more (3.0 to 4.0 in six runs here), so this one only guards against a covariance
  // that is far off either way.
  const testing::Json& rates = j.at("rates");
  ASSERT_TRUE(rates.is_object()) << slurp(listen.out);
  std::printf(
      "[e2e] rates of %.0f poses: angular RMS %.4f %.4f %.4f deg/s, mean %+.4f %+.4f %+.4f "
      "deg/s, NEES %.2f; linear RMS %.3f %.3f %.3f mm/s, NEES %.2f; pose NEES %.2f\n",
      rates.at("samples").get<double>(), rates.at("angular_rms_deg_s")[0].get<double>(),
      rates.at("angular_rms_deg_s")[1].get<double>(),
      rates.at("angular_rms_deg_s")[2].get<double>(),
      rates.at("angular_bias_deg_s")[0].get<double>(),
      rates.at("angular_bias_deg_s")[1].get<double>(),
      rates.at("angular_bias_deg_s")[2].get<double>(), rates.at("angular_nees").get<double>(),
      rates.at("linear_rms_mm_s")[0].get<double>(), rates.at("linear_rms_mm_s")[1].get<double>(),
      rates.at("linear_rms_mm_s")[2].get<double>(), rates.at("linear_nees").get<double>(),
      j.at("pose_nees").get<double>());
  EXPECT_GE(rates.at("samples").get<double>(), 0.95 * j.at("error_samples").get<double>());
  for (int k = 0; k < 3; ++k) {
    EXPECT_LE(rates.at("angular_rms_deg_s")[static_cast<size_t>(k)].get<double>(), 0.1) << k;
    EXPECT_LE(std::abs(rates.at("angular_bias_deg_s")[static_cast<size_t>(k)].get<double>()), 0.02)
        << k;
  }
  EXPECT_GE(rates.at("angular_nees").get<double>(), 1.5);
  EXPECT_LE(rates.at("angular_nees").get<double>(), 4.5);
  EXPECT_NEAR(j.at("pose_nees").get<double>(), 6.0, 1.2);  // the poses' own covariance
  // A consumer's client::PoseBuffer 10 ms past each OK pose: as accurate as the poses (p99
  // within twice theirs), where holding the pose is not. The truth exists only at the
  // instants: at the sanitized builds' 20 Hz no instant lies 10 ms past a pose, and listen says
  // so with null rather than a number.
  const testing::Json& x = j.at("extrapolation");
  if (1000 % kRateHz != 0 || 10 % (1000 / kRateHz) != 0) {
    EXPECT_TRUE(x.is_null()) << slurp(listen.out);
  } else {
    ASSERT_TRUE(x.is_object()) << slurp(listen.out);
    const testing::Json& p99 = x.at("attitude_error_p99_deg");
    std::printf(
        "[e2e] 10 ms past each OK pose, attitude error p99: extrapolated %.5f deg, held %.5f "
        "deg, poses %.5f deg; %.0f of %.0f answers OK\n",
        p99.at("extrapolated").get<double>(), p99.at("held").get<double>(),
        p99.at("poses").get<double>(), x.at("ok_answers").get<double>(),
        x.at("samples").get<double>());
    EXPECT_LE(p99.at("extrapolated").get<double>(), 2.0 * p99.at("poses").get<double>());
    EXPECT_GT(p99.at("held").get<double>(), 2.0 * p99.at("poses").get<double>());
    EXPECT_GE(x.at("ok_answers").get<double>(), 0.95 * x.at("samples").get<double>());
  }
  // The daemon's own live latency (frame complete -> published), from its health log.
  const std::string log = slurp(run.err);
  EXPECT_NE(log.find("health OK"), std::string::npos) << log.substr(0, 2000);
  // Both clocks synchronised at start, with their offsets (host - camera) in the log.
  size_t synced = 0;
  for (size_t at = log.find("clock synchronised"); at != std::string::npos;
       at = log.find("clock synchronised", at + 1))
    ++synced;
  EXPECT_EQ(synced, 2u) << log.substr(0, 3000);
}

// The hall's mode of operation: both cameras on one trigger line, fired by the simulator's
// pulse generator on its own clock (a few ppm off the host's, with jitter), each camera on a
// clock of its own; one camera's connector loses a hundredth of the pulses (a twentieth at the
// sanitized builds' 20 Hz). Every pulse that reached both gives an OK pose at its mid-exposure;
// every pulse lost on cam2 gives a CAMERA_MISSING one (the pulses lost are a function of the seed,
// trigger_dropped), never a pose from frames of different pulses; the daemon's health counts cam2's
// missed triggers.
TEST(Live, HardwareTriggeredRigWithALooseConnectorOnOneCamera) {
  REQUIRE_NETNS();
  const std::string cfg = line0_rig_config("paper-rig-line0.yaml", "");
  ASSERT_FALSE(cfg.empty());
  // A hundredth of the pulses at 100 Hz; as many a second at the sanitized builds' lower rate,
  // so that the ~8 s between the first OK pose and the last hold several (at 20 Hz a 1 %
  // loss left none there in one run of five).
  constexpr double kDropPermil = 10.0 * 100 / kRateHz;
  constexpr uint64_t kSeed = 1;
  Subscriber sub;
  ASSERT_TRUE(sub.good());
  Child sim = spawn(
      "sim", {"sim", "--config", cfg, "--duration", "120", "--seed", "1", "--trigger-jitter-us",
              "10", "--drop-trigger", "cam2:" + std::to_string(static_cast<int>(kDropPermil))});
  const int64_t origin = sim_origin(sim, 10);
  ASSERT_GT(origin, 0) << slurp(sim.err);
  Child run = spawn("run", {"run", "--config", cfg, "--duration", "9"});
  Child listen = listen_while_measuring(sim, run, cfg, 5);
  const std::string sim_log = slurp(sim.err);
  EXPECT_NE(sim_log.find("trigger generator"), std::string::npos) << sim_log;
  // How the daemon mapped the cameras' clocks (offset, drift, uncertainty, fastest latch).
  {
    std::istringstream lines(slurp(run.err));
    for (std::string line; std::getline(lines, line);)
      if (line.find(": clock ") != std::string::npos) std::printf("[e2e line0] %s\n", line.c_str());
  }

  // Each pose against its pulse: k from its utime (mid-exposure; the generator's few ppm over
  // seconds are far below half a period).
  const int64_t period = 1'000'000'000 / kRateHz, exposure = 5'000'000;
  const std::vector<Subscriber::Pose> poses = sub.poses();
  size_t first_ok = poses.size(), last_ok = 0;
  for (size_t i = 0; i < poses.size(); ++i)
    if (poses[i].status == pose_t::OK) {
      first_ok = std::min(first_ok, i);
      last_ok = i;
    }
  ASSERT_LT(first_ok, poses.size());
  int dropped = 0, ok = 0, other = 0, inconsistent = 0;
  for (size_t i = first_ok; i <= last_ok; ++i) {
    const Subscriber::Pose& p = poses[i];
    const int64_t rel = p.utime * 1000 - exposure / 2 - origin;
    const int64_t k = (rel + period / 2) / period;
    if (trigger_dropped(kSeed, 1, k, kDropPermil)) {
      ++dropped;
      EXPECT_EQ(p.status, pose_t::INVALID) << "pulse " << k << " never reached cam2";
      EXPECT_EQ(p.reason, pose_t::CAMERA_MISSING) << "pulse " << k;
    } else if (p.status == pose_t::OK) {
      ++ok;
    } else if (p.status == pose_t::DEGRADED && p.reason == pose_t::INCONSISTENT) {
      ++inconsistent;
    } else {
      ++other;
      std::printf("[e2e line0] pulse %lld: status %d reason %d, time +-%.1f us\n",
                  static_cast<long long>(k), p.status, p.reason, p.time_uncertainty_us);
    }
  }
  const auto health = sub.health();
  ASSERT_FALSE(health.empty());
  const Subscriber::Health& last = health.back();
  ASSERT_EQ(last.missed_triggers.size(), 2u);
  const int64_t held = sim_late_or_skipped(sim_log);
  std::printf(
      "[e2e line0] %zu poses from the first OK to the last: %d OK, %d on pulses cam2 missed "
      "(all CAMERA_MISSING), %d DEGRADED INCONSISTENT, %d other; health: cam1 %lld, cam2 %lld "
      "missed triggers, %lld drops in all, %lld by the stages; frames held by the machine %lld\n",
      last_ok - first_ok + 1, ok, dropped, inconsistent, other,
      static_cast<long long>(last.missed_triggers[0]),
      static_cast<long long>(last.missed_triggers[1]), static_cast<long long>(last.drops),
      static_cast<long long>(last.stage_drops), static_cast<long long>(held));
  EXPECT_GT(dropped, 0);
  // Counted in health as cam2's missed triggers: those between its frames, and any lost while
  // the daemon started (before the first pose); none of cam1's.
  EXPECT_GE(last.missed_triggers[1], dropped);
  EXPECT_EQ(last.missed_triggers[0], 0);
  // Every other instant OK, bar frames the machine held (as in the free-run test) and frames
  // the daemon counted as lost (a stream's failed frame, a stage that fell behind).
  const int64_t lost = last.drops - last.missed_triggers[0] - last.missed_triggers[1];
  EXPECT_LE(other, held + lost + last.stage_drops)
      << "instants neither OK nor explained by a missed pulse or a counted loss";
  // The ML consistency test's own false alarms (the spots of a right pose fail it now and
  // then), as the free-run test allows non-OK instants: 0.5 %, and one in a window shorter
  // than 200 poses (a sanitized build's 20 Hz: one of 177 in a TSan run here).
  EXPECT_LE(inconsistent, std::max(1.0, 0.005 * static_cast<double>(last_ok - first_ok + 1)))
      << "DEGRADED INCONSISTENT poses";
  const testing::Json j = testing::parse_json(slurp(listen.out));
  const testing::Json& mx = j.at("errors").at("max");
  std::printf(
      "[e2e line0] listen: poses %.0f, OK %.0f, invalid %.0f; time error p50 %.0f p99 %.0f max "
      "%.0f us; max |error| alpha %.4f beta %.4f gamma %.4f deg, x %.3f y %.3f z %.3f mm\n",
      j.at("poses").get<double>(), j.at("ok").get<double>(), j.at("invalid").get<double>(),
      j.at("time_error_us").at("p50").get<double>(), j.at("time_error_us").at("p99").get<double>(),
      j.at("time_error_us").at("max").get<double>(), mx.at("alpha_deg").get<double>(),
      mx.at("beta_deg").get<double>(), mx.at("gamma_deg").get<double>(),
      mx.at("x_mm").get<double>(), mx.at("y_mm").get<double>(), mx.at("z_mm").get<double>());
  // The pulses' own instants, mapped from each camera's clock (the truth is the pulse's), to
  // the 100 us where the simulated cameras answer as cameras do; a sanitized simulator
  // answers latches several times slower, and so less symmetrically (p99 83-95 us in three
  // TSan runs here), which the poses' stated uncertainty must still cover (below).
  if (!kSanitized) {
    EXPECT_LE(j.at("time_error_us").at("p99").get<double>(), 100.0);
  }
  // ... each pose stating how well: latched clocks, an uncertainty that covers the error.
  const testing::Json& stated = j.at("time_error_us").at("stated_sigma");
  ASSERT_FALSE(stated.is_null()) << "no pose stated its time's uncertainty";
  std::printf("[e2e line0] the poses state +-%.1f us (median), %.2f %% within 3 sigma\n",
              stated.at("p50").get<double>(), 100.0 * stated.at("within_3_sigma").get<double>());
  EXPECT_GE(stated.at("within_3_sigma").get<double>(), 0.99);
  for (size_t i = first_ok; i <= last_ok; ++i) {
    EXPECT_EQ(poses[i].time_source, pose_t::TIME_LATCH) << i;
    EXPECT_GT(poses[i].time_uncertainty_us, 0.0f) << i;
  }
  for (const int state : last.clock_state) EXPECT_EQ(state, health_t::CLOCK_SYNCED);
  // No pose from frames of different pulses: the errors within the free-run run's bounds.
  expect_within_the_chains_bounds(mx);
}

// The rig on a trigger line with both cameras on PTP (IEEE 1588) under a TAI grandmaster, as
// a hall with linuxptp runs it: the daemon enables PTP on each camera (SFNC's PtpEnable on cam1,
// the older GevIEEE1588 on cam2), waits until each is a Slave within 1 us of its master, and
// takes the frames' PTP times less TAI - UTC. The cameras' own errors (1-5 us, which no offset
// from master shows) are all that is left of the time error.
TEST(Live, PtpCamerasOnATriggerLineAreTimedToTheirMastersTai) {
  REQUIRE_NETNS();
  const std::string cfg = line0_rig_config("paper-rig-ptp.yaml", "time_source: ptp");
  ASSERT_FALSE(cfg.empty());
  Subscriber sub;
  ASSERT_TRUE(sub.good());
  Child sim = spawn("sim", {"sim", "--config", cfg, "--duration", "120", "--seed", "1", "--ptp",
                            "--trigger-jitter-us", "10"});
  const int64_t origin = sim_origin(sim, 10);
  ASSERT_GT(origin, 0) << slurp(sim.err);
  const int64_t run_started = realtime_ns();
  Child run = spawn("run", {"run", "--config", cfg, "--duration", "13"});
  Child listen = listen_while_measuring(sim, run, cfg, 5);
  const std::string run_log = slurp(run.err), sim_log = slurp(sim.err);
  {
    std::istringstream lines(run_log);
    for (std::string l; std::getline(lines, l);)
      if (l.find("PTP") != std::string::npos) std::printf("[e2e ptp] %s\n", l.c_str());
  }
  // Both naming schemes, each found and enabled.
  EXPECT_NE(run_log.find("127.0.0.1): PTP enabled (PtpEnable"), std::string::npos) << run_log;
  EXPECT_NE(run_log.find("127.0.0.2): PTP enabled (GevIEEE1588"), std::string::npos) << run_log;
  EXPECT_NE(sim_log.find("cam1 PTP (Ptp*): master TAI"), std::string::npos) << sim_log;

  const std::vector<Subscriber::Pose> poses = sub.poses();
  size_t first_ok = poses.size(), last_ok = 0;
  for (size_t i = 0; i < poses.size(); ++i)
    if (poses[i].status == pose_t::OK) {
      first_ok = std::min(first_ok, i);
      last_ok = i;
    }
  ASSERT_LT(first_ok, poses.size());
  // From the daemon's start to its first pose: the cameras' PTP settles in 2.5-4.5 s.
  const double ready_s = static_cast<double>(poses[first_ok].arrived_ns - run_started) * 1e-9;
  int ok = 0, inconsistent = 0, other = 0;
  for (size_t i = first_ok; i <= last_ok; ++i) {
    const Subscriber::Pose& p = poses[i];
    if (p.status == pose_t::OK) {
      ++ok;
      EXPECT_EQ(p.time_source, pose_t::TIME_PTP) << i;
      EXPECT_GT(p.time_uncertainty_us, 0.0f) << i;
    } else if (p.status == pose_t::DEGRADED && p.reason == pose_t::INCONSISTENT) {
      ++inconsistent;
    } else {
      ++other;
      std::printf("[e2e ptp] pose %zu: status %d reason %d, time +-%.1f us\n", i, p.status,
                  p.reason, p.time_uncertainty_us);
    }
  }
  const auto health = sub.health();
  ASSERT_FALSE(health.empty());
  const Subscriber::Health& last = health.back();
  const int64_t held = sim_late_or_skipped(sim_log);
  const testing::Json j = testing::parse_json(slurp(listen.out));
  const testing::Json& stated = j.at("time_error_us").at("stated_sigma");
  ASSERT_FALSE(stated.is_null());
  std::printf(
      "[e2e ptp] first OK pose %.2f s after the daemon's start; %zu poses from it to the last "
      "OK: %d OK, %d DEGRADED INCONSISTENT, %d other; time error p50 %.1f p99 %.1f max %.1f us, "
      "stated +-%.1f us (median), %.2f %% within 3 sigma\n",
      ready_s, last_ok - first_ok + 1, ok, inconsistent, other,
      j.at("time_error_us").at("p50").get<double>(), j.at("time_error_us").at("p99").get<double>(),
      j.at("time_error_us").at("max").get<double>(), stated.at("p50").get<double>(),
      100.0 * stated.at("within_3_sigma").get<double>());
  EXPECT_LE(ready_s, 10.0);
  // The stamps are the cameras' own (exact at the pulse), so no build's speed enters the error.
  EXPECT_LE(j.at("time_error_us").at("p99").get<double>(), 20.0);
  EXPECT_GE(stated.at("within_3_sigma").get<double>(), 0.99);
  const int64_t lost = last.drops;
  EXPECT_LE(other, held + lost + last.stage_drops)
      << "instants neither OK nor explained by a counted loss";
  EXPECT_LE(inconsistent, std::max(1.0, 0.005 * static_cast<double>(last_ok - first_ok + 1)));
  for (const int state : last.clock_state) EXPECT_EQ(state, health_t::CLOCK_SYNCED);
  expect_within_the_chains_bounds(j.at("errors").at("max"));
}

TEST(Live, UnpluggedCameraIsReportedAtOnceAndComesBack) {
  REQUIRE_NETNS();
  const std::string cfg = testing::live_rig_config("e2e");
  Subscriber sub;
  ASSERT_TRUE(sub.good());
  // The pause comes ~2.5 s after the daemon has started measuring: a loss in steady operation,
  // not in the daemon's first second (its first frames, buffers and detections).
  Child sim = spawn("sim", {"sim", "--config", cfg, "--duration", "12", "--pause", "cam2:5:3"});
  const int64_t t0 = sim_origin(sim, 10);
  ASSERT_GT(t0, 0) << slurp(sim.err);
  Child run = spawn("run", {"run", "--config", cfg, "--duration", "11"});
  EXPECT_EQ(run.wait_exit(30), 0) << slurp(run.err);
  EXPECT_EQ(sim.wait_exit(30), 0);
  const int64_t loss_ns = t0 + 5'000'000'000LL, back_ns = t0 + 8'000'000'000LL;
  // DEGRADED health naming camera 2 disconnected, after the loss.
  int64_t degraded_ns = -1;
  for (const Subscriber::Health& h : sub.health())
    if (h.state == health_t::DEGRADED && h.connected.size() == 2 && !h.connected[1] &&
        h.utime * 1000 > loss_ns) {
      degraded_ns = h.utime * 1000;
      break;
    }
  ASSERT_GT(degraded_ns, 0);
  // The loss: when the simulator had closed the camera, its thread ended (the thread finishes
  // the frame it is on when the pause comes, so the last packets can go out a little after
  // the pause's start). The first OK pose after the camera's return.
  const std::string sim_log = slurp(sim.err);
  const size_t at = sim_log.find("cam2 unplugged at ");
  ASSERT_NE(at, std::string::npos) << sim_log;
  const int64_t unplugged_ns = std::atoll(sim_log.c_str() + sim_log.find("unplugged_ns=", at) +
                                          std::strlen("unplugged_ns="));
  ASSERT_GE(unplugged_ns, loss_ns);
  ASSERT_GT(degraded_ns, unplugged_ns - 1'000'000) << "DEGRADED before the camera went";
  int64_t resumed_ns = -1;
  int ok_before = 0;
  for (const Subscriber::Pose& p : sub.poses()) {
    if (p.status == pose_t::OK && p.utime * 1000 < loss_ns) ++ok_before;
    if (p.status == pose_t::OK && p.utime * 1000 > back_ns && resumed_ns < 0)
      resumed_ns = p.utime * 1000;
  }
  std::printf(
      "[e2e pause] DEGRADED health %.1f ms after the camera was gone (%.1f ms after the pause "
      "began); first OK pose %.3f s after the camera's return; %d OK poses before the pause\n",
      (degraded_ns - unplugged_ns) * 1e-6, (degraded_ns - loss_ns) * 1e-6,
      (resumed_ns - back_ns) * 1e-9, ok_before);
  // Lost after 3 frame periods of silence, published at once: the 50 ms at 100 Hz. A
  // frame already started when the camera went away counts as a sign of life for up to one more
  // period, which sanitized builds (20 Hz, slow receive threads) can reach.
  const int64_t period = 1'000'000'000LL / kRateHz;
  EXPECT_LT(degraded_ns - unplugged_ns, kSanitized ? 4 * period + 50'000'000 : 50'000'000)
      << slurp(run.err);
  ASSERT_GT(resumed_ns, 0) << slurp(run.err);
  EXPECT_LT(resumed_ns - back_ns, 2'000'000'000);
  EXPECT_NE(slurp(run.err).find("reconnect"), std::string::npos);
}

TEST(Live, LostPacketsAreCountedAndNeverMakeAPose) {
  REQUIRE_NETNS();
  const std::string cfg = testing::live_rig_config("e2e");
  Subscriber sub;
  ASSERT_TRUE(sub.good());
  // 0.2 permil of the ~164 packets (8000 bytes) of a frame: about 3% of the frames lose one.
  Child sim = spawn("sim", {"sim", "--config", cfg, "--duration", "7", "--lost-packets", "0.2"});
  ASSERT_GT(sim_origin(sim, 10), 0) << slurp(sim.err);
  Child run = spawn("run", {"run", "--config", cfg, "--duration", "6"});
  EXPECT_EQ(run.wait_exit(30), 0) << slurp(run.err);
  EXPECT_EQ(sim.wait_exit(30), 0);
  const auto health = sub.health();
  ASSERT_FALSE(health.empty());
  const Subscriber::Health& last = health.back();
  // From the first pose both cameras made: the daemon starts its cameras one after the
  // other, so the first instants can lack the second camera without any frame lost.
  int missing_camera = 0, ok = 0;
  for (const Subscriber::Pose& p : sub.poses()) {
    ok += p.status == pose_t::OK;
    missing_camera += ok > 0 && p.reason == pose_t::CAMERA_MISSING;
  }
  std::printf(
      "[e2e lost packets] frames %lld complete, %lld dropped by the cameras' streams (%lld "
      "incomplete), %lld by the stages; poses without a camera %d, OK %d\n",
      static_cast<long long>(last.frames), static_cast<long long>(last.drops),
      static_cast<long long>(last.incomplete), static_cast<long long>(last.stage_drops),
      missing_camera, ok);
  EXPECT_GT(last.drops, 0);
  // A frame with a lost packet never reaches the pipeline: its instant is solved without it,
  // and every such instant is accounted for by a counted drop (of the stream, or of a frame
  // that came after its instant was solved).
  EXPECT_GE(missing_camera, 1);
  // (+2: at the stop, each camera's last instant may go without the other's frame.)
  EXPECT_LE(missing_camera, last.drops + last.stage_drops + 2) << "run:\n"
                                                               << slurp(run.err) << "sim:\n"
                                                               << slurp(sim.err);
}

TEST(Live, SigtermDrainsAndPublishesAFinalHealth) {
  REQUIRE_NETNS();
  const std::string cfg = testing::live_rig_config("e2e");
  Subscriber sub;
  ASSERT_TRUE(sub.good());
  Child sim = spawn("sim", {"sim", "--config", cfg, "--duration", "8"});
  ASSERT_GT(sim_origin(sim, 10), 0) << slurp(sim.err);
  Child run = spawn("run", {"run", "--config", cfg});
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const size_t health_before = sub.health().size();
  kill(run.pid, SIGTERM);
  EXPECT_EQ(run.wait_exit(20), 0) << slurp(run.err);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(sim.pid, SIGTERM);
  sim.wait_exit(20);
  const auto health = sub.health();
  ASSERT_GT(health.size(), health_before);
  EXPECT_TRUE(health.back().final_report) << health.back().message;
  // The cameras streamed until the stop: the final report calls none of them lost.
  EXPECT_EQ(health.back().message.find("lost"), std::string::npos) << health.back().message;
  EXPECT_EQ(health.back().connected, std::vector<bool>(2, true)) << health.back().message;
  EXPECT_NE(slurp(run.err).find("final health published"), std::string::npos);
}

TEST(Live, SighupIsLoggedAndTheDaemonMeasuresOn) {
  REQUIRE_NETNS();
  const std::string cfg = testing::live_rig_config("e2e");
  Subscriber sub;
  ASSERT_TRUE(sub.good());
  Child sim = spawn("sim", {"sim", "--config", cfg, "--duration", "12"});
  ASSERT_GT(sim_origin(sim, 10), 0) << slurp(sim.err);
  Child run = spawn("run", {"run", "--config", cfg});
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (slurp(run.err).find("run: measuring") == std::string::npos &&
         std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::seconds(1));
  // Twice: a handled signal stays handled.
  for (int i = 0; i < 2; ++i) {
    kill(run.pid, SIGHUP);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  const int64_t hup_ns = realtime_ns();
  std::this_thread::sleep_for(std::chrono::seconds(2));
  ASSERT_FALSE(run.exited()) << "SIGHUP ended the daemon (status " << run.status << ")\n"
                             << slurp(run.err);
  kill(run.pid, SIGTERM);
  EXPECT_EQ(run.wait_exit(20), 0) << slurp(run.err);
  kill(sim.pid, SIGTERM);
  sim.wait_exit(20);
  // Poses kept coming after the hangups, at about the rate (2 s: 2 * kRateHz instants).
  int64_t after = 0;
  for (const Subscriber::Pose& p : sub.poses()) after += p.arrived_ns > hup_ns;
  EXPECT_GE(after, kRateHz) << slurp(run.err);
  const std::string log = slurp(run.err);
  size_t hups = 0;
  for (size_t at = log.find("SIGHUP received"); at != std::string::npos;
       at = log.find("SIGHUP received", at + 1))
    ++hups;
  EXPECT_EQ(hups, 2u) << log.substr(0, 4000);
  EXPECT_NE(log.find("nothing is reloaded"), std::string::npos);
  const auto health = sub.health();
  ASSERT_FALSE(health.empty());
  EXPECT_TRUE(health.back().final_report) << health.back().message;
}

}  // namespace
}  // namespace planepose

int main(int argc, char** argv) {
  return planepose::testing::run_tests_in_private_netns(argc, argv);
}
