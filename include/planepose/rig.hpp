// The rig model: walls, cameras, the laser-disk target and the ground frame, plus the pure
// forward model (body pose -> beam lines -> spots on walls -> pixels). Nothing here assumes the
// default rig's numbers: counts and geometry all come from the model.
#pragma once

#include "planepose/core.hpp"
#include "planepose/geometry.hpp"
#include "planepose/image.hpp"
#include "planepose/options.hpp"

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace planepose {

struct Wall {
  std::string id;
  Rigid3 world_from_wall;             // the wall surface is z_wall = 0
  double x_min_mm = 0, x_max_mm = 0;  // usable rectangle on the wall, wall frame
  double y_min_mm = 0, y_max_mm = 0;
  bool contains(const Vec3& point_in_wall) const {
    return point_in_wall.x() >= x_min_mm && point_in_wall.x() <= x_max_mm &&
           point_in_wall.y() >= y_min_mm && point_in_wall.y() <= y_max_mm;
  }
  Plane plane_in_world() const;
};

enum class TriggerMode { kFreeRun, kLine0, kLine1, kLine2, kLine3, kSoftware };
const char* to_string(TriggerMode t);
// The input line a hardware-triggered camera exposes on (0..3), or -1 (free-run, software).
int trigger_line(TriggerMode t);

// How a camera's frame timestamps become host time (CLOCK_REALTIME): `latch` maps the camera's
// own clock by latching its counter (timebase.hpp); `ptp` takes the camera's PTP time (IEEE
// 1588, the host on the same master through linuxptp), converted from the master's timescale
// (AcquisitionOptions::ptp_timescale); `host` takes the frame's arrival on the host minus its
// exposure, a last resort that is off by the readout and transfer.
enum class TimeSource { kLatch, kHost, kPtp };
const char* to_string(TimeSource t);  // "latch", "host", "ptp": the config's names

struct Camera {
  std::string id;
  int wall = -1;  // index into Rig::walls
  CameraModel model;
  // Acquisition settings (used by the daemon and the simulated cameras).
  std::string address;  // IPv4 of the camera (or of the simulated one)
  std::string serial;
  std::string user_id;
  PixelFormat pixel_format = PixelFormat::kMono8;
  double rate_hz = 100.0;
  double exposure_us = 5000.0;
  double gain_db = 0.0;
  TriggerMode trigger = TriggerMode::kFreeRun;
  TimeSource time_source = TimeSource::kLatch;
  double link_speed_mbps = 1000.0;
  int packet_size = 1500;  // bytes, GVSP
  int buffers = 64;        // Aravis buffer pool
  // Sensor pixels summed into one delivered pixel along each axis (BinningHorizontal and
  // BinningVertical). `model` describes the delivered, binned image, as it was calibrated.
  int binning = 1;
  // Further GenICam settings, applied in order after planepose's own, each in the syntax of
  // `arv-tool control` (parse_feature_setting); kept as written, for the effective config.
  std::vector<std::string> features;
  // Bytes of one frame's image.
  int64_t frame_bytes() const {
    return static_cast<int64_t>(model.width) * model.height * bytes_per_pixel(pixel_format);
  }
  // Payload rate the acquisition needs, in MB/s (1e6 bytes per second).
  double payload_mb_per_s() const { return static_cast<double>(frame_bytes()) * rate_hz / 1e6; }
  // Payload rate its link carries, in MB/s: the link's bit rate less GVSP/UDP/IP/Ethernet
  // headers and inter-frame gaps (kLinkPayloadShare); 1 GbE carries about 115 MB/s of pixels.
  double link_payload_mb_per_s() const { return link_speed_mbps / 8.0 * kLinkPayloadShare; }
  // Time one frame takes on the wire at that rate, in ns: the last packet reaches the host no
  // earlier than this after the exposure ends.
  int64_t frame_wire_ns() const {
    return static_cast<int64_t>(static_cast<double>(frame_bytes()) * 1e3 / link_payload_mb_per_s());
  }
  static constexpr double kLinkPayloadShare = 0.92;
};

// One entry of a camera's `features` list, as `arv-tool control` takes it: NAME=VALUE sets the
// GenICam feature NAME to VALUE (read as the camera's feature is typed: integer, float, boolean,
// enumeration entry or string); NAME alone executes the command NAME.
struct FeatureSetting {
  std::string name;
  std::optional<std::string> value;  // none: a command
};

// Parses one `features` entry into *out. Empty when fine, else what is wrong: a NAME that is not
// a GenICam name (a letter or '_', then letters, digits, '_'), an empty VALUE, or a feature that
// planepose sets itself from a config key (the message names the key, which is then the one to
// change: two settings of one feature would leave the camera with whichever came last, and
// planepose's readback of it, on which the pose's timing and geometry rest, would be wrong).
std::string parse_feature_setting(const std::string& text, FeatureSetting* out);

// The keys of a `cameras[i]` entry, in the order the effective config prints them: the
// acquisition settings are read, checked and printed through it; id, wall, resolution,
// intrinsics, distortion and camera_from_wall are kCustom (names of other entries, lists, a
// transform) and read by the config loader, which also checks what involves other cameras
// (unique ids, addresses and serials) or the resolution (the link budget).
const OptionSection<Camera>& camera_options_section();

// One laser disk: coplanar beams through its centre; each beam is a full line and so may leave
// a spot at either end (+ along its direction, - against it).
struct Disk {
  std::string id;
  Vec3 center_in_body = Vec3::Zero();
  std::vector<Vec3> beam_directions_in_body;  // unit vectors
  // Unit normal of the fan plane in body frame, fixed in sign by the config (the handedness
  // that orients the fitted world normal: n . (d_i x d_j) keeps its sign for every beam pair).
  Vec3 normal_in_body = Vec3::UnitY();
};

struct Target {
  std::vector<Disk> disks;
  // Body-fixed feature points observed in 3D by the TM (stereo) baseline of the paper.
  std::vector<Vec3> tm_points_in_body;
};

struct Rig {
  std::vector<Wall> walls;
  std::vector<Camera> cameras;
  Target target;
  Rigid3 world_from_ground;  // the body frame at the zero instant (paper section 3.1)
  // The hall's levelled survey frame (z up, against gravity) where a survey gives it
  // (frames.site_from_world), and true north in it: the angle from site +x towards site +y,
  // degrees (NaN when not surveyed). Only consumers use them (rig_t); the solution does not.
  std::optional<Rigid3> site_from_world;
  double site_north_azimuth_deg = std::numeric_limits<double>::quiet_NaN();
  int spots_expected() const;  // beams x 2 ends, for every disk
};

// Which physical spot: disk, beam, and which end of the beam (+1 along its direction).
struct SpotLabel {
  int disk = -1;
  int beam = -1;
  int end = +1;
  bool operator==(const SpotLabel&) const = default;
};

// A spot that the forward model predicts: its wall, the point there and the beam it belongs to.
struct PredictedSpot {
  SpotLabel label;
  int wall = -1;
  Vec3 point_in_wall;
  Vec3 point_in_world;
};

// Where a ray leaves its spot: the first wall it meets from the room side (the side the zero
// pose is on), inside that wall's rectangle. nullopt when it meets none, meets one from behind
// or passes beside it. Allocation-free: the renderer calls it per exposure sub-sample.
struct WallHit {
  int wall = -1;
  Vec3 point_in_wall = Vec3::Zero();
  Vec3 direction_in_wall = Vec3::Zero();  // the ray's direction in that wall's frame
};
std::optional<WallHit> first_wall_hit(const Rig& rig, const Vec3& origin_in_world,
                                      const Vec3& direction_in_world);

// World line of a beam for a body pose (body model -> world).
Line3 beam_in_world(const Disk& disk, int beam, const Rigid3& world_from_body);

// Every spot the target leaves on the walls at a pose: each beam end hits the first wall its
// ray meets from the front, inside its rectangle; a ray that misses or meets a wall from behind
// leaves nothing.
std::vector<PredictedSpot> predict_spots(const Rig& rig, const Rigid3& world_from_body);

// A spot as a camera sees it.
struct PredictedPixel {
  PredictedSpot spot;
  int camera = -1;
  Vec2 pixel;
};
std::vector<PredictedPixel> predict_pixels(const Rig& rig, const Rigid3& world_from_body);
// The same into `out` (cleared; keeps its capacity): allocation-free once it has held a frame's
// spots, for the per-frame tracking loop (also declared in associate.hpp).
void predict_pixels(const Rig& rig, const Rigid3& world_from_body,
                    std::vector<PredictedPixel>* out);

// Pixel of camera `camera_index` -> point on its wall in world frame (plane-constrained 3D,
// paper eq. 1-4).
std::optional<Vec3> pixel_to_world(const Rig& rig, int camera_index, const Vec2& pixel);

// ground_from_body of a world_from_body (paper eq. 34) and back.
Rigid3 ground_from_body(const Rig& rig, const Rigid3& world_from_body);
Rigid3 world_from_body(const Rig& rig, const Rigid3& ground_from_body);

}  // namespace planepose
