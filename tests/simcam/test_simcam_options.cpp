// The fault flags and the checks of `planepose sim` (pure code: no cameras, no namespace).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "planepose/config.hpp"
#include "planepose/simcam.hpp"

namespace planepose {
namespace {

using ::testing::HasSubstr;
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

TEST(SimOptionsCheck, AcceptsThePaperRigWithFaults) {
  SimOptions o;
  o.pauses = {{0, 1, 2}, {0, 3, 1}, {1, 0, 1}};
  o.freezes = {{1, 0.5, 4}};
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
