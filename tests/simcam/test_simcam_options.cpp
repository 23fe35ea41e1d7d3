// The fault flags and the checks of `planepose sim` (pure code: no cameras, no namespace).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "planepose/config.hpp"
#include "planepose/simcam.hpp"

namespace planepose {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

const Rig& paper_rig() {
  static const Config config =
      load_config(std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-rig.yaml");
  return config.rig;
}

std::string error_of(const std::string& flag, const std::string& value) {
  try {
    parse_fault_window(flag, value, paper_rig());
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(FaultWindow, ParsesCameraByIdOrIndexAndSeconds) {
  const FaultWindow a = parse_fault_window("pause", "cam2:1.5:0.25", paper_rig());
  EXPECT_EQ(a.camera, 1);
  EXPECT_DOUBLE_EQ(a.start_s, 1.5);
  EXPECT_DOUBLE_EQ(a.length_s, 0.25);
  const FaultWindow b = parse_fault_window("freeze", "0:0:3", paper_rig());
  EXPECT_EQ(b.camera, 0);
  EXPECT_DOUBLE_EQ(b.start_s, 0.0);
  EXPECT_DOUBLE_EQ(b.length_s, 3.0);
  EXPECT_EQ(parse_fault_window("pause", "cam1:2e0:1e-1", paper_rig()).camera, 0);
}

TEST(FaultWindow, ACameraIdMayContainColons) {
  Rig rig = paper_rig();
  rig.cameras[1].id = "left:upper";
  EXPECT_EQ(parse_fault_window("pause", "left:upper:1:2", rig).camera, 1);
}

TEST(FaultWindow, RejectsMalformedValuesNamingTheFlag) {
  for (const char* bad : {"", "cam1", "cam1:1", ":1:2", "cam1:1:", "cam1::2"})
    EXPECT_THAT(error_of("pause", bad), StartsWith("--pause")) << "'" << bad << "'";
  EXPECT_THAT(error_of("pause", "cam1:1"), HasSubstr("CAMERA:START:LENGTH"));
  EXPECT_THAT(error_of("freeze", "cam9:1:2"), StartsWith("--freeze cam9:1:2: no camera 'cam9'"));
  EXPECT_THAT(error_of("freeze", "cam9:1:2"), HasSubstr("cam1, cam2"));
  EXPECT_THAT(error_of("freeze", "2:1:2"), HasSubstr("no camera '2'"));
  EXPECT_THAT(error_of("pause", "cam1:-1:2"), HasSubstr("START must be a number of seconds >= 0"));
  EXPECT_THAT(error_of("pause", "cam1:x:2"), HasSubstr("START"));
  EXPECT_THAT(error_of("pause", "cam1:1:0"), HasSubstr("LENGTH must be a number of seconds > 0"));
  EXPECT_THAT(error_of("pause", "cam1:1:-2"), HasSubstr("LENGTH"));
  EXPECT_THAT(error_of("pause", "cam1:1:inf"), HasSubstr("LENGTH"));
  EXPECT_THAT(error_of("pause", "cam1:nan:1"), HasSubstr("START"));
}

TEST(LostPackets, AcceptsFractionalPermilInRange) {
  EXPECT_DOUBLE_EQ(parse_lost_packets("0"), 0.0);
  EXPECT_DOUBLE_EQ(parse_lost_packets("0.25"), 0.25);
  EXPECT_DOUBLE_EQ(parse_lost_packets("1000"), 1000.0);
  for (const char* bad : {"", "-0.1", "1000.5", "abc", "1%", "nan"}) {
    try {
      parse_lost_packets(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), StartsWith("--lost-packets"));
    }
  }
}

std::string loss_error_of(const std::string& value) {
  try {
    parse_loss_window(value, paper_rig());
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(LossWindow, ParsesAWindowThenItsRate) {
  const LossWindow a = parse_loss_window("cam2:1.5:0.25:20", paper_rig());
  EXPECT_EQ(a.window.camera, 1);
  EXPECT_DOUBLE_EQ(a.window.start_s, 1.5);
  EXPECT_DOUBLE_EQ(a.window.length_s, 0.25);
  EXPECT_DOUBLE_EQ(a.permil, 20.0);
  const LossWindow b = parse_loss_window("0:0:3:0.5", paper_rig());
  EXPECT_EQ(b.window.camera, 0);
  EXPECT_DOUBLE_EQ(b.permil, 0.5);
  EXPECT_DOUBLE_EQ(parse_loss_window("cam1:1:1:1000", paper_rig()).permil, 1000.0);
  Rig rig = paper_rig();
  rig.cameras[1].id = "left:upper";
  EXPECT_EQ(parse_loss_window("left:upper:1:2:3", rig).window.camera, 1);
}

TEST(LossWindow, RejectsMalformedValuesNamingTheFlagAndTheWholeValue) {
  for (const char* bad : {"", "cam1", "cam1:1", "cam1:1:2", ":1:2:3", "cam1:1:2:", "cam1::2:3"})
    EXPECT_THAT(loss_error_of(bad), StartsWith(std::string("--lose ") + bad + ": "))
        << "'" << bad << "'";
  EXPECT_THAT(loss_error_of("cam1:1:2"), HasSubstr("expected CAMERA:START:LENGTH:PERMIL"));
  EXPECT_THAT(loss_error_of("cam9:1:2:3"), StartsWith("--lose cam9:1:2:3: no camera 'cam9'"));
  EXPECT_THAT(loss_error_of("cam1:-1:2:3"), HasSubstr("START must be a number of seconds >= 0"));
  EXPECT_THAT(loss_error_of("cam1:1:0:3"), HasSubstr("LENGTH must be a number of seconds > 0"));
  for (const char* bad : {"cam1:1:2:-1", "cam1:1:2:1000.5", "cam1:1:2:many", "cam1:1:2:nan"})
    EXPECT_THAT(loss_error_of(bad), HasSubstr("PERMIL must be packets lost per thousand")) << bad;
}

TEST(CameraClock, ParsesHostOrFieldsAndCountsTicksFromItsOffsetAtItsRate) {
  const auto [cam, host] = parse_camera_clock("cam2:host", paper_rig());
  EXPECT_EQ(cam, 1);
  EXPECT_TRUE(host.host);
  EXPECT_EQ(host.ticks_at(1'234'567'890'123, 5), 1'234'567'890'123u);
  const auto [index, c] =
      parse_camera_clock("0:offset_s=300.5,drift_ppm=-40,tick_hz=125000000", paper_rig());
  EXPECT_EQ(index, 0);
  EXPECT_FALSE(c.host);
  EXPECT_DOUBLE_EQ(c.offset_s, 300.5);
  EXPECT_DOUBLE_EQ(c.drift_ppm, -40);
  EXPECT_EQ(c.tick_hz, 125'000'000u);
  EXPECT_EQ(c.jitter_ns, 0);
  // 300.5 s at the start; 10 s later 10 s x (1 - 40e-6) more, in 8 ns ticks.
  const int64_t start = 1'760'000'000'000'000'000;
  EXPECT_EQ(c.ticks_at(start, start), 37'562'500'000u);
  EXPECT_NEAR(static_cast<double>(c.ticks_at(start + 10'000'000'000, start)),
              (300.5 + 10.0 * (1 - 40e-6)) * 125e6, 1.0);
  // What is not given: offset 0, 0 ppm, 1 GHz.
  const CameraClock j = parse_camera_clock("cam1:jitter_ns=50", paper_rig()).second;
  EXPECT_EQ(j.offset_s, 0);
  EXPECT_EQ(j.tick_hz, 1'000'000'000u);
  EXPECT_EQ(j.jitter_ns, 50);
}

TEST(CameraClock, DefaultsAreOfTheirOwnPerCameraAndSeed) {
  const CameraClock a = default_camera_clock(1, 0), b = default_camera_clock(1, 1);
  for (const CameraClock& c : {a, b}) {
    EXPECT_FALSE(c.host);
    EXPECT_GE(c.offset_s, 100);
    EXPECT_LE(c.offset_s, 1000);
    EXPECT_GE(std::abs(c.drift_ppm), 20);
    EXPECT_LE(std::abs(c.drift_ppm), 50);
    EXPECT_EQ(c.tick_hz, 1'000'000'000u);
  }
  EXPECT_NE(a.offset_s, b.offset_s);
  EXPECT_EQ(default_camera_clock(1, 0).offset_s, a.offset_s);
  EXPECT_NE(default_camera_clock(2, 0).offset_s, a.offset_s);
}

TEST(CameraClock, RejectsMalformedValuesNamingTheFlag) {
  auto error = [](const std::string& v) -> std::string {
    try {
      parse_camera_clock(v, paper_rig());
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(accepted)";
  };
  EXPECT_THAT(error("cam1"), HasSubstr("expected CAMERA:host or CAMERA:offset_s="));
  EXPECT_THAT(error("cam9:host"), StartsWith("--camera-clock cam9:host: no camera 'cam9'"));
  EXPECT_THAT(error("cam1:drift=3"), HasSubstr("'drift=3': expected offset_s in"));
  EXPECT_THAT(error("cam1:drift_ppm"), HasSubstr("expected KEY=NUMBER"));
  for (const char* bad : {"cam1:offset_s=-1", "cam1:drift_ppm=2000", "cam1:tick_hz=1.5",
                          "cam1:tick_hz=10", "cam1:jitter_ns=nan", "cam1:offset_s=1,"})
    EXPECT_THAT(error(bad), StartsWith(std::string("--camera-clock ") + bad + ": ")) << bad;
}

// PTP: Listening for ptp_listen_s from the enable, then the master's TAI but for the servo's
// error (Uncalibrated), which decays with kSimPtpServoTauS; Slave once under kSimPtpSlaveNs.
// The counter of its own before, and without a master forever.
TEST(CameraClock, PtpListensThenStepsToTheMastersTaiAndSettlesToSlave) {
  const auto [cam, c] = parse_camera_clock(
      "cam2:offset_s=500,drift_ppm=30,ptp=1,ptp_error_ns=-2500,ptp_listen_s=2,"
      "ptp_step_error_ns=80000",
      paper_rig());
  EXPECT_EQ(cam, 1);
  ASSERT_TRUE(c.ptp);
  const int64_t start = 1'760'000'000'000'000'000, enabled = start + 3'000'000'000;
  double servo = 0;
  EXPECT_EQ(c.ptp_status(start + 5'000'000'000, 0, &servo), SimPtpStatus::kDisabled);
  // Disabled or listening: its own counter, as without PTP.
  CameraClock own = c;
  own.ptp = false;
  for (const int64_t t : {start + 1'000'000'000, enabled + 1'999'000'000}) {
    EXPECT_EQ(c.ticks_at(t, start, 0), own.ticks_at(t, start)) << t;
    EXPECT_EQ(c.ticks_at(t, start, enabled), own.ticks_at(t, start)) << t;
  }
  EXPECT_EQ(c.ptp_status(enabled + 1'999'000'000, enabled, &servo), SimPtpStatus::kListening);
  EXPECT_EQ(servo, 0.0);
  // The step: TAI = UTC + 37 s, off by the step error and the path's error.
  const int64_t step = enabled + 2'000'000'000;
  EXPECT_EQ(c.ptp_status(step, enabled, &servo), SimPtpStatus::kUncalibrated);
  EXPECT_DOUBLE_EQ(servo, 80000.0);
  EXPECT_EQ(static_cast<int64_t>(c.ticks_at(step, start, enabled)),
            step + kSimTaiMinusUtcS * 1'000'000'000 + 80000 - 2500);
  // Slave once the servo is under 1 us: 0.25 s x ln(80) = 1.096 s after the step.
  EXPECT_EQ(c.ptp_status(step + 1'090'000'000, enabled, &servo), SimPtpStatus::kUncalibrated);
  EXPECT_EQ(c.ptp_status(step + 1'100'000'000, enabled, &servo), SimPtpStatus::kSlave);
  EXPECT_LT(std::abs(servo), kSimPtpSlaveNs);
  const int64_t later = step + 10'000'000'000;
  EXPECT_NEAR(static_cast<double>(static_cast<int64_t>(c.ticks_at(later, start, enabled)) -
                                  (later + kSimTaiMinusUtcS * 1'000'000'000)),
              -2500.0, 1.0);
  // No master: listens forever on its own counter.
  EXPECT_EQ(own.ptp_status(later, enabled, &servo), SimPtpStatus::kListening);
  EXPECT_EQ(own.ticks_at(later, start, enabled), own.ticks_at(later, start));
}

TEST(CameraClock, PtpDefaultsPerCameraAndSeedLeaveTheCounterAsItWas) {
  for (int i = 0; i < 2; ++i) {
    const CameraClock p = default_camera_clock(3, i, true), q = default_camera_clock(3, i);
    EXPECT_TRUE(p.ptp);
    EXPECT_FALSE(q.ptp);
    EXPECT_EQ(p.offset_s, q.offset_s);
    EXPECT_EQ(p.drift_ppm, q.drift_ppm);
    EXPECT_GE(std::abs(p.ptp_error_ns), 1000);
    EXPECT_LE(std::abs(p.ptp_error_ns), 5000);
    EXPECT_GE(p.ptp_listen_s, 1.5);
    EXPECT_LE(p.ptp_listen_s, 2.5);
    EXPECT_GE(std::abs(p.ptp_step_error_ns), 50e3);
    EXPECT_LE(std::abs(p.ptp_step_error_ns), 200e3);
  }
  EXPECT_NE(default_camera_clock(3, 0, true).ptp_error_ns,
            default_camera_clock(3, 1, true).ptp_error_ns);
}

TEST(SimOptionsCheck, APtpCameraCountsNanoseconds) {
  SimOptions o;
  o.clocks.push_back(parse_camera_clock("cam1:ptp=1,tick_hz=125000000", paper_rig()));
  EXPECT_THAT(o.check(paper_rig()), HasSubstr("a PTP camera counts nanoseconds"));
  o.clocks = {parse_camera_clock("cam1:ptp=1", paper_rig())};
  EXPECT_EQ(o.check(paper_rig()), "");
}

TEST(SimOptionsCheck, AcceptsThePaperRigWithFaults) {
  SimOptions o;
  o.pauses = {{0, 1, 2}, {0, 3, 1}, {1, 0, 1}};
  o.freezes = {{1, 0.5, 4}};
  o.holds = {{0, 0.5, 0.1}, {0, 2, 0.05}, {1, 0.5, 0.2}};
  o.lost_packets_permil = 0.5;
  o.losses = {{{0, 1, 2}, 20}, {{1, 1, 2}, 5}};  // beside a pause of the same camera: fine
  EXPECT_EQ(o.check(paper_rig()), "");
  EXPECT_EQ(sim_period_ns(paper_rig()), 10'000'000);
}

TEST(SimOptionsCheck, RejectsOverlappingWindowsOfOneCamera) {
  SimOptions o;
  o.pauses = {{0, 1, 2}, {0, 2.5, 1}};
  EXPECT_THAT(o.check(paper_rig()), StartsWith("--pause cam1:2.5:1: overlaps --pause cam1:1:2"));
  o.pauses = {{0, 1, 2}, {1, 1, 2}};  // other camera: fine
  EXPECT_EQ(o.check(paper_rig()), "");
  o.freezes = {{1, 0, 1}, {1, 0.5, 1}};
  EXPECT_THAT(o.check(paper_rig()), StartsWith("--freeze"));
  o.freezes.clear();
  o.holds = {{0, 1, 0.2}, {0, 1.1, 0.2}};
  EXPECT_THAT(o.check(paper_rig()), StartsWith("--hold cam1:1.1:0.2: overlaps --hold cam1:1:0.2"));
  o.holds.clear();
  o.losses = {{{1, 0, 1}, 5}, {{1, 0.5, 1}, 5}};
  EXPECT_THAT(o.check(paper_rig()), StartsWith("--lose cam2:0.5:1: overlaps --lose cam2:0:1"));
  o.losses = {{{1, 0, 1}, 2000}};
  EXPECT_THAT(o.check(paper_rig()), StartsWith("--lose cam2:0:1:2000: PERMIL"));
}

TEST(SimOptionsCheck, RejectsWhatTheFakeCameraCannotServe) {
  SimOptions o;
  Rig rig = paper_rig();
  rig.cameras[1].rate_hz = 50;
  EXPECT_THAT(o.check(rig), HasSubstr("rate_hz must be equal"));
  rig = paper_rig();
  for (Camera& c : rig.cameras) c.rate_hz = 30;  // 33333.3 us
  EXPECT_THAT(o.check(rig), HasSubstr("whole number of microseconds"));
  rig = paper_rig();
  rig.cameras[1].address = rig.cameras[0].address;
  EXPECT_THAT(o.check(rig), HasSubstr("share the address"));
  rig = paper_rig();
  rig.cameras[0].model.width = 4096;
  EXPECT_THAT(o.check(rig), HasSubstr("2048x2048 sensor"));
  rig = paper_rig();
  rig.cameras[0].serial = "A-SERIAL-NUMBER-TOO-LONG";
  EXPECT_THAT(o.check(rig), HasSubstr("serial"));
  rig = paper_rig();
  rig.cameras[0].address.clear();
  EXPECT_THAT(o.check(rig), HasSubstr("needs an 'address'"));
  rig.cameras.clear();
  EXPECT_THAT(o.check(rig), HasSubstr("no cameras"));
  o = SimOptions{};
  o.lost_packets_permil = 2000;
  EXPECT_THAT(o.check(paper_rig()), StartsWith("--lost-packets"));
}

Rig on_line0(Rig rig) {
  for (Camera& c : rig.cameras) c.trigger = TriggerMode::kLine0;
  return rig;
}

// Pulse k: the nominal grid stretched by the generator's drift, plus its own jitter, the same
// for whoever asks (the truth and the generator), in order, and cut at 4 sigma.
TEST(TriggerPulses, DriftStretchesTheGridAndJitterIsKeyedByPulse) {
  constexpr int64_t kOrigin = 1'700'000'000'000'000'000, kPeriod = 10'000'000;
  const TriggerPulses exact{.drift_ppm = 0.0, .jitter_us = 0.0};
  EXPECT_EQ(exact.at(kOrigin, kPeriod, 7, 1), kOrigin + 7 * kPeriod);
  const TriggerPulses drifting{.drift_ppm = 10.0, .jitter_us = 0.0};
  // 100 s of pulses, 10 ppm slow: 1 ms later.
  EXPECT_EQ(drifting.at(kOrigin, kPeriod, 10000, 1), kOrigin + 10000 * kPeriod + 1'000'000);
  const TriggerPulses jittery{.drift_ppm = 0.0, .jitter_us = 50.0};
  double sum = 0, sum2 = 0, worst = 0;
  int64_t previous = INT64_MIN;
  constexpr int kN = 20000;
  for (int k = 0; k < kN; ++k) {
    const int64_t t = jittery.at(kOrigin, kPeriod, k, 3);
    EXPECT_EQ(t, jittery.at(kOrigin, kPeriod, k, 3));
    EXPECT_GT(t, previous);
    previous = t;
    const double e = static_cast<double>(t - kOrigin - k * kPeriod);
    sum += e;
    sum2 += e * e;
    worst = std::max(worst, std::abs(e));
  }
  const double mean = sum / kN, sigma = std::sqrt(sum2 / kN - mean * mean);
  EXPECT_NEAR(mean, 0.0, 2'000.0);  // ns: 50 us / sqrt(20000) is 354 ns
  EXPECT_NEAR(sigma, 50'000.0, 2'000.0);
  EXPECT_LE(worst, 200'000.0);
  EXPECT_NE(jittery.at(kOrigin, kPeriod, 5, 3), jittery.at(kOrigin, kPeriod, 5, 4));
  const double d = default_trigger_drift_ppm(1);
  EXPECT_GE(std::abs(d), 1.0);
  EXPECT_LE(std::abs(d), 10.0);
  EXPECT_EQ(d, default_trigger_drift_ppm(1));
}

TEST(TriggerPulses, DroppedAtTheirRatePerCameraAndPulse) {
  int dropped[2] = {0, 0}, both = 0;
  constexpr int kN = 100000;
  for (int k = 0; k < kN; ++k) {
    const bool a = trigger_dropped(1, 0, k, 10.0), b = trigger_dropped(1, 1, k, 10.0);
    dropped[0] += a;
    dropped[1] += b;
    both += a && b;
    EXPECT_EQ(a, trigger_dropped(1, 0, k, 10.0));
    EXPECT_FALSE(trigger_dropped(1, 0, k, 0.0));
  }
  // 1 % each, independently: 1000 +- 3 sigma (95), and 10 +- 10 together.
  EXPECT_NEAR(dropped[0], 1000, 95);
  EXPECT_NEAR(dropped[1], 1000, 95);
  EXPECT_LE(both, 25);
}

TEST(DropTrigger, ParsesCameraAndPermilAndRejectsTheRestNamingTheFlag) {
  const Rig rig = paper_rig();
  EXPECT_EQ(parse_drop_trigger("cam2:10", rig), (std::pair<int, double>{1, 10.0}));
  EXPECT_EQ(parse_drop_trigger("0:0.5", rig), (std::pair<int, double>{0, 0.5}));
  auto error = [&](const std::string& v) {
    try {
      parse_drop_trigger(v, rig);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_THAT(error("cam2"), StartsWith("--drop-trigger cam2: expected CAMERA:PERMIL"));
  EXPECT_THAT(error("cam9:10"), StartsWith("--drop-trigger cam9:10: "));
  EXPECT_THAT(error("cam9:10"), HasSubstr("cam9"));
  EXPECT_THAT(error("cam2:1001"), HasSubstr("PERMIL must be pulses missed per thousand"));
  EXPECT_THAT(error("cam2:x"), HasSubstr("got 'x'"));
}

TEST(SimOptionsCheck, TriggerOptionsNeedARigOnTriggerLinesAllOfIt) {
  const Rig free_run = paper_rig();
  const Rig lined = on_line0(free_run);
  SimOptions o;
  o.drop_triggers = {{1, 10.0}};
  EXPECT_THAT(o.check(free_run), HasSubstr("only a camera on a trigger line"));
  EXPECT_EQ(o.check(lined), "");
  o.drop_triggers.clear();
  o.trigger = TriggerPulses{.drift_ppm = 5.0, .jitter_us = 10.0};
  EXPECT_THAT(o.check(free_run), StartsWith("--trigger-jitter-us/--trigger-drift-ppm"));
  EXPECT_EQ(o.check(lined), "");
  o.trigger->jitter_us = 1000.0;  // 4 sigma beyond a quarter period
  EXPECT_THAT(o.check(lined), StartsWith("--trigger-jitter-us"));
  o.trigger = TriggerPulses{.drift_ppm = 2000.0, .jitter_us = 0.0};
  EXPECT_THAT(o.check(lined), StartsWith("--trigger-drift-ppm"));
  Rig mixed = lined;
  mixed.cameras[1].trigger = TriggerMode::kFreeRun;
  EXPECT_THAT(SimOptions{}.check(mixed), HasSubstr("all on trigger lines"));
}

// The served description: Aravis' own with TriggerSource's lines and Software on the
// simulator's register, TriggerSoftware on another; one that lacks those nodes is refused.
TEST(SimGenicam, RewritesTriggerSourceAndTriggerSoftwareAndRefusesAnotherDescription) {
  const std::string stock =
      "<RegisterDescription>\n"
      "\t<Enumeration Name=\"TriggerSource\" NameSpace=\"Standard\">\n"
      "\t\t<EnumEntry Name=\"Line0\"><Value>0</Value></EnumEntry>\n"
      "\t\t<pValue>TriggerSourceRegister</pValue>\n\t</Enumeration>\n"
      "\t<IntReg Name=\"TriggerSoftwareCommandRegister\" NameSpace=\"Custom\">\n"
      "\t\t<Address>0x30c</Address>\n\t</IntReg>\n"
      "</RegisterDescription>\n";
  const std::string xml = sim_genicam_xml(stock);
  for (const char* entry : {"Line0", "Line1", "Line2", "Line3", "Software"})
    EXPECT_THAT(xml, HasSubstr(std::string("<EnumEntry Name=\"") + entry + "\""));
  EXPECT_THAT(xml, HasSubstr("<Value>4</Value>"));
  EXPECT_THAT(xml, HasSubstr("<pValue>PlaneposeTriggerSourceRegister</pValue>"));
  EXPECT_THAT(xml, HasSubstr("<Address>0x4000</Address>"));
  EXPECT_THAT(xml, HasSubstr("<Address>0x4040</Address>"));
  EXPECT_THAT(xml, Not(HasSubstr("0x30c")));
  EXPECT_THAT(xml, Not(HasSubstr("<pValue>TriggerSourceRegister</pValue>")));
  EXPECT_THAT(xml, StartsWith("<RegisterDescription>"));
  EXPECT_THROW(sim_genicam_xml("<RegisterDescription/>"), std::runtime_error);
  // PTP: SFNC's names with their data-set latch, or the older ones without it, on one set of
  // registers; the status entries in SFNC's order.
  for (const char* node : {"<Boolean Name=\"PtpEnable\"", "<Enumeration Name=\"PtpStatus\"",
                           "<Integer Name=\"PtpOffsetFromMaster\"",
                           "<Command Name=\"PtpDataSetLatch\"", "<Address>0x4110</Address>"})
    EXPECT_THAT(xml, HasSubstr(node));
  EXPECT_THAT(xml, HasSubstr("<EnumEntry Name=\"Slave\" NameSpace=\"Standard\">\n\t\t\t<Value>8"));
  EXPECT_THAT(xml, Not(HasSubstr("GevIEEE1588")));
  const std::string legacy = sim_genicam_xml(stock, true);
  for (const char* node :
       {"<Boolean Name=\"GevIEEE1588\"", "<Enumeration Name=\"GevIEEE1588Status\"",
        "<Integer Name=\"GevIEEE1588OffsetFromMaster\"", "<Address>0x4100</Address>",
        "<Address>0x4108</Address>"})
    EXPECT_THAT(legacy, HasSubstr(node));
  EXPECT_THAT(legacy, Not(HasSubstr("\"PtpEnable\"")));
  EXPECT_THAT(legacy, Not(HasSubstr("PtpDataSetLatch")));
  EXPECT_TRUE(sim_legacy_ptp_names(1));
  EXPECT_FALSE(sim_legacy_ptp_names(0));
}

// Simulator::pause() refuses what --pause would, and a call before start() (no network needed:
// the simulator is constructed, not started).
TEST(SimulatorPause, RefusesAnUnknownCameraABadLengthAndACallBeforeStart) {
  const Config config = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  Simulator sim(config.rig, config.simulation.render_options(), SimOptions{});
  EXPECT_THROW(sim.pause(2, 1.0), std::invalid_argument);
  EXPECT_THROW(sim.pause(-1, 1.0), std::invalid_argument);
  for (double bad : {0.0, -1.0, std::nan("")})
    EXPECT_THROW(sim.pause(0, bad), std::invalid_argument);
  EXPECT_THROW(sim.pause(0, 1.0), std::logic_error);
}

}  // namespace
}  // namespace planepose
