// Pipeline outputs <-> planepose LCM types (pure).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include <xxhash.h>

#include "lcmio_internal.hpp"
#include "planepose/lcmio.hpp"

namespace planepose {

// The pipeline's codes are the messages' own, value for value (converted by a cast).
static_assert(static_cast<int8_t>(FrameTime::kUnknown) == pose_t::TIME_UNKNOWN);
static_assert(static_cast<int8_t>(FrameTime::kLatch) == pose_t::TIME_LATCH);
static_assert(static_cast<int8_t>(FrameTime::kHost) == pose_t::TIME_HOST);
static_assert(static_cast<int8_t>(FrameTime::kSimulated) == pose_t::TIME_SIMULATED);
static_assert(static_cast<int8_t>(FrameTime::kPtp) == pose_t::TIME_PTP);
static_assert(static_cast<int8_t>(PoseReason::kClockInDoubt) == pose_t::CLOCK_IN_DOUBT);
static_assert(static_cast<int8_t>(ClockState::kHost) == health_t::CLOCK_HOST);
static_assert(static_cast<int8_t>(ClockState::kUnsynced) == health_t::CLOCK_UNSYNCED);
static_assert(static_cast<int8_t>(ClockState::kSynced) == health_t::CLOCK_SYNCED);
static_assert(static_cast<int8_t>(ClockState::kInDoubt) == health_t::CLOCK_IN_DOUBT);
static_assert(static_cast<int8_t>(ClockState::kExact) == health_t::CLOCK_EXACT);
static_assert(static_cast<int8_t>(ClockState::kRecorded) == health_t::CLOCK_RECORDED);

namespace {

int64_t ns_to_us(int64_t ns) {
  return ns / 1000;
}

// Truncation toward zero to the message's int type, saturating.
template <class Int>
Int saturate(int64_t v) {
  return static_cast<Int>(
      std::clamp<int64_t>(v, std::numeric_limits<Int>::min(), std::numeric_limits<Int>::max()));
}

// The channel names planepose uses and accepts: upper case, as LCM's tools expect.
bool is_channel_name(const std::string& s) {
  if (s.empty() || !(s[0] >= 'A' && s[0] <= 'Z')) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  });
}

}  // namespace

namespace lcmio_detail {

void assign_truncated(std::string* out, const std::string& in, size_t max_bytes) {
  size_t n = std::min(in.size(), max_bytes);
  // Back up to a character boundary: never cut a UTF-8 sequence (continuation bytes 10xxxxxx).
  if (n < in.size())
    while (n > 0 && (static_cast<unsigned char>(in[n]) & 0xC0) == 0x80) --n;
  out->assign(in, 0, n);  // reuses out's capacity
}

}  // namespace lcmio_detail

const OptionSection<LcmOptions>& lcm_options_section() {
  using O = LcmOptions;
  static const OptionSection<O> section{
      "lcm",
      {
          option<O>("url", &O::url, any_value(),
                    "where the messages go; ttl=0: this machine only, ttl=1 reaches the local "
                    "network",
                    "LCM URL (`provider://...`)"),
          option<O>("pose_channel", &O::pose_channel, any_value(), "the poses (`pose_t`)",
                    "channel name"),
          option<O>("spots_channel", &O::spots_channel, any_value(),
                    "the detected spots (`spots_t`)", "channel name"),
          option<O>("health_channel", &O::health_channel, any_value(), "the health (`health_t`)",
                    "channel name"),
          option<O>("truth_channel", &O::truth_channel, any_value(),
                    "the ground truth (`truth_t`, from `sim` or a replayed recording)",
                    "channel name"),
          option<O>("rig_channel", &O::rig_channel, any_value(),
                    "the rig and the daemon (`rig_t`): at start-up and with every health message",
                    "channel name"),
          option<O>("source_id", &O::source_id, any_value(),
                    "names this daemon in every `pose_t` and `health_t` (`source_id`), so that "
                    "several daemons (vehicles) can share one network; empty when there is one",
                    "up to 32 of A-Z a-z 0-9 . _ -"),
      },
      [](const O& o) -> OptionError {
        // LCM URLs are provider://network?options (udpm://, file://, memq://).
        if (o.url.find("://") == std::string::npos)
          return {"url", "expected an LCM URL like udpm://239.255.76.67:7667?ttl=0, found '" +
                             o.url + "'"};
        const std::pair<const char*, const std::string*> channels[] = {
            {"pose_channel", &o.pose_channel},
            {"spots_channel", &o.spots_channel},
            {"health_channel", &o.health_channel},
            {"truth_channel", &o.truth_channel},
            {"rig_channel", &o.rig_channel}};
        if (o.source_id.size() > kLcmMaxSourceIdLength ||
            o.source_id.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                                          "0123456789._-") != std::string::npos)
          return {"source_id", "expected up to " + std::to_string(kLcmMaxSourceIdLength) +
                                   " of A-Z a-z 0-9 . _ - (or nothing), found '" + o.source_id +
                                   "'"};
        for (size_t i = 0; i < std::size(channels); ++i) {
          const std::string& c = *channels[i].second;
          if (!is_channel_name(c))
            return {channels[i].first,
                    "expected an upper-case channel name (A-Z, 0-9, _; starting with a letter), "
                    "found '" +
                        c + "'"};
          for (size_t j = 0; j < i; ++j)
            if (*channels[j].second == c)
              return {channels[i].first, "expected a channel of its own, found '" + c +
                                             "', which lcm." + channels[j].first + " uses already"};
        }
        return {};
      }};
  return section;
}

std::string LcmOptions::check() const {
  return check_options(lcm_options_section(), *this);
}

namespace {

// A pose as pose_t and truth_t carry it: position, orientation (w, x, y, z), Euler angles.
template <class Msg>
Euler write_pose(const Rigid3& g, Msg* out) {
  for (int i = 0; i < 3; ++i) out->position_mm[i] = g.translation[i];
  const Quat q = g.quaternion();
  out->orientation[0] = q.w();
  out->orientation[1] = q.x();
  out->orientation[2] = q.y();
  out->orientation[3] = q.z();
  const Euler e = euler_from_rotation(g.rotation);
  out->euler_deg[0] = rad_to_deg(e.pitch);
  out->euler_deg[1] = rad_to_deg(e.yaw);
  out->euler_deg[2] = rad_to_deg(e.roll);
  return e;
}

void write_no_pose(pose_t* out) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  std::fill(std::begin(out->position_mm), std::end(out->position_mm), nan);
  std::fill(std::begin(out->orientation), std::end(out->orientation), nan);
  std::fill(std::begin(out->euler_deg), std::end(out->euler_deg), nan);
  out->euler_singular = false;
}

// The rates as pose_t carries them: NaN and a zero covariance when there are none.
void write_rates(const RateEstimate& r, pose_t* out) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 3; ++i) {
    out->angular_velocity[i] = r.valid ? r.angular_velocity_in_body[i] : nan;
    out->velocity_mm_s[i] = r.valid ? r.velocity_in_ground[i] : nan;
  }
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) out->rates_covariance[6 * i + j] = r.valid ? r.covariance(i, j) : 0;
}

}  // namespace

truth_t truth_message(int64_t seq, int64_t mid_exposure_ns, const Rigid3& ground_from_body,
                      const Vec3& angular_velocity_in_body, const Vec3& velocity_in_ground) {
  truth_t m{};
  m.utime = ns_to_us(mid_exposure_ns);
  m.seq = seq;
  m.timestamp_ns = mid_exposure_ns;
  write_pose(ground_from_body, &m);
  for (int i = 0; i < 3; ++i) {
    m.angular_velocity[i] = angular_velocity_in_body[i];
    m.velocity_mm_s[i] = velocity_in_ground[i];
  }
  return m;
}

void to_lcm(const PoseOutput& pose, const Rig& rig, int64_t published_ns, pose_t* out) {
  out->utime = ns_to_us(pose.t_ns);
  out->seq = pose.seq;
  out->status = static_cast<int8_t>(pose.status);
  out->reason = static_cast<int8_t>(pose.reason);

  if (pose.status == PoseStatus::kInvalid) {
    // No pose: NaN in every pose field, so that a consumer who misses the status gets no number
    // to use (an identity pose at the origin would read as the vehicle jumping there).
    write_no_pose(out);
  } else {
    const Euler e = write_pose(pose.ground_from_body, out);
    out->euler_singular = e.singular || kPi / 2 - std::abs(e.yaw) <= kEulerSingularTolerance;
  }

  // Already in pose_t's frame: the pipeline converts ML's world-frame covariance to the ground
  // frame of ground_from_body (covariance_in_ground, solver.hpp), rotation rad then mm.
  // None for an INVALID pose: zeros, as for every pose without one (docs/lcm.md).
  for (int i = 0; i < 36; ++i)
    out->covariance[i] =
        pose.status == PoseStatus::kInvalid ? 0.0 : pose.covariance[static_cast<size_t>(i)];
  write_rates(pose.status == PoseStatus::kInvalid ? RateEstimate{} : pose.rates, out);
  out->rms_px = pose.rms_px;
  out->spots_used = saturate<int16_t>(pose.spots_used);
  out->spots_expected =
      saturate<int16_t>(pose.spots_expected > 0 ? pose.spots_expected : rig.spots_expected());

  out->published_utime = ns_to_us(published_ns);
  out->latency_us = saturate<int32_t>(out->published_utime - out->utime);
  out->host_received_utime = ns_to_us(pose.host_received_ns);
  out->solver = pose.solver == SolverMethod::kMl ? pose_t::ML : pose_t::PM;
  out->time_source = static_cast<int8_t>(pose.time);  // FrameTime is pose_t's TIME_* codes
  out->time_uncertainty_us = static_cast<float>(pose.time_sigma_ns * 1e-3);
}

void to_lcm(const CameraSpots& spots, int64_t seq, int64_t t_ns, const std::string& camera_id,
            spots_t* out) {
  out->utime = ns_to_us(t_ns);
  out->seq = seq;
  lcmio_detail::assign_truncated(&out->camera_id, camera_id, kLcmMaxIdLength);
  out->frame_timestamp_ns = spots.info.timestamp_ns;
  const size_t n = std::min<size_t>(spots.spots.size(), static_cast<size_t>(spots_t::MAX_SPOTS));
  out->num_spots = static_cast<int16_t>(n);
  for (size_t i = 0; i < n; ++i) {
    const Spot& s = spots.spots[i];
    out->u[i] = s.pixel.x();
    out->v[i] = s.pixel.y();
    out->sigma_u[i] = static_cast<float>(s.sigma_u_px);
    out->sigma_v[i] = static_cast<float>(s.sigma_v_px);
    out->flux[i] = static_cast<float>(s.flux_dn);
    out->peak[i] = static_cast<float>(s.peak_dn);
    out->cov_uv[i] = static_cast<float>(s.cov_uv_px2);
    out->snr[i] = static_cast<float>(s.snr);
    out->saturated[i] = s.saturated;
    const bool labelled = i < spots.labels.size() && spots.labels[i].disk >= 0;
    if (labelled) {
      const SpotLabel& l = spots.labels[i];
      out->disk[i] = static_cast<int8_t>(std::min(l.disk, 127));
      out->beam[i] = static_cast<int8_t>(std::clamp(l.beam, -1, 127));
      out->end[i] = static_cast<int8_t>(l.end >= 0 ? 1 : -1);
    } else {
      out->disk[i] = out->beam[i] = out->end[i] = spots_t::UNASSIGNED;
    }
  }
  // The unused entries are sent too (fixed arrays): zero, not the previous frame's.
  for (size_t i = n; i < static_cast<size_t>(spots_t::MAX_SPOTS); ++i) {
    out->u[i] = out->v[i] = 0.0;
    out->sigma_u[i] = out->sigma_v[i] = out->flux[i] = out->peak[i] = 0.0f;
    out->cov_uv[i] = out->snr[i] = 0.0f;
    out->saturated[i] = false;
    out->disk[i] = out->beam[i] = out->end[i] = spots_t::UNASSIGNED;
  }
  out->num_rejected = saturate<int16_t>(spots.rejected);
}

void to_lcm(const HealthSnapshot& h, health_t* out) {
  out->utime = ns_to_us(h.t_ns);
  const size_t nc = std::min<size_t>(h.cameras.size(), static_cast<size_t>(health_t::MAX_CAMERAS));
  out->num_cameras = static_cast<int8_t>(nc);
  for (size_t i = 0; i < static_cast<size_t>(health_t::MAX_CAMERAS); ++i) {
    if (i < nc) {
      const CameraHealth& c = h.cameras[i];
      lcmio_detail::assign_truncated(&out->camera_id[i], c.id, kLcmMaxIdLength);
      out->frames[i] = c.frames;
      out->drops[i] = c.drops();
      out->incomplete[i] = c.incomplete;
      out->timeout[i] = c.timeouts;
      out->missing_packets[i] = c.missing_packets;
      out->resend_requests[i] = c.resend_requests;
      out->underruns[i] = c.underruns;
      out->missed_triggers[i] = c.missed_triggers;
      out->reconnects[i] = c.reconnects;
      out->connected[i] = c.connected;
      out->clock_state[i] = static_cast<int8_t>(c.clock);  // ClockState is health_t's CLOCK_*
      out->clock_offset_s[i] = c.clock_offset_s;
      out->clock_drift_ppm[i] = static_cast<float>(c.clock_drift_ppm);
      out->clock_uncertainty_us[i] = static_cast<float>(c.clock_uncertainty_us);
      out->clock_sync_utime[i] = ns_to_us(c.clock_sync_ns);
    } else {
      out->camera_id[i].clear();
      out->frames[i] = out->drops[i] = out->incomplete[i] = out->timeout[i] = 0;
      out->missing_packets[i] = out->resend_requests[i] = out->underruns[i] = 0;
      out->missed_triggers[i] = 0;
      out->reconnects[i] = 0;
      out->connected[i] = false;
      out->clock_state[i] = health_t::CLOCK_HOST;
      out->clock_offset_s[i] = 0.0;
      out->clock_drift_ppm[i] = out->clock_uncertainty_us[i] = 0.0f;
      out->clock_sync_utime[i] = 0;
    }
  }
  const size_t ns = std::min<size_t>(h.stages.size(), static_cast<size_t>(health_t::MAX_STAGES));
  out->num_stages = static_cast<int8_t>(ns);
  for (size_t i = 0; i < static_cast<size_t>(health_t::MAX_STAGES); ++i) {
    if (i < ns) {
      const StageHealth& s = h.stages[i];
      lcmio_detail::assign_truncated(&out->stage_name[i], s.name, kLcmMaxIdLength);
      out->queue_depth[i] = s.queue_depth;
      out->stage_drops[i] = s.drops;
    } else {
      out->stage_name[i].clear();
      out->queue_depth[i] = 0;
      out->stage_drops[i] = 0;
    }
  }
  out->poses = h.poses;
  out->poses_ok = h.ok;
  out->poses_degraded = h.degraded;
  out->poses_invalid = h.invalid;
  out->final_report = h.final;
  out->latency_p50_ms = static_cast<float>(h.latency_p50_ms);
  out->latency_p99_ms = static_cast<float>(h.latency_p99_ms);
  out->latency_max_ms = static_cast<float>(h.latency_max_ms);
  out->cpu_percent = static_cast<float>(h.cpu_percent);
  out->recording = h.recording.active;
  out->recording_bytes = h.recording.bytes;
  out->recording_dropped_frames = h.recording.dropped_frames;
  out->state = static_cast<int8_t>(h.state);
  lcmio_detail::assign_truncated(&out->message, h.message, kLcmMaxMessageLength);
}

namespace {

Rigid3 rigid_from(const double (&position_mm)[3], const double (&orientation)[4]) {
  Rigid3 r;
  Quat q(orientation[0], orientation[1], orientation[2], orientation[3]);
  const double norm = q.norm();
  if (norm > 0.0 && std::isfinite(norm)) {
    q.coeffs() /= norm;
    r.rotation = q.toRotationMatrix();
  }
  r.translation = Vec3(position_mm[0], position_mm[1], position_mm[2]);
  return r;
}

}  // namespace

FrameTime frame_time_from_lcm(int8_t time_source) {
  return time_source >= pose_t::TIME_UNKNOWN && time_source <= pose_t::TIME_PTP
             ? static_cast<FrameTime>(time_source)
             : FrameTime::kUnknown;
}

void from_lcm(const pose_t& m, PoseOutput* out) {
  out->seq = m.seq;
  out->t_ns = m.utime * 1000;
  out->status = m.status == pose_t::OK         ? PoseStatus::kOk
                : m.status == pose_t::DEGRADED ? PoseStatus::kDegraded
                                               : PoseStatus::kInvalid;
  out->reason = static_cast<PoseReason>(m.reason);
  out->ground_from_body = rigid_from(m.position_mm, m.orientation);
  for (int i = 0; i < 36; ++i) out->covariance[static_cast<size_t>(i)] = m.covariance[i];
  RateEstimate& r = out->rates;
  r = {};
  r.valid = std::isfinite(m.angular_velocity[0]);
  if (r.valid) {
    for (int i = 0; i < 3; ++i) {
      r.angular_velocity_in_body[i] = m.angular_velocity[i];
      r.velocity_in_ground[i] = m.velocity_mm_s[i];
    }
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) r.covariance(i, j) = m.rates_covariance[6 * i + j];
  }
  out->rms_px = m.rms_px;
  out->spots_used = m.spots_used;
  out->spots_expected = m.spots_expected;
  out->solver = m.solver == pose_t::ML ? SolverMethod::kMl : SolverMethod::kPm;
  out->time = frame_time_from_lcm(m.time_source);
  out->time_sigma_ns = static_cast<double>(m.time_uncertainty_us) * 1e3;
  out->host_received_ns = m.host_received_utime * 1000;
  out->solved_ns = m.published_utime * 1000;
  out->cameras.clear();
}

Rigid3 ground_from_body(const truth_t& m) {
  return rigid_from(m.position_mm, m.orientation);
}

const char* lcm_status_name(int8_t s) {
  switch (s) {
    case pose_t::OK:
      return "OK";
    case pose_t::DEGRADED:
      return "DEGRADED";
    case pose_t::INVALID:
      return "INVALID";
    default:
      return "?";
  }
}

const char* lcm_reason_name(int8_t r) {
  switch (r) {
    case pose_t::NONE:
      return "NONE";
    case pose_t::TOO_FEW_SPOTS:
      return "TOO_FEW_SPOTS";
    case pose_t::DEGENERATE_PLANE:
      return "DEGENERATE_PLANE";
    case pose_t::NO_CENTER:
      return "NO_CENTER";
    case pose_t::PARALLEL_NORMALS:
      return "PARALLEL_NORMALS";
    case pose_t::BAD_LABEL:
      return "BAD_LABEL";
    case pose_t::SINGLE_CENTER:
      return "SINGLE_CENTER";
    case pose_t::NO_ORIENTATION:
      return "NO_ORIENTATION";
    case pose_t::CAMERA_MISSING:
      return "CAMERA_MISSING";
    case pose_t::NOT_VERIFIED:
      return "NOT_VERIFIED";
    case pose_t::INCONSISTENT:
      return "INCONSISTENT";
    default:
      return "?";
  }
}

const char* lcm_solver_name(int8_t s) {
  switch (s) {
    case pose_t::PM:
      return "PM";
    case pose_t::ML:
      return "ML";
    default:
      return "?";
  }
}

const char* lcm_health_state_name(int8_t s) {
  switch (s) {
    case health_t::OK:
      return "OK";
    case health_t::DEGRADED:
      return "DEGRADED";
    case health_t::ERROR:
      return "ERROR";
    case health_t::STARTING:
      return "STARTING";
    default:
      return "?";
  }
}

namespace {

void put_transform(const Rigid3& t, double rotation[4], double translation_mm[3]) {
  const Quat q = t.quaternion();
  rotation[0] = q.w(), rotation[1] = q.x(), rotation[2] = q.y(), rotation[3] = q.z();
  for (int i = 0; i < 3; ++i) translation_mm[i] = t.translation[i];
}

}  // namespace

rig_t rig_message(const Rig& rig, const LcmOptions& lcm, const std::string& version,
                  const std::string& effective_config) {
  rig_t m{};
  m.utime = 0;
  m.source_id = lcm.source_id;
  lcmio_detail::assign_truncated(&m.version, version, kLcmMaxIdLength);
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016llx",
                static_cast<unsigned long long>(
                    XXH3_64bits(effective_config.data(), effective_config.size())));
  m.config_hash = hash;
  m.rate_hz = rig.cameras.empty() ? 0.0 : rig.cameras.front().rate_hz;
  m.has_site = rig.site_from_world.has_value();
  put_transform(rig.site_from_world.value_or(Rigid3::identity()), m.site_from_world_rotation,
                m.site_from_world_translation_mm);
  m.north_azimuth_deg =
      m.has_site ? rig.site_north_azimuth_deg : std::numeric_limits<double>::quiet_NaN();
  put_transform(rig.world_from_ground, m.world_from_ground_rotation,
                m.world_from_ground_translation_mm);
  m.num_walls = static_cast<int8_t>(std::min<size_t>(rig.walls.size(), rig_t::MAX_WALLS));
  for (int w = 0; w < m.num_walls; ++w) {
    lcmio_detail::assign_truncated(&m.wall_id[w], rig.walls[w].id, kLcmMaxIdLength);
    put_transform(rig.walls[w].world_from_wall, m.world_from_wall_rotation[w],
                  m.world_from_wall_translation_mm[w]);
  }
  m.num_cameras = static_cast<int8_t>(std::min<size_t>(rig.cameras.size(), rig_t::MAX_CAMERAS));
  for (int c = 0; c < m.num_cameras; ++c) {
    const Camera& cam = rig.cameras[c];
    lcmio_detail::assign_truncated(&m.camera_id[c], cam.id, kLcmMaxIdLength);
    m.camera_wall[c] = static_cast<int8_t>(cam.wall);
    m.camera_time_source[c] = to_string(cam.time_source);
  }
  m.num_targets =
      static_cast<int8_t>(std::min<size_t>(rig.target.disks.size(), rig_t::MAX_TARGETS));
  for (int d = 0; d < m.num_targets; ++d)
    lcmio_detail::assign_truncated(&m.target_id[d], rig.target.disks[d].id, kLcmMaxIdLength);
  return m;
}

}  // namespace planepose
