// The pure part of the LCM edge: pipeline outputs -> pose_t / spots_t / health_t and back, and
// the figures of `planepose listen` (counts, rate, gaps, latency, truth pairing, errors).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "expect_errors.hpp"
#include "lcmio_test_util.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/study.hpp"

namespace planepose {
namespace {

using testing::make_health;
using testing::make_pose;
using testing::make_truth;

constexpr int64_t kT0 = 1'700'000'000'000'000'000;  // ns, a whole microsecond

template <class Msg>
std::vector<uint8_t> encode(const Msg& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

template <class Msg>
Msg roundtrip(const Msg& m) {
  const std::vector<uint8_t> buf = encode(m);
  Msg out{};
  EXPECT_EQ(out.decode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return out;
}

// --- pose_t ---

TEST(PoseToLcm, FieldsOfAKnownPose) {
  const Rig rig = testing::make_rig();
  const int64_t k = 12;
  const int64_t t_ns = kT0 + 123'456'789;  // mid-exposure, not on a microsecond
  PoseOutput p = make_pose(41, k, t_ns);
  p.solver = SolverMethod::kMl;
  const int64_t published_ns = t_ns + 3'210'987;
  pose_t m{};
  to_lcm(p, rig, published_ns, &m);

  EXPECT_EQ(m.utime, t_ns / 1000);  // mid-exposure, truncated to the microsecond
  EXPECT_EQ(m.seq, 41);
  EXPECT_EQ(m.status, pose_t::OK);
  EXPECT_EQ(m.reason, pose_t::NONE);
  const Rigid3& g = p.ground_from_body;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(m.position_mm[i], g.translation[i]);

  // The quaternion: unit, w >= 0, the same rotation.
  const Quat q(m.orientation[0], m.orientation[1], m.orientation[2], m.orientation[3]);
  EXPECT_NEAR(q.norm(), 1.0, 1e-15);
  EXPECT_GE(m.orientation[0], 0.0);
  EXPECT_LT((q.toRotationMatrix() - g.rotation).cwiseAbs().maxCoeff(), 1e-14);

  // Euler angles in degrees, the docs/frames.md convention: the angles the pose was built from.
  const testing::TruthState s = testing::truth_state(k);
  const ErrorVector e = testing::injected_error(k);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(m.euler_deg[i], s.euler_deg[i] + e[i], 1e-12) << i;
  EXPECT_EQ(rotation_from_euler({deg_to_rad(m.euler_deg[0]), deg_to_rad(m.euler_deg[1]),
                                 deg_to_rad(m.euler_deg[2]), false})
                .isApprox(g.rotation, 1e-14),
            true);
  EXPECT_FALSE(m.euler_singular);

  for (int i = 0; i < 36; ++i) EXPECT_EQ(m.covariance[i], p.covariance[static_cast<size_t>(i)]);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(m.angular_velocity[i], p.rates.angular_velocity_in_body[i]);
    EXPECT_EQ(m.velocity_mm_s[i], p.rates.velocity_in_ground[i]);
  }
  for (int i = 0; i < 36; ++i) EXPECT_EQ(m.rates_covariance[i], p.rates.covariance(i / 6, i % 6));
  EXPECT_EQ(m.rms_px, 0.12);
  EXPECT_EQ(m.spots_used, 32);
  EXPECT_EQ(m.spots_expected, 16);
  EXPECT_EQ(m.published_utime, published_ns / 1000);
  EXPECT_EQ(m.latency_us, m.published_utime - m.utime);
  EXPECT_EQ(m.latency_us, 3211);  // (t + 3.210987 ms) / 1000 - t / 1000 with t = ...456789 ns
  EXPECT_EQ(m.host_received_utime, (t_ns + 7'000'000) / 1000);
  EXPECT_EQ(m.solver, pose_t::ML);

  // Encodes, decodes, and the inverse gives the pose back.
  const pose_t d = roundtrip(m);
  PoseOutput back;
  from_lcm(d, &back);
  EXPECT_EQ(back.seq, 41);
  EXPECT_EQ(back.t_ns, t_ns / 1000 * 1000);
  EXPECT_EQ(back.status, PoseStatus::kOk);
  EXPECT_EQ(back.solver, SolverMethod::kMl);
  EXPECT_LT((back.ground_from_body.rotation - g.rotation).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(back.ground_from_body.translation, g.translation);
  EXPECT_EQ(back.covariance, p.covariance);
  EXPECT_TRUE(back.rates.valid);
  EXPECT_EQ(back.rates.angular_velocity_in_body, p.rates.angular_velocity_in_body);
  EXPECT_EQ(back.rates.velocity_in_ground, p.rates.velocity_in_ground);
  EXPECT_EQ(back.rates.covariance, p.rates.covariance);
  EXPECT_EQ(back.spots_used, 32);
  EXPECT_EQ(back.host_received_ns, (t_ns + 7'000'000) / 1000 * 1000);
  EXPECT_EQ(back.solved_ns, published_ns / 1000 * 1000);
}

TEST(PoseToLcm, StatusReasonAndSolverCodes) {
  const Rig rig = testing::make_rig();
  struct Case {
    PoseReason reason;
    int8_t code;
  };
  const Case cases[] = {{PoseReason::kNone, pose_t::NONE},
                        {PoseReason::kTooFewSpots, pose_t::TOO_FEW_SPOTS},
                        {PoseReason::kDegeneratePlane, pose_t::DEGENERATE_PLANE},
                        {PoseReason::kNoCenter, pose_t::NO_CENTER},
                        {PoseReason::kParallelNormals, pose_t::PARALLEL_NORMALS},
                        {PoseReason::kBadLabel, pose_t::BAD_LABEL},
                        {PoseReason::kSingleCenter, pose_t::SINGLE_CENTER},
                        {PoseReason::kNoOrientation, pose_t::NO_ORIENTATION},
                        {PoseReason::kCameraMissing, pose_t::CAMERA_MISSING},
                        {PoseReason::kNotVerified, pose_t::NOT_VERIFIED},
                        {PoseReason::kInconsistent, pose_t::INCONSISTENT}};
  PoseOutput p = make_pose(1, 1, kT0);
  for (const Case& c : cases) {
    p.reason = c.reason;
    pose_t m{};
    to_lcm(p, rig, kT0, &m);
    EXPECT_EQ(m.reason, c.code) << lcm_reason_name(c.code);
    PoseOutput back;
    from_lcm(m, &back);
    EXPECT_EQ(back.reason, c.reason);
  }
  EXPECT_STREQ(lcm_reason_name(9), "NOT_VERIFIED");
  EXPECT_STREQ(lcm_reason_name(10), "INCONSISTENT");
  const std::pair<PoseStatus, int8_t> statuses[] = {{PoseStatus::kOk, pose_t::OK},
                                                    {PoseStatus::kDegraded, pose_t::DEGRADED},
                                                    {PoseStatus::kInvalid, pose_t::INVALID}};
  for (const auto& [status, code] : statuses) {
    p.status = status;
    pose_t m{};
    to_lcm(p, rig, kT0, &m);
    EXPECT_EQ(m.status, code);
    EXPECT_STREQ(lcm_status_name(code), to_string(status));
  }
  p.solver = SolverMethod::kPm;
  pose_t m{};
  to_lcm(p, rig, kT0, &m);
  EXPECT_EQ(m.solver, pose_t::PM);
  // No count from the pipeline: the rig's (beams x 2 ends for every disk).
  p.spots_expected = 0;
  to_lcm(p, rig, kT0, &m);
  EXPECT_EQ(m.spots_expected, rig.spots_expected());
  EXPECT_EQ(m.spots_expected, 16);
}

// An INVALID pose has no pose: NaN in position, quaternion and Euler angles (not the identity
// pose its PoseOutput holds), no covariance; the rest of the message as for any pose. A
// DEGRADED pose keeps its estimate.
TEST(PoseToLcm, AnInvalidPoseCarriesNanNotAnIdentityPose) {
  const Rig rig = testing::make_rig();
  for (const PoseReason reason :
       {PoseReason::kNotVerified, PoseReason::kCameraMissing, PoseReason::kTooFewSpots}) {
    PoseOutput p = make_pose(7, 7, kT0);
    p.status = PoseStatus::kInvalid;
    p.reason = reason;
    p.ground_from_body = Rigid3();  // what the pipeline leaves in an INVALID pose
    p.covariance.fill(1.0);         // whatever was there: not published
    const pose_t m = roundtrip([&] {
      pose_t out{};
      to_lcm(p, rig, kT0 + 5'000'000, &out);
      return out;
    }());
    EXPECT_EQ(m.status, pose_t::INVALID);
    EXPECT_EQ(m.reason, static_cast<int8_t>(reason));
    for (double v : m.position_mm) EXPECT_TRUE(std::isnan(v));
    for (double v : m.orientation) EXPECT_TRUE(std::isnan(v));
    for (double v : m.euler_deg) EXPECT_TRUE(std::isnan(v));
    EXPECT_FALSE(m.euler_singular);
    for (double v : m.covariance) EXPECT_EQ(v, 0.0);
    // No rates either, whatever the filter had (it gives none for an INVALID pose).
    for (double v : m.angular_velocity) EXPECT_TRUE(std::isnan(v));
    for (double v : m.velocity_mm_s) EXPECT_TRUE(std::isnan(v));
    for (double v : m.rates_covariance) EXPECT_EQ(v, 0.0);
    PoseOutput back;
    from_lcm(m, &back);
    EXPECT_FALSE(back.rates.valid);
    EXPECT_EQ(m.seq, 7);
    EXPECT_EQ(m.latency_us, 5000);
  }
  PoseOutput d = make_pose(8, 8, kT0);
  d.status = PoseStatus::kDegraded;
  d.reason = PoseReason::kSingleCenter;
  pose_t m{};
  to_lcm(d, rig, kT0, &m);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(m.position_mm[i], d.ground_from_body.translation[i]);
  EXPECT_NEAR(Quat(m.orientation[0], m.orientation[1], m.orientation[2], m.orientation[3]).norm(),
              1.0, 1e-15);
}

TEST(PoseToLcm, EulerSingularAtNinetyDegreesYaw) {
  const Rig rig = testing::make_rig();
  PoseOutput p = make_pose(1, 1, kT0);
  for (const double yaw_deg : {90.0, -90.0}) {
    p.ground_from_body.rotation = rotation_from_euler({0.3, deg_to_rad(yaw_deg), 0.1, false});
    pose_t m{};
    to_lcm(p, rig, kT0, &m);
    EXPECT_TRUE(m.euler_singular) << yaw_deg;
    EXPECT_NEAR(m.euler_deg[1], yaw_deg, 1e-6);
    const Quat q(m.orientation[0], m.orientation[1], m.orientation[2], m.orientation[3]);
    EXPECT_LT((q.toRotationMatrix() - p.ground_from_body.rotation).cwiseAbs().maxCoeff(), 1e-14);
  }
  // 1e-6 rad is the tolerance: 1e-5 rad away is regular.
  p.ground_from_body.rotation = rotation_from_euler({0.3, kPi / 2 - 1e-5, 0.1, false});
  pose_t m{};
  to_lcm(p, rig, kT0, &m);
  EXPECT_FALSE(m.euler_singular);
  p.ground_from_body.rotation = rotation_from_euler({0.3, kPi / 2 - 1e-7, 0.1, false});
  to_lcm(p, rig, kT0, &m);
  EXPECT_TRUE(m.euler_singular);
}

TEST(PoseToLcm, LatencyIsPublishedMinusMidExposureInMicroseconds) {
  const Rig rig = testing::make_rig();
  PoseOutput p = make_pose(1, 1, kT0 + 999);
  pose_t m{};
  to_lcm(p, rig, kT0 + 999 + 1, &m);  // 1 ns later, across a microsecond boundary
  EXPECT_EQ(m.latency_us, 1);
  to_lcm(p, rig, kT0 + 999 + 5'000'000'000, &m);  // 5 s
  EXPECT_EQ(m.latency_us, 5'000'000);
  to_lcm(p, rig, kT0 - 1'000'000, &m);  // a clock behind the camera's: negative, not wrapped
  EXPECT_EQ(m.latency_us, -1000);
}

// --- spots_t ---

TEST(SpotsToLcm, FieldsAndLabels) {
  const PoseOutput p = make_pose(7, 2, kT0 + 5'000);
  const CameraSpots& cs = p.cameras[0];
  spots_t m{};
  to_lcm(cs, p.seq, p.t_ns, "cam1", &m);
  EXPECT_EQ(m.utime, (kT0 + 5'000) / 1000);
  EXPECT_EQ(m.seq, 7);
  EXPECT_EQ(m.camera_id, "cam1");
  EXPECT_EQ(m.frame_timestamp_ns, cs.info.timestamp_ns);
  ASSERT_EQ(m.num_spots, 16);
  EXPECT_EQ(m.num_rejected, 3);
  for (int i = 0; i < 16; ++i) {
    const Spot& s = cs.spots[static_cast<size_t>(i)];
    EXPECT_EQ(m.u[i], s.pixel.x());
    EXPECT_EQ(m.v[i], s.pixel.y());
    EXPECT_FLOAT_EQ(m.sigma_u[i], 0.05f);
    EXPECT_FLOAT_EQ(m.sigma_v[i], 0.06f);
    EXPECT_FLOAT_EQ(m.flux[i], 1234.5f);
    EXPECT_FLOAT_EQ(m.peak[i], 180.0f);
    EXPECT_FALSE(m.saturated[i]);
    const SpotLabel& l = cs.labels[static_cast<size_t>(i)];
    if (l.disk < 0) {
      EXPECT_EQ(m.disk[i], spots_t::UNASSIGNED) << i;
      EXPECT_EQ(m.beam[i], spots_t::UNASSIGNED) << i;
      EXPECT_EQ(m.end[i], spots_t::UNASSIGNED) << i;
    } else {
      EXPECT_EQ(m.disk[i], l.disk) << i;
      EXPECT_EQ(m.beam[i], l.beam) << i;
      EXPECT_EQ(m.end[i], l.end) << i;
    }
  }
  for (int i = 16; i < spots_t::MAX_SPOTS; ++i) {
    EXPECT_EQ(m.u[i], 0.0);
    EXPECT_EQ(m.disk[i], spots_t::UNASSIGNED);
  }
  // Spots without labels (before the association) are all UNASSIGNED.
  CameraSpots bare = cs;
  bare.labels.clear();
  to_lcm(bare, p.seq, p.t_ns, "cam1", &m);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(m.disk[i], spots_t::UNASSIGNED);
  const spots_t d = roundtrip(m);
  EXPECT_EQ(d.num_spots, 16);
  EXPECT_EQ(d.camera_id, "cam1");
}

TEST(SpotsToLcm, TruncatesAtMaxSpotsAndClearsTheRest) {
  PoseOutput p = make_pose(7, 2, kT0, 100);
  CameraSpots& cs = p.cameras[0];
  cs.spots[80].saturated = true;
  spots_t m{};
  to_lcm(cs, p.seq, p.t_ns, "cam1", &m);
  EXPECT_EQ(m.num_spots, spots_t::MAX_SPOTS);
  EXPECT_EQ(m.u[63], cs.spots[63].pixel.x());
  // A smaller frame next: entries past num_spots are zero, not the previous frame's.
  cs.spots.resize(5);
  cs.labels.resize(5);
  to_lcm(cs, p.seq, p.t_ns, "cam1", &m);
  EXPECT_EQ(m.num_spots, 5);
  for (int i = 5; i < spots_t::MAX_SPOTS; ++i) {
    EXPECT_EQ(m.u[i], 0.0) << i;
    EXPECT_EQ(m.flux[i], 0.0f) << i;
    EXPECT_EQ(m.disk[i], spots_t::UNASSIGNED) << i;
  }
  EXPECT_LT(encode(m).size(), 65000u);
}

TEST(SpotsToLcm, CameraIdCutAtSixtyFourBytesOnACharacterBoundary) {
  const PoseOutput p = make_pose(7, 2, kT0);
  spots_t m{};
  to_lcm(p.cameras[0], p.seq, p.t_ns, std::string(100, 'c'), &m);
  EXPECT_EQ(m.camera_id, std::string(64, 'c'));
  // 63 ASCII bytes then a 2-byte character: the character does not fit and is left out whole.
  const std::string id = std::string(63, 'c') + "\xC3\xA9" + "x";
  to_lcm(p.cameras[0], p.seq, p.t_ns, id, &m);
  EXPECT_EQ(m.camera_id, std::string(63, 'c'));
}

// --- health_t ---

TEST(HealthToLcm, Fields) {
  const HealthSnapshot h = make_health(3, 2, kT0 + 42'000);
  health_t m{};
  to_lcm(h, &m);
  EXPECT_EQ(m.utime, (kT0 + 42'000) / 1000);
  ASSERT_EQ(m.num_cameras, 3);
  for (int c = 0; c < 3; ++c) {
    const CameraHealth& ch = h.cameras[static_cast<size_t>(c)];
    EXPECT_EQ(m.camera_id[c], ch.id);
    EXPECT_EQ(m.frames[c], ch.frames);
    EXPECT_EQ(m.drops[c], ch.drops());
    EXPECT_EQ(m.drops[c], 1 + 2 + 3 + 4 + 5 + c + 8 + c);
    EXPECT_EQ(m.incomplete[c], 1);
    EXPECT_EQ(m.timeout[c], 2);
    EXPECT_EQ(m.missing_packets[c], 60 + c);
    EXPECT_EQ(m.resend_requests[c], 70 + c);
    EXPECT_EQ(m.underruns[c], 4);
    EXPECT_EQ(m.missed_triggers[c], 8 + c);
    EXPECT_EQ(m.reconnects[c], c);
    EXPECT_EQ(m.connected[c], c % 2 == 0);
  }
  EXPECT_EQ(m.camera_id[3], "");
  ASSERT_EQ(m.num_stages, 2);
  EXPECT_EQ(m.stage_name[1], "stage1");
  EXPECT_EQ(m.queue_depth[1], 1);
  EXPECT_EQ(m.stage_drops[1], 10);
  EXPECT_FLOAT_EQ(m.latency_p50_ms, 4.5f);
  EXPECT_FLOAT_EQ(m.latency_p99_ms, 9.25f);
  EXPECT_FLOAT_EQ(m.latency_max_ms, 12.0f);
  EXPECT_FLOAT_EQ(m.cpu_percent, 55.0f);
  EXPECT_EQ(m.state, health_t::DEGRADED);
  EXPECT_EQ(m.message, "cam2: 3 frames late");
  EXPECT_FALSE(m.recording);
  const health_t d = roundtrip(m);
  EXPECT_EQ(d.message, m.message);
  EXPECT_EQ(d.camera_id[2], "cam3");
}

TEST(HealthToLcm, TruncatesCamerasStagesAndStrings) {
  HealthSnapshot h = make_health(11, 13, kT0);
  h.message = std::string(3000, 'm');
  h.cameras[0].id = std::string(200, 'i');
  health_t m{};
  to_lcm(h, &m);
  EXPECT_EQ(m.num_cameras, health_t::MAX_CAMERAS);
  EXPECT_EQ(m.num_stages, health_t::MAX_STAGES);
  EXPECT_EQ(m.camera_id[7], "cam8");
  EXPECT_EQ(m.stage_name[7], "stage7");
  EXPECT_EQ(m.camera_id[0].size(), kLcmMaxIdLength);
  EXPECT_EQ(m.message.size(), kLcmMaxMessageLength);
  EXPECT_LT(encode(m).size(), 65000u);
  // Fewer next time: the unused entries are cleared.
  to_lcm(make_health(1, 0, kT0), &m);
  EXPECT_EQ(m.num_cameras, 1);
  EXPECT_EQ(m.camera_id[1], "");
  EXPECT_EQ(m.frames[1], 0);
  EXPECT_EQ(m.stage_name[0], "");
}

// --- listen figures ---

pose_t pose_msg(int64_t seq, int64_t utime, int32_t latency_us, int8_t status = pose_t::OK) {
  pose_t m{};
  m.seq = seq;
  m.utime = utime;
  m.status = status;
  m.latency_us = latency_us;
  m.orientation[0] = 1.0;
  return m;
}

TEST(LatencyHistogram, PercentilesAndMax) {
  LatencyHistogram h;
  EXPECT_EQ(h.percentile_us(0.5), 0.0);
  for (int v = 1; v <= 100; ++v) h.add(v * 100);  // 0.1 .. 10 ms
  EXPECT_EQ(h.count(), 100);
  EXPECT_EQ(h.percentile_us(0.50), 5000.0);
  EXPECT_EQ(h.percentile_us(0.99), 9900.0);
  EXPECT_EQ(h.percentile_us(1.0), 10000.0);
  EXPECT_EQ(h.max_us(), 10000);
  h.add(123'456);  // 100 us bins above 100 ms; max stays exact
  EXPECT_EQ(h.max_us(), 123'456);
  EXPECT_EQ(h.percentile_us(1.0), 123'400.0);
  h.add(50'000'000);  // beyond 10 s: the overflow bin
  EXPECT_EQ(h.percentile_us(1.0), 10'000'000.0);
  EXPECT_EQ(h.max_us(), 50'000'000);
  h.clear();
  h.add(-50);  // a publisher clock behind: counts at 0
  EXPECT_EQ(h.percentile_us(0.5), 0.0);
  EXPECT_EQ(h.max_us(), -50);
}

TEST(ListenStats, CountsRateGapsAndLatency) {
  ListenStats st;
  const int64_t u0 = kT0 / 1000;
  int64_t seq = 100, u = u0;
  auto feed = [&](int n) {
    for (int i = 0; i < n; ++i) {
      const int8_t status = seq % 10 == 3   ? pose_t::DEGRADED
                            : seq % 17 == 0 ? pose_t::INVALID
                                            : pose_t::OK;
      st.add_pose(pose_msg(seq, u, static_cast<int32_t>(1000 + (seq % 100) * 10), status));
      ++seq;
      u += 10'000;
    }
  };
  feed(50);
  seq += 5;  // a seq gap: 5 poses lost, their instants too
  u += 5 * 10'000;
  feed(50);
  u += 20'000;  // a utime step of 3 periods with consecutive seq (instants never paired)
  feed(50);
  u += 4'000;  // 1.4 periods: not a gap
  feed(50);
  const ListenSummary s = st.summary();
  EXPECT_EQ(s.poses, 200);
  EXPECT_EQ(s.ok + s.degraded + s.invalid, 200);
  EXPECT_GT(s.degraded, 0);
  EXPECT_GT(s.invalid, 0);
  EXPECT_EQ(s.gaps, 2);
  EXPECT_EQ(s.missing, 5);
  const double span_s = static_cast<double>(s.last_utime - s.first_utime) / 1e6;
  EXPECT_NEAR(span_s, (199 + 5 + 2) * 0.01 + 0.004, 1e-12);
  EXPECT_NEAR(s.rate_hz, 199.0 / span_s, 1e-9);
  // latency_us = 1000 + (seq % 100) * 10 over seq 100..304 without 150..154.
  EXPECT_EQ(s.latency_max_ms, 1.99);
  EXPECT_GT(s.latency_p50_ms, 1.3);
  EXPECT_LT(s.latency_p50_ms, 1.7);
  EXPECT_GE(s.latency_p99_ms, 1.97);
  EXPECT_EQ(s.last.seq, seq - 1);
  EXPECT_EQ(s.truth_matched, 0);
  EXPECT_EQ(s.errors.samples, 0);
}

// Poses of instants before the first truth heard cannot be matched, and are counted as such;
// those after it are not, whether they come before or after their truth.
TEST(ListenStats, PosesBeforeTheFirstTruthAreCounted) {
  ListenStats st;
  const int64_t period_ns = 10'000'000;
  auto pose_at = [&](int64_t k) { return pose_msg(k, (kT0 + k * period_ns) / 1000, 2000); };
  // The listener subscribed during instant 4: the poses of 0..3 come (late), no truth of them.
  for (int64_t k = 0; k < 4; ++k) st.add_pose(pose_at(k));
  EXPECT_EQ(st.summary().poses_before_truth, 4);  // no truth yet: all of them
  for (int64_t k = 4; k < 10; ++k) {
    st.add_truth(make_truth(k, kT0 + k * period_ns));
    st.add_pose(pose_at(k));
  }
  st.add_pose(pose_at(10));  // before its truth
  st.add_truth(make_truth(10, kT0 + 10 * period_ns));
  st.add_pose(pose_at(2));  // a very late pose of an instant before the first truth
  const ListenSummary s = st.summary();
  EXPECT_EQ(s.poses, 12);
  EXPECT_EQ(s.poses_before_truth, 5);
  EXPECT_EQ(s.truth_matched, 7);
}

TEST(ListenStats, IntervalsRateFromUtime) {
  ListenStats st;
  int64_t u = kT0 / 1000;
  for (int i = 0; i < 100; ++i, u += 10'000) st.add_pose(pose_msg(i, u, 2000));
  ListenInterval a = st.take_interval();
  EXPECT_EQ(a.poses, 100);
  EXPECT_NEAR(a.rate_hz, 100.0, 1e-9);
  EXPECT_EQ(a.latency_p50_ms, 2.0);
  // The next interval is anchored on the last pose of this one: 50 poses over 0.5 s.
  for (int i = 100; i < 150; ++i, u += 10'000) st.add_pose(pose_msg(i, u, 3000));
  ListenInterval b = st.take_interval();
  EXPECT_EQ(b.poses, 50);
  EXPECT_NEAR(b.rate_hz, 100.0, 1e-9);
  EXPECT_EQ(b.latency_p99_ms, 3.0);
  ListenInterval c = st.take_interval();
  EXPECT_EQ(c.poses, 0);
  EXPECT_EQ(c.rate_hz, 0.0);
}

// Moves utime on past the pairing window with two truths: the poses still without a truth are
// dropped and counted.
void expire_pending(ListenStats* st) {
  for (int64_t k = 300; k < 302; ++k)
    st->add_truth(make_truth(k, kT0 + k * 10'000'000 + 6'000'000'000));
}

TEST(ListenStats, TruthPairingGivesTheInjectedErrors) {
  const Rig rig = testing::make_rig();
  ListenStats st;
  ErrorAccumulator expected;
  int64_t ok = 0;
  double nees = 0;
  for (int64_t k = 0; k < 300; ++k) {
    const int64_t t_ns = kT0 + k * 10'000'000 + 2'500'123;  // not on a microsecond
    const PoseOutput p = make_pose(k, k, t_ns);
    pose_t m{};
    to_lcm(p, rig, t_ns + 3'000'000, &m);
    const truth_t t = make_truth(k, t_ns);
    // Either order of arrival pairs; instants 200..209 have no truth.
    if (k >= 200 && k < 210) {
      st.add_pose(m);
    } else if (k % 3 == 0) {
      st.add_pose(m);
      st.add_truth(t);
    } else {
      st.add_truth(t);
      st.add_pose(m);
    }
    if (p.status != PoseStatus::kOk || (k >= 200 && k < 210)) continue;
    ++ok;
    expected.add(testing::injected_error(k));
    // The pose NEES against make_pose's diagonal covariance, from the poses themselves.
    const Rigid3 est = p.ground_from_body, tru = testing::truth_pose(k);
    Vec6 d;
    d << log_so3(est.rotation * tru.rotation.transpose()), est.translation - tru.translation;
    for (int i = 0; i < 6; ++i) nees += d[i] * d[i] / p.covariance[static_cast<size_t>(7 * i)];
    // The message errors are montecarlo's pose_error of the same poses.
    const ErrorVector e = pose_error(m, t);
    const ErrorVector e_study = pose_error(p.ground_from_body, testing::truth_pose(k));
    for (int i = 0; i < kNumErrorKeys; ++i) {
      EXPECT_NEAR(e[static_cast<size_t>(i)], testing::injected_error(k)[static_cast<size_t>(i)],
                  1e-10)
          << kErrorKeyNames[static_cast<size_t>(i)] << " k=" << k;
      EXPECT_NEAR(e[static_cast<size_t>(i)], e_study[static_cast<size_t>(i)], 1e-10);
    }
  }
  expire_pending(&st);
  const ListenSummary s = st.summary();
  EXPECT_EQ(s.truths, 292);
  EXPECT_EQ(s.truth_matched, 290);
  EXPECT_EQ(s.truth_unmatched, 10);
  EXPECT_EQ(s.errors.samples, ok);
  testing::expect_error_stats_near(s.errors, expected.stats(), 1e-10);
  EXPECT_EQ(s.pose_nees_samples, ok);
  EXPECT_NEAR(s.pose_nees, nees / static_cast<double>(ok), 1e-9 * s.pose_nees);
  // The injected errors' own figures, computed by hand for one key: x_mm = 0.1 (k % 11 - 5).
  EXPECT_NEAR(s.errors.max[kXmm], 0.5, 1e-10);
  EXPECT_NEAR(s.errors.max[kGammaDeg], 0.01, 1e-10);
}

// The rates' errors of the matched OK poses against the truth's rates: per axis RMS and mean, and
// the NEES against the poses' rates_covariance blocks, by hand from the injected errors.
TEST(ListenStats, TruthPairingGivesTheRatesErrors) {
  const Rig rig = testing::make_rig();
  ListenStats st;
  Vec6 sum = Vec6::Zero(), sq = Vec6::Zero();
  double w_nees = 0, v_nees = 0;
  int n = 0;
  const Vec6 var = testing::rates_covariance().diagonal();
  for (int64_t k = 0; k < 200; ++k) {
    const int64_t t_ns = kT0 + k * 10'000'000;
    PoseOutput p = make_pose(k, k, t_ns);
    if (k % 10 == 3) p.rates = {};  // no rates (a filter restart): not compared
    pose_t m{};
    to_lcm(p, rig, t_ns + 3'000'000, &m);
    st.add_pose(m);
    st.add_truth(make_truth(k, t_ns));
    if (p.status != PoseStatus::kOk || !p.rates.valid) continue;
    const Vec6 e = testing::injected_rate_error(k);
    sum += e;
    sq += e.cwiseProduct(e);
    w_nees += (e.head<3>().cwiseProduct(e.head<3>()).cwiseQuotient(var.head<3>())).sum();
    v_nees += (e.tail<3>().cwiseProduct(e.tail<3>()).cwiseQuotient(var.tail<3>())).sum();
    ++n;
  }
  const RateErrors r = st.summary().rate_errors;
  ASSERT_EQ(r.samples, n);
  EXPECT_EQ(r.angular_nees_samples, n);
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<size_t>(i);
    EXPECT_NEAR(r.angular_rms_deg_s[k], rad_to_deg(std::sqrt(sq[i] / n)), 1e-9) << i;
    EXPECT_NEAR(r.angular_mean_deg_s[k], rad_to_deg(sum[i] / n), 1e-9) << i;
    EXPECT_NEAR(r.linear_rms_mm_s[k], std::sqrt(sq[3 + i] / n), 1e-9) << i;
    EXPECT_NEAR(r.linear_mean_mm_s[k], sum[3 + i] / n, 1e-9) << i;
  }
  EXPECT_NEAR(r.angular_nees, w_nees / n, 1e-9);
  EXPECT_NEAR(r.linear_nees, v_nees / n, 1e-9);
  // y is 2e-3 rad/s off at every pose: its RMS and mean are that, in deg/s.
  EXPECT_NEAR(r.angular_rms_deg_s[1], rad_to_deg(2e-3), 1e-12);
}

// The extrapolation figures: exact poses of a constant-rate rotation with their rates, so that
// the PoseBuffer's attitude 10 ms past each pose is exact and holding the pose is off by the
// rotation over 10 ms. Truths arrive both before and after the poses they judge.
TEST(ListenStats, ExtrapolationTenMillisecondsPastEachPose) {
  ListenStats st;
  const Vec3 w(0.05, -0.1, 0.2);  // rad/s, body
  const Mat3 r0 = exp_so3(Vec3(0.2, -0.1, 0.3));
  const auto attitude = [&](int64_t k) -> Mat3 { return r0 * exp_so3(w * (0.01 * k)); };
  const auto quat = [](const Mat3& r, double* out) {
    const Quat q(r);
    out[0] = q.w(), out[1] = q.x(), out[2] = q.y(), out[3] = q.z();
  };
  for (int64_t k = 0; k < 100; ++k) {
    pose_t m{};
    m.utime = kT0 / 1000 + k * 10'000;
    m.seq = k;
    m.status = pose_t::OK;
    quat(attitude(k), m.orientation);
    for (int i = 0; i < 3; ++i) {
      m.angular_velocity[i] = w[i];
      m.velocity_mm_s[i] = 0.0;
    }
    const truth_t t =
        truth_message(k, m.utime * 1000, Rigid3{attitude(k), Vec3::Zero()}, w, Vec3::Zero());
    if (k % 2 == 0) {
      st.add_pose(m);
      st.add_truth(t);
    } else {
      st.add_truth(t);
      st.add_pose(m);
    }
  }
  const ExtrapolationErrors x = st.summary().extrapolation;
  EXPECT_EQ(x.horizon_ms, 10.0);
  EXPECT_EQ(x.samples, 99);  // the last pose's instant has no truth
  EXPECT_EQ(x.ok_answers, 99);
  EXPECT_LE(x.extrapolated_p99_deg, 2e-6);
  EXPECT_LE(x.pose_p99_deg, 2e-6);
  // 0.13 deg lies in the histogram's 1e-4 deg bins: the p99 is its bin's lower edge.
  EXPECT_LE(x.held_p99_deg, rad_to_deg(w.norm() * 0.01));
  EXPECT_GT(x.held_p99_deg, rad_to_deg(w.norm() * 0.01) - 1e-4);
}

// The poses' times are the cameras' clocks mapped to the host's, the truths' the simulator's:
// they pair by nearest utime within truth_tolerance_us, and the differences are reported.
TEST(ListenStats, TruthPairsByNearestTimeAndTheTimeErrorIsReported) {
  const Rig rig = testing::make_rig();
  ListenOptions o;
  o.truth_tolerance_us = 2'000;
  ListenStats st(o);
  for (int64_t k = 0; k < 200; ++k) {
    const int64_t truth_ns = kT0 + k * 10'000'000;
    // Off by 0..99 us, either way; instants 150..159 3 ms off (beyond the tolerance).
    const int64_t off_us = (k >= 150 && k < 160) ? 3'000 : (k % 2 == 0 ? 1 : -1) * (k % 100);
    pose_t m{};
    to_lcm(make_pose(k, k, truth_ns + off_us * 1000), rig, truth_ns + 4'000'000, &m);
    if (k % 2 == 0) {
      st.add_pose(m);
      st.add_truth(make_truth(k, truth_ns));
    } else {
      st.add_truth(make_truth(k, truth_ns));
      st.add_pose(m);
    }
  }
  expire_pending(&st);
  const ListenSummary s = st.summary();
  EXPECT_EQ(s.truth_matched, 190);
  EXPECT_EQ(s.truth_unmatched, 10);
  // |off| of the 190 pairs: 0..49 and 60..99 us twice (k and k + 100), 50..59 once (150..159
  // did not pair): the 95th of them is 47.
  EXPECT_EQ(s.time_error_max_us, 99);
  EXPECT_NEAR(s.time_error_p50_us, 47, 1);
  EXPECT_NEAR(s.time_error_p99_us, 98, 1);
}

TEST(ListenStats, ErrorStatsMatchTheStudysDefinition) {
  // max |e|, RMS, mean and the sample std (n - 1), as montecarlo's ErrorStats.
  ErrorAccumulator a;
  a.add({1, 0, 0, 2, 0, 0});
  a.add({-3, 0, 0, 4, 0, 0});
  a.add({2, 0, 0, 6, 0, 0});
  const ErrorStats s = a.stats();
  EXPECT_EQ(s.samples, 3);
  EXPECT_DOUBLE_EQ(s.max[0], 3.0);
  EXPECT_DOUBLE_EQ(s.mean[0], 0.0);
  EXPECT_DOUBLE_EQ(s.rms[0], std::sqrt(14.0 / 3.0));
  EXPECT_DOUBLE_EQ(s.std[0], std::sqrt(14.0 / 2.0));
  EXPECT_DOUBLE_EQ(s.mean[3], 4.0);
  EXPECT_DOUBLE_EQ(s.std[3], 2.0);
}

TEST(ListenStats, EulerErrorsWrapAtPlusMinus180) {
  pose_t p = pose_msg(1, 10, 0);
  truth_t t{};
  t.utime = 10;
  p.euler_deg[0] = 179.9;
  t.euler_deg[0] = -179.9;
  p.euler_deg[2] = -179.95;
  t.euler_deg[2] = 179.95;
  const ErrorVector e = pose_error(p, t);
  EXPECT_NEAR(e[kAlphaDeg], -0.2, 1e-9);
  EXPECT_NEAR(e[kGammaDeg], 0.1, 1e-9);
  EXPECT_EQ(e[kBetaDeg], 0.0);
}

TEST(ListenStats, HealthMessages) {
  ListenStats st;
  health_t m{};
  to_lcm(make_health(2, 1, kT0), &m);
  st.add_health(m);
  st.add_health(m);
  const ListenSummary s = st.summary();
  EXPECT_EQ(s.health_messages, 2);
  EXPECT_EQ(s.health_state, health_t::DEGRADED);
  EXPECT_EQ(s.health_message, "cam2: 3 frames late");
}

// Sources past the first kMaxSources are counted once each, however many messages they send.
TEST(ListenStats, SourcesBeyondTheListAreCountedOnceEach) {
  ListenStats st;
  health_t m{};
  to_lcm(make_health(2, 1, kT0), &m);
  const size_t n = ListenSummary::kMaxSources + 4;
  for (int round = 0; round < 3; ++round)
    for (size_t i = 0; i < n; ++i) {
      m.source_id = "VEHICLE-" + std::to_string(i);
      st.add_health(m);
    }
  const ListenSummary s = st.summary();
  EXPECT_EQ(s.sources.size(), ListenSummary::kMaxSources);
  EXPECT_EQ(s.sources_beyond, 4);
  EXPECT_EQ(s.health_messages, static_cast<int64_t>(3 * n));
}

}  // namespace
}  // namespace planepose
