// AcquisitionOptions::check() and the AravisSource constructor's checks (no camera needed).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "planepose/acquire.hpp"

namespace planepose {
namespace {

using ::testing::HasSubstr;

TEST(AcquisitionOptions, DefaultsAreValid) {
  const AcquisitionOptions o;
  EXPECT_EQ(o.check(), "");
  EXPECT_EQ(o.packet_delay_ns, 0);
  EXPECT_EQ(o.socket_buffer_bytes, 16 << 20);
  EXPECT_TRUE(o.packet_resend);
  EXPECT_EQ(o.packet_socket, PacketSocket::kOn);
  EXPECT_DOUBLE_EQ(o.reconnect_initial_s, 0.2);
  EXPECT_DOUBLE_EQ(o.reconnect_max_s, 5.0);
  EXPECT_DOUBLE_EQ(o.rediscover_after_s, 5.0);
  EXPECT_DOUBLE_EQ(o.lost_after_periods, 3.0);
}

TEST(AcquisitionOptions, CheckNamesTheField) {
  struct Case {
    void (*change)(AcquisitionOptions&);
    const char* field;
  };
  const std::vector<Case> cases = {
      {[](AcquisitionOptions& o) { o.packet_delay_ns = -1; }, "packet_delay_ns"},
      {[](AcquisitionOptions& o) { o.socket_buffer_bytes = -5; }, "socket_buffer_bytes"},
      {[](AcquisitionOptions& o) { o.packet_timeout_ms = 0; }, "packet_timeout_ms"},
      {[](AcquisitionOptions& o) { o.frame_retention_ms = -1; }, "frame_retention_ms"},
      {[](AcquisitionOptions& o) { o.open_timeout_s = 0; }, "open_timeout_s"},
      {[](AcquisitionOptions& o) { o.first_frame_timeout_s = 0; }, "first_frame_timeout_s"},
      {[](AcquisitionOptions& o) { o.reconnect_initial_s = 0; }, "reconnect_initial_s"},
      {[](AcquisitionOptions& o) { o.reconnect_max_s = 0.1; }, "reconnect_max_s"},
      {[](AcquisitionOptions& o) { o.rediscover_after_s = 0; }, "rediscover_after_s"},
      {[](AcquisitionOptions& o) { o.lost_after_periods = 0.5; }, "lost_after_periods"},
      {[](AcquisitionOptions& o) { o.thread_priority = 100; }, "thread_priority"},
  };
  for (const Case& c : cases) {
    AcquisitionOptions o;
    c.change(o);
    EXPECT_THAT(o.check(), HasSubstr(c.field));
  }
}

TEST(AravisSource, ConstructorRejectsBadOptionsAndCamerasWithoutIdentity) {
  Rig rig;
  rig.cameras.resize(1);
  rig.cameras[0].id = "camX";
  rig.cameras[0].address = "127.0.0.1";
  AcquisitionOptions bad;
  bad.lost_after_periods = 0;
  EXPECT_THROW(AravisSource(rig, bad), std::invalid_argument);
  rig.cameras[0].address.clear();
  try {
    AravisSource s(rig, AcquisitionOptions{});
    ADD_FAILURE() << "a camera without serial, user id or address was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("camX"));
  }
  rig.cameras[0].serial = "S1";
  AravisSource s(rig, AcquisitionOptions{});
  EXPECT_EQ(s.camera_count(), 1);
  std::vector<CameraHealth> h;
  s.health(&h);
  ASSERT_EQ(h.size(), 1u);
  EXPECT_EQ(h[0].id, "camX");
  EXPECT_FALSE(h[0].connected);
  s.stop();  // never started: nothing to do
  EXPECT_THROW(s.start(nullptr), std::invalid_argument);
}

// Pulses a camera on a trigger line missed: a gap in time without one in its frame counter.
TEST(PulsesMissed, AGapInTimeWithoutOneInTheCounter) {
  constexpr int64_t kP = 10'000'000;
  EXPECT_EQ(pulses_missed(kP, kP, 7, 8), 0);               // the next pulse
  EXPECT_EQ(pulses_missed(3 * kP + 40'000, kP, 7, 8), 2);  // two pulses never reached it
  EXPECT_EQ(pulses_missed(3 * kP, kP, 7, 10), 0);          // two frames lost on the way
  EXPECT_EQ(pulses_missed(3 * kP, kP, 7, 9), 1);           // one of each
  EXPECT_EQ(pulses_missed(2 * kP, kP, 65535, 1), 1);       // the 16-bit counter wraps past 0
  EXPECT_EQ(pulses_missed(kP, kP, 65535, 1), 0);
  EXPECT_EQ(pulses_missed(kP - 300'000, kP, 7, 8), 0);    // jitter: still one period
  EXPECT_EQ(pulses_missed(4 * kP, kP, 70000, 70002), 2);  // extended ids do not wrap
  EXPECT_EQ(pulses_missed(4 * kP, kP, 70002, 70000), 0);
  EXPECT_EQ(pulses_missed(-kP, kP, 7, 8), 0);         // time that goes backwards
  EXPECT_EQ(pulses_missed(40000 * kP, kP, 7, 8), 0);  // beyond what the counter tells apart
}

TEST(StreamSocket, AutoTakesUdpSocketsWhereTheBufferHoldsTwoFramesElseThePacketSocket) {
  constexpr int64_t kFrame = 1'310'720;  // 1280 x 1024 Mono8
  // rmem_max 4 MiB holds two frames of the 16 MiB asked for: UDP sockets, no 5 ms block timer.
  StreamSocketChoice c = choose_stream_socket(PacketSocket::kAuto, kFrame, 16 << 20, 4 << 20, true);
  EXPECT_FALSE(c.packet_socket);
  EXPECT_THAT(c.why, HasSubstr("UDP sockets (packet_socket auto)"));
  EXPECT_THAT(c.why, HasSubstr("a receive buffer of 4194304 bytes"));
  // Linux's default rmem_max (212992) does not: the packet socket, with the sysctl to change it.
  c = choose_stream_socket(PacketSocket::kAuto, kFrame, 16 << 20, 212'992, true);
  EXPECT_TRUE(c.packet_socket);
  EXPECT_THAT(c.why, HasSubstr("holds less than two frames of 1310720 bytes"));
  EXPECT_THAT(c.why, HasSubstr("sysctl net.core.rmem_max=2621440"));
  // Exactly two frames is enough; socket_buffer_bytes 0 (Aravis' auto: one frame) never is.
  EXPECT_FALSE(
      choose_stream_socket(PacketSocket::kAuto, kFrame, 2 * kFrame, -1, true).packet_socket);
  EXPECT_TRUE(choose_stream_socket(PacketSocket::kAuto, kFrame, 0, 64 << 20, true).packet_socket);
  // Without CAP_NET_RAW: UDP sockets, and the warning that frames will be lost.
  c = choose_stream_socket(PacketSocket::kAuto, kFrame, 16 << 20, 212'992, false);
  EXPECT_FALSE(c.packet_socket);
  EXPECT_THAT(c.why, HasSubstr("expect lost frames"));
  // Explicit choices are kept (a packet socket only where permitted, as Aravis does).
  EXPECT_TRUE(
      choose_stream_socket(PacketSocket::kOn, kFrame, 16 << 20, 64 << 20, true).packet_socket);
  EXPECT_FALSE(choose_stream_socket(PacketSocket::kOn, kFrame, 0, 0, false).packet_socket);
  EXPECT_FALSE(choose_stream_socket(PacketSocket::kOff, kFrame, 0, 0, true).packet_socket);
}

TEST(StreamSocket, APacketLargerThanTheMtuIsAProblemWithItsFix) {
  EXPECT_EQ(packet_size_problem(1500, 1500, "eth1"), "");
  EXPECT_EQ(packet_size_problem(8000, 9000, "eth1"), "");
  const std::string p = packet_size_problem(9000, 1500, "eth1");
  EXPECT_THAT(p, HasSubstr("packet_size 9000 does not fit the MTU 1500 of eth1"));
  EXPECT_THAT(p, HasSubstr("ip link set eth1 mtu 9000"));
  EXPECT_THAT(p, HasSubstr("packet_size to at most 1500"));
}

}  // namespace
}  // namespace planepose
