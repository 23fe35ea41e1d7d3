// Encode/decode round trips, datagram size bounds and constants of the planepose LCM types.
#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "lcm_samples.hpp"

namespace pp = planepose;
namespace samples = planepose::lcm_samples;

namespace {

// LCM 1.3.1 sends a message of up to ~65 kB in one datagram and drops fragmented messages whose
// fragments arrive out of order (docs/network.md): live messages stay below this.
constexpr int kDatagramLimit = 65000;

template <class Msg>
std::vector<uint8_t> encode(const Msg& m) {
  std::vector<uint8_t> buf(static_cast<std::size_t>(m.getEncodedSize()));
  const int n = m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  EXPECT_EQ(n, static_cast<int>(buf.size())) << Msg::getTypeName();
  return buf;
}

template <class Msg>
Msg decode(const std::vector<uint8_t>& buf) {
  Msg m{};
  const int n = m.decode(buf.data(), 0, static_cast<int>(buf.size()));
  EXPECT_EQ(n, static_cast<int>(buf.size())) << Msg::getTypeName();
  return m;
}

// Two messages are equal when their encodings are: LCM encodes every field, in order, so the
// bytes compare all of them (and NaNs compare by their bits).
template <class Msg>
void expect_same_message(const Msg& a, const Msg& b) {
  EXPECT_EQ(encode(a), encode(b)) << Msg::getTypeName();
}

template <class Msg>
void check_round_trip(const Msg& sent) {
  const std::vector<uint8_t> buf = encode(sent);
  ASSERT_GT(buf.size(), 8u);
  // Re-encoding the decoded message reproduces the bytes exactly: every field came back.
  EXPECT_EQ(encode(decode<Msg>(buf)), buf) << Msg::getTypeName();
}

template <class Msg>
void check_rejects_bad_input(const Msg& sent) {
  std::vector<uint8_t> buf = encode(sent);
  Msg got{};
  // Truncated: the decoder must refuse rather than read past the end.
  EXPECT_LT(got.decode(buf.data(), 0, static_cast<int>(buf.size()) - 1), 0) << Msg::getTypeName();
  // Wrong fingerprint (the first 8 bytes): another type's bytes are not decoded as this one.
  buf[0] ^= 0x5a;
  EXPECT_LT(got.decode(buf.data(), 0, static_cast<int>(buf.size())), 0) << Msg::getTypeName();
}

}  // namespace

TEST(LcmTypes, PoseRoundTrip) {
  check_round_trip(samples::make_pose());
}
TEST(LcmTypes, SpotsRoundTrip) {
  check_round_trip(samples::make_spots());
}
TEST(LcmTypes, HealthRoundTrip) {
  check_round_trip(samples::make_health());
}
TEST(LcmTypes, TruthRoundTrip) {
  check_round_trip(samples::make_truth());
}
TEST(LcmTypes, RigRoundTrip) {
  check_round_trip(samples::make_rig());
}

TEST(LcmTypes, DefaultMessagesRoundTrip) {
  check_round_trip(pp::pose_t{});
  check_round_trip(pp::spots_t{});
  check_round_trip(pp::health_t{});
  check_round_trip(pp::truth_t{});
}

TEST(LcmTypes, DecoderRejectsTruncatedAndForeignBytes) {
  check_rejects_bad_input(samples::make_pose());
  check_rejects_bad_input(samples::make_spots());
  check_rejects_bad_input(samples::make_health());
  check_rejects_bad_input(samples::make_truth());
}

TEST(LcmTypes, FullMessagesFitOneDatagram) {
  const int pose = samples::make_pose().getEncodedSize();
  const int spots = samples::make_spots().getEncodedSize();
  const int health = samples::make_health().getEncodedSize();
  const int truth = samples::make_truth().getEncodedSize();
  const int rig = samples::make_rig().getEncodedSize();
  RecordProperty("rig_t_bytes", rig);
  EXPECT_LT(rig, kDatagramLimit);
  RecordProperty("pose_t_bytes", pose);
  RecordProperty("spots_t_bytes", spots);
  RecordProperty("health_t_bytes", health);
  RecordProperty("truth_t_bytes", truth);
  EXPECT_LT(pose, kDatagramLimit);
  EXPECT_LT(spots, kDatagramLimit);
  EXPECT_LT(health, kDatagramLimit);
  EXPECT_LT(truth, kDatagramLimit);
  // Fixed-size layout: pose_t and truth_t never change size.
  EXPECT_EQ(pose, pp::pose_t{}.getEncodedSize());
  EXPECT_EQ(truth, pp::truth_t{}.getEncodedSize());
}

TEST(LcmTypes, FixedCapacities) {
  const pp::spots_t s{};
  EXPECT_EQ(sizeof(s.u) / sizeof(s.u[0]), 64u);
  EXPECT_EQ(sizeof(s.disk) / sizeof(s.disk[0]), 64u);
  EXPECT_EQ(pp::spots_t::MAX_SPOTS, 64);
  EXPECT_EQ(pp::spots_t::UNASSIGNED, -1);
  const pp::health_t h{};
  EXPECT_EQ(sizeof(h.camera_id) / sizeof(h.camera_id[0]), 8u);
  EXPECT_EQ(sizeof(h.stage_name) / sizeof(h.stage_name[0]), 8u);
  EXPECT_EQ(pp::health_t::MAX_CAMERAS, 8);
  EXPECT_EQ(pp::health_t::MAX_STAGES, 8);
  const pp::pose_t p{};
  EXPECT_EQ(sizeof(p.covariance) / sizeof(p.covariance[0]), 36u);
  EXPECT_EQ(sizeof(p.orientation) / sizeof(p.orientation[0]), 4u);
}

TEST(LcmTypes, PoseConstants) {
  EXPECT_EQ(pp::pose_t::OK, 0);
  EXPECT_EQ(pp::pose_t::DEGRADED, 1);
  EXPECT_EQ(pp::pose_t::INVALID, 2);

  EXPECT_EQ(pp::pose_t::NONE, 0);
  EXPECT_EQ(pp::pose_t::TOO_FEW_SPOTS, 1);
  EXPECT_EQ(pp::pose_t::DEGENERATE_PLANE, 2);
  EXPECT_EQ(pp::pose_t::NO_CENTER, 3);
  EXPECT_EQ(pp::pose_t::PARALLEL_NORMALS, 4);
  EXPECT_EQ(pp::pose_t::BAD_LABEL, 5);
  EXPECT_EQ(pp::pose_t::SINGLE_CENTER, 6);
  EXPECT_EQ(pp::pose_t::NO_ORIENTATION, 7);
  EXPECT_EQ(pp::pose_t::CAMERA_MISSING, 8);

  EXPECT_EQ(pp::pose_t::PM, 0);
  EXPECT_EQ(pp::pose_t::ML, 1);
}

TEST(LcmTypes, HealthConstants) {
  EXPECT_EQ(pp::health_t::OK, 0);
  EXPECT_EQ(pp::health_t::DEGRADED, 1);
  EXPECT_EQ(pp::health_t::ERROR, 2);
}

TEST(LcmTypes, DistinctFingerprintsAndNames) {
  const int64_t hashes[] = {pp::pose_t::getHash(), pp::spots_t::getHash(), pp::health_t::getHash(),
                            pp::truth_t::getHash(), pp::rig_t::getHash()};
  for (std::size_t i = 0; i < std::size(hashes); ++i) {
    EXPECT_NE(hashes[i], 0);
    for (std::size_t j = i + 1; j < std::size(hashes); ++j)
      EXPECT_NE(hashes[i], hashes[j]) << i << " vs " << j;
  }
  EXPECT_STREQ(pp::rig_t::getTypeName(), "rig_t");
  EXPECT_STREQ(pp::pose_t::getTypeName(), "pose_t");
  EXPECT_STREQ(pp::spots_t::getTypeName(), "spots_t");
  EXPECT_STREQ(pp::health_t::getTypeName(), "health_t");
  EXPECT_STREQ(pp::truth_t::getTypeName(), "truth_t");
}

namespace {

struct Receiver {
  int poses = 0;
  int truths = 0;
  pp::pose_t pose{};
  pp::truth_t truth{};
  static void on_pose(const lcm::ReceiveBuffer*, const std::string&, const pp::pose_t* m,
                      Receiver* self) {
    ++self->poses;
    self->pose = *m;
  }
  static void on_truth(const lcm::ReceiveBuffer*, const std::string&, const pp::truth_t* m,
                       Receiver* self) {
    ++self->truths;
    self->truth = *m;
  }
};

}  // namespace

// Publish and receive through LCM itself, in process (memq: no network needed).
// subscribeFunction, not the member-function subscribe(): GCC 12 miscompiles the
// pointer-to-member call inside lcm-cpp-impl.hpp under -fsanitize=vptr (part of "undefined"),
// which crashes the ASan/UBSan build.
TEST(LcmTypes, PublishSubscribeInProcess) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  Receiver rx;
  lcm.subscribeFunction("PLANEPOSE_POSE", &Receiver::on_pose, &rx);
  lcm.subscribeFunction("PLANEPOSE_TRUTH", &Receiver::on_truth, &rx);

  const pp::pose_t pose = samples::make_pose();
  const pp::truth_t truth = samples::make_truth();
  ASSERT_EQ(lcm.publish("PLANEPOSE_POSE", &pose), 0);
  ASSERT_EQ(lcm.publish("PLANEPOSE_TRUTH", &truth), 0);
  for (int i = 0; i < 2; ++i) ASSERT_GT(lcm.handleTimeout(1000), 0);

  EXPECT_EQ(rx.poses, 1);
  EXPECT_EQ(rx.truths, 1);
  expect_same_message(pose, rx.pose);
  expect_same_message(truth, rx.truth);
}
