// Sample messages for the LCM type tests: every field set to a distinct, recognisable value,
// every fixed-size array filled to its capacity, strings at their documented maximum length.
#pragma once

#include <cstdint>
#include <string>

#include "planepose/frame_t.hpp"
#include "planepose/health_t.hpp"
#include "planepose/pose_t.hpp"
#include "planepose/record_config_t.hpp"
#include "planepose/record_format_t.hpp"
#include "planepose/record_gap_t.hpp"
#include "planepose/rig_t.hpp"
#include "planepose/spots_t.hpp"
#include "planepose/truth_t.hpp"

namespace planepose::lcm_samples {

// Longest strings the publishers may send (documented in lcm_types/*.lcm).
inline constexpr std::size_t kMaxIdChars = 64;
inline constexpr std::size_t kMaxMessageChars = 1024;

// Recognisable utime shared by all samples (2021-01-01T00:00:00Z plus a fraction).
inline constexpr int64_t kUtime = 1609459200123456;

// n printable ASCII characters from `first` on, wrapping within '!'..'~': LCM strings are UTF-8,
// and a decoder (Python's) may replace bytes that are not.
inline std::string filled(char first, std::size_t n) {
  std::string s(n, ' ');
  for (std::size_t i = 0; i < n; ++i)
    s[i] = static_cast<char>('!' + (static_cast<std::size_t>(first - '!') + i % 26) % 94);
  return s;
}

inline pose_t make_pose() {
  pose_t m{};
  m.utime = kUtime;
  m.seq = 123456789012LL;
  m.status = pose_t::DEGRADED;
  m.reason = pose_t::SINGLE_CENTER;
  for (int i = 0; i < 3; ++i) m.position_mm[i] = 3000.25 + 1000.5 * i;
  m.orientation[0] = 0.5;
  m.orientation[1] = -0.5;
  m.orientation[2] = 0.5;
  m.orientation[3] = -0.5;
  for (int i = 0; i < 3; ++i) m.euler_deg[i] = -10.125 + 7.0 * i;
  m.euler_singular = 1;
  for (int i = 0; i < 36; ++i) m.covariance[i] = 1e-6 * (i + 1) * ((i % 7 == 0) ? 1.0 : -0.25);
  m.rms_px = 0.0625;
  m.spots_used = 15;
  m.spots_expected = 16;
  m.latency_us = 1850;
  m.host_received_utime = kUtime + 1200;
  m.published_utime = kUtime + 1850;
  m.solver = pose_t::ML;
  m.time_source = pose_t::TIME_LATCH;
  m.time_uncertainty_us = 12.5f;
  return m;
}

inline spots_t make_spots() {
  spots_t m{};
  m.utime = kUtime;
  m.seq = 987654321LL;
  m.camera_id = filled('a', kMaxIdChars);
  m.frame_timestamp_ns = kUtime * 1000 + 789;
  m.num_spots = spots_t::MAX_SPOTS;
  for (int i = 0; i < spots_t::MAX_SPOTS; ++i) {
    m.u[i] = 12.5 + 19.75 * i;
    m.v[i] = 1000.0 - 15.125 * i;
    m.sigma_u[i] = 0.01f * static_cast<float>(i + 1);
    m.sigma_v[i] = 0.02f * static_cast<float>(i + 1);
    m.flux[i] = 2000.0f + static_cast<float>(i);
    m.peak[i] = 200.0f - static_cast<float>(i);
    m.saturated[i] = static_cast<int8_t>(i % 2);
    m.disk[i] = static_cast<int8_t>(i % 3 - 1);
    m.beam[i] = static_cast<int8_t>(i % 5 - 1);
    m.end[i] = static_cast<int8_t>(i % 2 == 0 ? -1 : 1);
  }
  m.num_rejected = 7;
  return m;
}

inline health_t make_health() {
  health_t m{};
  m.utime = kUtime;
  m.num_cameras = health_t::MAX_CAMERAS;
  for (int i = 0; i < health_t::MAX_CAMERAS; ++i) {
    m.camera_id[i] = filled(static_cast<char>('A' + i), kMaxIdChars);
    m.frames[i] = 1000000LL + i;
    m.drops[i] = 100LL + i;
    m.incomplete[i] = 10LL + i;
    m.timeout[i] = 20LL + i;
    m.missing_packets[i] = 3000LL + i;
    m.resend_requests[i] = 4000LL + i;
    m.underruns[i] = 50LL + i;
    m.missed_triggers[i] = 55LL + i;
    m.reconnects[i] = 2 + i;
    m.connected[i] = static_cast<int8_t>(i % 2 == 0);
    m.clock_state[i] = static_cast<int8_t>(i % 6);
    m.clock_offset_s[i] = 1234.5 + 0.25 * i;
    m.clock_drift_ppm[i] = -42.5f + static_cast<float>(i);
    m.clock_uncertainty_us[i] = 7.25f + static_cast<float>(i);
    m.clock_sync_utime[i] = kUtime - 100000LL * i;
  }
  m.num_stages = health_t::MAX_STAGES;
  for (int i = 0; i < health_t::MAX_STAGES; ++i) {
    m.stage_name[i] = filled(static_cast<char>('a' + i), kMaxIdChars);
    m.queue_depth[i] = 30 + i;
    m.stage_drops[i] = 600LL + i;
  }
  m.latency_p50_ms = 1.5f;
  m.latency_p99_ms = 4.25f;
  m.latency_max_ms = 9.75f;
  m.cpu_percent = 87.5f;
  m.recording = 1;
  m.recording_bytes = 5000000000LL;
  m.recording_dropped_frames = 3;
  m.state = health_t::DEGRADED;
  m.message = filled('m', kMaxMessageChars);
  m.source_id = filled('s', 32);
  m.version = filled('v', kMaxIdChars);
  return m;
}

inline rig_t make_rig() {
  rig_t m{};
  m.utime = kUtime;
  m.source_id = filled('s', 32);
  m.version = filled('v', kMaxIdChars);
  m.config_hash = "0123456789abcdef";
  m.rate_hz = 100.0;
  m.has_site = 1;
  for (int i = 0; i < 4; ++i) {
    m.site_from_world_rotation[i] = 0.5 * (i % 2 ? -1 : 1);
    m.world_from_ground_rotation[i] = i == 0 ? 1.0 : 0.0;
  }
  for (int i = 0; i < 3; ++i) {
    m.site_from_world_translation_mm[i] = -1000.5 + 10.0 * i;
    m.world_from_ground_translation_mm[i] = 3000.0 - 500.0 * i;
  }
  m.north_azimuth_deg = 20.125;
  m.num_walls = rig_t::MAX_WALLS;
  for (int w = 0; w < rig_t::MAX_WALLS; ++w) {
    m.wall_id[w] = filled(static_cast<char>('a' + w), kMaxIdChars);
    for (int i = 0; i < 4; ++i) m.world_from_wall_rotation[w][i] = i == w % 4 ? 1.0 : 0.0;
    for (int i = 0; i < 3; ++i) m.world_from_wall_translation_mm[w][i] = 100.0 * w + i;
  }
  m.num_cameras = rig_t::MAX_CAMERAS;
  for (int c = 0; c < rig_t::MAX_CAMERAS; ++c) {
    m.camera_id[c] = filled(static_cast<char>('A' + c), kMaxIdChars);
    m.camera_wall[c] = static_cast<int8_t>(c % rig_t::MAX_WALLS);
    m.camera_time_source[c] = c % 2 ? "host" : "latch";
  }
  m.num_targets = rig_t::MAX_TARGETS;
  for (int t = 0; t < rig_t::MAX_TARGETS; ++t)
    m.target_id[t] = filled(static_cast<char>('0' + t), kMaxIdChars);
  return m;
}

inline truth_t make_truth() {
  truth_t m{};
  m.utime = kUtime;
  m.seq = 42;
  m.timestamp_ns = kUtime * 1000 + 500;
  for (int i = 0; i < 3; ++i) m.position_mm[i] = -1.5 + 2500.0 * i;
  m.orientation[0] = 0.9238795325112867;
  m.orientation[1] = 0.0;
  m.orientation[2] = 0.3826834323650898;
  m.orientation[3] = 0.0;
  m.euler_deg[0] = 0.0;
  m.euler_deg[1] = 45.0;
  m.euler_deg[2] = 0.0;
  return m;
}

// The recording's own types (lcm_types/frame_t.lcm, record_*.lcm): a small frame, a config
// text and a gap of two cameras.
inline frame_t make_frame() {
  frame_t m{};
  m.utime = kUtime;
  m.camera = 1;
  m.camera_id = filled('a', kMaxIdChars);
  m.timestamp_ns = kUtime * 1000 + 500;
  m.exposure_ns = 5'000'000;
  m.host_complete_ns = kUtime * 1000 + 7'000'000;
  m.frame_id = 65401;
  m.pixel_format = frame_t::MONO16;
  m.width = 4;
  m.height = 3;
  m.stride = 8;
  m.windows_instant_ns = m.timestamp_ns - 10'000'000;
  m.instant_cameras = 3;
  m.time_source = 1;  // pose_t::TIME_LATCH
  m.time_sigma_us = 8.5f;
  m.data_size = m.stride * m.height;
  for (int i = 0; i < m.data_size; ++i) m.data.push_back(static_cast<uint8_t>(i * 7));
  m.checksum = 0x0123456789abcdef;
  return m;
}

inline record_config_t make_record_config() {
  record_config_t m{};
  m.utime = kUtime;
  m.file_index = 2;
  m.yaml = "walls: []\n";
  m.source_text = "walls: []  # as written\n";
  m.checksum = 1;
  return m;
}

inline record_gap_t make_record_gap() {
  record_gap_t m{};
  m.utime = kUtime;
  m.num_cameras = 2;
  m.camera_id = {"cam1", "cam2"};
  m.dropped = {3, 0};
  m.checksum = 2;
  return m;
}

inline record_format_t make_record_format() {
  record_format_t m{};
  m.utime = kUtime;
  m.checksum_kind = record_format_t::CHECKSUM_XXH3_64;
  m.checksum = 3;
  return m;
}

}  // namespace planepose::lcm_samples
