// Synthetic pipeline outputs for the lcmio tests: a smooth truth motion, poses with known
// injected errors, spots and health snapshots.
#pragma once

#include <time.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "planepose/lcmio.hpp"
#include "planepose/trajectory.hpp"
#include "support/rigs.hpp"

namespace planepose::testing {

inline int64_t now_realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Truth of instant k: Euler angles (deg) and position (mm) of a slow motion.
struct TruthState {
  double euler_deg[3];
  Vec3 position_mm;
};
inline TruthState truth_state(int64_t k) {
  const double t = static_cast<double>(k) * 0.01;
  return {{3.0 * std::sin(0.7 * t), -2.0 * std::sin(0.5 * t + 0.3), 1.5 * std::cos(0.9 * t)},
          Vec3(100.0 * std::sin(0.4 * t), 20.0 * t, -50.0 * std::cos(0.3 * t))};
}

inline Rigid3 rigid_from_euler_deg(const double (&e)[3], const Vec3& p) {
  Rigid3 r;
  r.rotation = rotation_from_euler({deg_to_rad(e[0]), deg_to_rad(e[1]), deg_to_rad(e[2]), false});
  r.translation = p;
  return r;
}

inline Rigid3 truth_pose(int64_t k) {
  const TruthState s = truth_state(k);
  return rigid_from_euler_deg(s.euler_deg, s.position_mm);
}

// The error injected into the pose of instant k: Euler offsets (deg), then position (mm), in the
// order of kErrorKeyNames.
inline ErrorVector injected_error(int64_t k) {
  return {0.01 * static_cast<double>(k % 7 - 3),  0.02 * static_cast<double>(k % 5 - 2),
          -0.005 * static_cast<double>(k % 3),    0.1 * static_cast<double>(k % 11 - 5),
          -0.25 * static_cast<double>(k % 4 - 1), 0.05 * static_cast<double>(k % 9 - 4)};
}

inline Rigid3 estimated_pose(int64_t k) {
  const TruthState s = truth_state(k);
  const ErrorVector e = injected_error(k);
  const double euler[3] = {s.euler_deg[0] + e[0], s.euler_deg[1] + e[1], s.euler_deg[2] + e[2]};
  return rigid_from_euler_deg(euler, s.position_mm + Vec3(e[3], e[4], e[5]));
}

// The status the tests give instant k: every 50th DEGRADED, every 70th INVALID.
inline PoseStatus status_of(int64_t k) {
  if (k % 70 == 69) return PoseStatus::kInvalid;
  if (k % 50 == 49) return PoseStatus::kDegraded;
  return PoseStatus::kOk;
}

inline Spot make_spot(double u, double v) {
  Spot s;
  s.pixel = Vec2(u, v);
  s.sigma_u_px = 0.05;
  s.sigma_v_px = 0.06;
  s.flux_dn = 1234.5;
  s.peak_dn = 180.0;
  return s;
}

// The rates of instant k's truth, and the error and covariance the poses' rates carry.
inline BodyRates truth_rates(int64_t k) {
  return {Vec3(0.1, -0.2, 0.01 * static_cast<double>(k % 7)),
          Vec3(3.0, 0.5 * static_cast<double>(k % 5), -1.0)};
}
inline Vec6 injected_rate_error(int64_t k) {
  Vec6 e;
  e << 1e-3 * static_cast<double>(k % 3 - 1), 2e-3, 0.0, 0.1, -0.2 * static_cast<double>(k % 2),
      0.05;
  return e;
}
inline Mat6 rates_covariance() {
  Vec6 d;
  d << 4e-6, 4e-6, 1e-6, 0.01, 0.04, 0.0025;
  return d.asDiagonal();
}

// A pose of instant k at mid-exposure t_ns, with n spots on camera 0 (labelled) and camera 1
// absent on odd instants.
inline PoseOutput make_pose(int64_t seq, int64_t k, int64_t t_ns, int spots_per_camera = 16) {
  PoseOutput p;
  p.seq = seq;
  p.t_ns = t_ns;
  p.status = status_of(k);
  p.reason = p.status == PoseStatus::kOk         ? PoseReason::kNone
             : p.status == PoseStatus::kDegraded ? PoseReason::kSingleCenter
                                                 : PoseReason::kTooFewSpots;
  p.ground_from_body = estimated_pose(k);
  for (int i = 0; i < 6; ++i) p.covariance[static_cast<size_t>(i * 7)] = 1e-6 * (i + 1);
  p.rms_px = 0.12;
  p.spots_used = spots_per_camera * 2;
  p.spots_expected = 16;
  p.solver = SolverMethod::kPm;
  p.association = AssociationStatus::kTracked;
  p.host_received_ns = t_ns + 7'000'000;
  p.rates.valid = true;
  p.rates.angular_velocity_in_body =
      truth_rates(k).angular_velocity_in_body + injected_rate_error(k).head<3>();
  p.rates.velocity_in_ground = truth_rates(k).velocity_in_ground + injected_rate_error(k).tail<3>();
  p.rates.covariance = rates_covariance();
  p.cameras.resize(2);
  for (int c = 0; c < 2; ++c) {
    CameraSpots& cs = p.cameras[static_cast<size_t>(c)];
    cs.info.camera = c;
    cs.info.timestamp_ns = t_ns - 2'500'000;
    cs.info.exposure_ns = 5'000'000;
    cs.present = c == 0 || k % 2 == 0;
    for (int i = 0; i < spots_per_camera; ++i) {
      cs.spots.push_back(make_spot(100.0 + i, 200.0 + 2 * i));
      SpotLabel l;
      if (i % 5 != 4) l = {i % 2, (i / 2) % 4, i % 3 == 0 ? -1 : +1};
      cs.labels.push_back(l);
    }
    cs.rejected = 3;
  }
  return p;
}

inline truth_t make_truth(int64_t k, int64_t mid_exposure_ns) {
  // As `planepose sim` fills it (apps/planepose/cmd_sim.cpp).
  const BodyRates r = truth_rates(k);
  return truth_message(k, mid_exposure_ns, truth_pose(k), r.angular_velocity_in_body,
                       r.velocity_in_ground);
}

inline HealthSnapshot make_health(int cameras, int stages, int64_t t_ns) {
  HealthSnapshot h;
  h.t_ns = t_ns;
  for (int c = 0; c < cameras; ++c) {
    CameraHealth ch;
    ch.id = "cam" + std::to_string(c + 1);
    ch.connected = c % 2 == 0;
    ch.frames = 1000 + c;
    ch.incomplete = 1;
    ch.timeouts = 2;
    ch.other_failures = 3;
    ch.underruns = 4;
    ch.queue_drops = 5 + c;
    ch.missed_triggers = 8 + c;
    ch.missing_packets = 60 + c;
    ch.resend_requests = 70 + c;
    ch.reconnects = c;
    h.cameras.push_back(ch);
  }
  for (int s = 0; s < stages; ++s) h.stages.push_back({"stage" + std::to_string(s), s, 10 * s});
  h.latency_p50_ms = 4.5;
  h.latency_p99_ms = 9.25;
  h.latency_max_ms = 12.0;
  h.cpu_percent = 55.0;
  h.state = HealthState::kDegraded;
  h.message = "cam2: 3 frames late";
  return h;
}

}  // namespace planepose::testing
