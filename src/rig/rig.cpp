#include "planepose/rig.hpp"

#include <cmath>
#include <limits>
#include <utility>

namespace planepose {

Plane Wall::plane_in_world() const {
  Plane p;
  p.normal = world_from_wall.rotation.col(2);
  p.offset = p.normal.dot(world_from_wall.translation);
  return p;
}

const char* to_string(TimeSource t) {
  switch (t) {
    case TimeSource::kLatch:
      return "latch";
    case TimeSource::kHost:
      return "host";
    case TimeSource::kPtp:
      return "ptp";
  }
  return "?";
}

const char* to_string(TriggerMode t) {
  switch (t) {
    case TriggerMode::kFreeRun:
      return "free-run";
    case TriggerMode::kLine0:
      return "line0";
    case TriggerMode::kLine1:
      return "line1";
    case TriggerMode::kLine2:
      return "line2";
    case TriggerMode::kLine3:
      return "line3";
    case TriggerMode::kSoftware:
      return "software";
  }
  return "?";
}

int trigger_line(TriggerMode t) {
  switch (t) {
    case TriggerMode::kLine0:
      return 0;
    case TriggerMode::kLine1:
      return 1;
    case TriggerMode::kLine2:
      return 2;
    case TriggerMode::kLine3:
      return 3;
    case TriggerMode::kFreeRun:
    case TriggerMode::kSoftware:
      break;
  }
  return -1;
}

namespace {

constexpr OptionChoice kPixelFormatChoices[] = {{"Mono8", static_cast<int>(PixelFormat::kMono8)},
                                                {"Mono16", static_cast<int>(PixelFormat::kMono16)}};
constexpr OptionChoice kTriggerChoices[] = {{"free-run", static_cast<int>(TriggerMode::kFreeRun)},
                                            {"line0", static_cast<int>(TriggerMode::kLine0)},
                                            {"line1", static_cast<int>(TriggerMode::kLine1)},
                                            {"line2", static_cast<int>(TriggerMode::kLine2)},
                                            {"line3", static_cast<int>(TriggerMode::kLine3)},
                                            {"software", static_cast<int>(TriggerMode::kSoftware)}};
constexpr OptionChoice kTimeSourceChoices[] = {{"latch", static_cast<int>(TimeSource::kLatch)},
                                               {"ptp", static_cast<int>(TimeSource::kPtp)},
                                               {"host", static_cast<int>(TimeSource::kHost)}};

// The GenICam features that planepose sets, or relies on, from its own keys: a `features` entry
// naming one is refused, with the key that sets it.
struct OwnedFeature {
  const char* feature;
  const char* key;
};
constexpr OwnedFeature kOwnedFeatures[] = {
    {"PixelFormat", "pixel_format"},
    {"Width", "resolution"},
    {"Height", "resolution"},
    {"OffsetX", "acquisition.center_roi"},
    {"OffsetY", "acquisition.center_roi"},
    {"BinningHorizontal", "binning"},
    {"BinningVertical", "binning"},
    {"ExposureTime", "exposure_us"},
    {"ExposureTimeAbs", "exposure_us"},
    {"ExposureAuto", "exposure_us (planepose turns it off)"},
    {"ExposureMode", "exposure_us (planepose needs a timed exposure)"},
    {"Gain", "gain_db"},
    {"GainRaw", "gain_db"},
    {"GainAuto", "gain_db (planepose turns it off)"},
    {"AcquisitionFrameRate", "rate_hz"},
    {"AcquisitionFrameRateAbs", "rate_hz"},
    {"AcquisitionFrameRateEnable", "rate_hz"},
    {"AcquisitionMode", "the daemon (Continuous)"},
    {"AcquisitionStart", "the daemon"},
    {"AcquisitionStop", "the daemon"},
    {"TriggerSelector", "trigger"},
    {"TriggerMode", "trigger"},
    {"TriggerSource", "trigger"},
    {"TriggerActivation", "trigger"},
    {"TriggerSoftware", "trigger: software (the daemon sends it)"},
    // They move the exposure away from the trigger instant, which the pose's utime starts from:
    // planepose has no key for them yet, and would stamp every pose early by the delay.
    {"TriggerDelay", "no key yet: the pose times would not include the delay"},
    {"TriggerDelayAbs", "no key yet: the pose times would not include the delay"},
    {"LineDebouncerTime", "no key yet: the pose times would not include the debounce"},
    {"LineDebouncerTimeAbs", "no key yet: the pose times would not include the debounce"},
    {"GevSCPSPacketSize", "packet_size"},
    {"GevSCPD", "acquisition.packet_delay_ns"},
    {"GevTimestampControlLatch", "time_source"},
    {"GevTimestampControlReset", "time_source"},
    {"GevTimestampValue", "time_source"},
    {"TimestampLatch", "time_source"},
    {"TimestampLatchValue", "time_source"},
    {"TimestampReset", "time_source"},
    {"PtpEnable", "time_source: ptp"},
    {"PtpDataSetLatch", "time_source: ptp"},
    {"GevIEEE1588", "time_source: ptp"},
};

bool genicam_name(const std::string& s) {
  const auto alpha = [](char ch) {
    return (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || ch == '_';
  };
  if (s.empty() || !alpha(s[0])) return false;
  for (const char ch : s)
    if (!alpha(ch) && !(ch >= '0' && ch <= '9')) return false;
  return true;
}

}  // namespace

std::string parse_feature_setting(const std::string& text, FeatureSetting* out) {
  const size_t eq = text.find('=');
  FeatureSetting f;
  f.name = text.substr(0, eq);
  if (eq != std::string::npos) f.value = text.substr(eq + 1);
  if (!genicam_name(f.name))
    return "expected NAME=VALUE or the NAME of a command, NAME a GenICam feature name (a letter "
           "or '_', then letters, digits and '_'), found '" +
           text + "'";
  if (f.value && f.value->empty())
    return "expected a value after '" + f.name + "=' (NAME alone executes a command)";
  for (const OwnedFeature& o : kOwnedFeatures)
    if (f.name == o.feature)
      return "'" + text + "': planepose sets " + f.name + " itself, from " + o.key +
             "; set it there";
  *out = std::move(f);
  return {};
}

const OptionSection<Camera>& camera_options_section() {
  using C = Camera;
  static const OptionSection<Camera> section{
      "cameras[i]",
      {
          custom_option<C>("id", "string", nullptr, "unique name"),
          custom_option<C>("wall", "string", nullptr,
                           "id of the wall the camera images (must exist)"),
          option<C>("address", &C::address, any_value(),
                    "IPv4 address of the camera (or of the simulated one)"),
          option<C>("serial", &C::serial, any_value(), "serial number the camera is opened by"),
          option<C>("user_id", &C::user_id, any_value(), "GenICam DeviceUserID"),
          custom_option<C>("resolution", "`[width, height]` integers", nullptr,
                           "image size in px as delivered (with a sensor ROI or binning, the "
                           "ROI's size; the intrinsics then refer to its pixels)"),
          required(choice_option("pixel_format", &C::pixel_format, kPixelFormatChoices,
                                 "pixel format the camera delivers (Mono16: 16-bit words)")),
          required(option<C>("rate_hz", &C::rate_hz, positive(), "frame rate")),
          required(option<C>("exposure_us", &C::exposure_us, positive(),
                             "exposure time; must be shorter than the frame period 1e6 / "
                             "`rate_hz`")),
          option<C>("gain_db", &C::gain_db, at_least(0), "analogue gain"),
          required(choice_option(
              "trigger", &C::trigger, kTriggerChoices,
              "`free-run`: the camera exposes on its own clock (the simulated cameras share a "
              "time grid); `line0`..`line3`: on each pulse of that input line (TriggerSource "
              "LineN; a hardware-triggered rig, `sim` drives the lines with its pulse "
              "generator); `software`: the daemon sends TriggerSoftware on the epoch "
              "grid of `rate_hz`, one thread per camera, and an instant it cannot trigger within "
              "half a period (the previous command still unanswered) is skipped and counted in "
              "the camera's drops")),
          choice_option("time_source", &C::time_source, kTimeSourceChoices,
                        "how frame timestamps become host time: `latch` latches the camera's "
                        "counter (GigE Vision timestamp control) four times a second and fits "
                        "offset and drift over the last 25 s; `ptp` enables the camera's PTP "
                        "(PtpEnable or GevIEEE1588, whichever it has) and takes its time in the "
                        "master's timescale (`acquisition.ptp_timescale`), once it is a Slave "
                        "within `acquisition.ptp_max_offset_us` of its master; `host` takes "
                        "each frame's arrival minus its exposure (last resort: off by readout "
                        "and transfer)"),
          required(option<C>("link_speed_mbps", &C::link_speed_mbps, positive(),
                             "speed of the camera's link, Mb/s (1000, 2500, 5000, 10000)")),
          option<C>("packet_size", &C::packet_size, in_range(576, 16384),
                    "GVSP packet size in bytes; above 1500 the NIC and switch need jumbo frames"),
          option<C>("buffers", &C::buffers, in_range(4, 1 << 16),
                    "Aravis buffer pool (50-100 recommended)"),
          option<C>("binning", &C::binning, in_range(1, 64),
                    "sensor pixels binned into one along each axis (BinningHorizontal = "
                    "BinningVertical); `resolution` and `intrinsics` are those of the binned "
                    "image. Start-up fails (exit 2) when the camera refuses it"),
          custom_option<C>("intrinsics", "`{fx, fy, cx, cy}`", nullptr,
                           "px; `fx`, `fy` > 0; pixel origin at the centre of the top-left pixel"),
          custom_option<C>("distortion", "5 numbers", nullptr,
                           "OpenCV `[k1, k2, p1, p2, k3]` on normalised coordinates"),
          custom_option<C>("camera_from_wall", "TRANSFORM", nullptr,
                           "wall frame into the camera frame"),
          custom_option<C>("features", "list of strings", "none",
                           "further GenICam settings, applied in order after planepose's own, "
                           "in the syntax of `arv-tool control`: `\"NAME=VALUE\"` (e.g. "
                           "`\"GevSCBWR=10\"`), or `\"NAME\"` to execute a command; each "
                           "value is read back and compared, and a feature the camera lacks, "
                           "refuses or reads back otherwise fails start-up (exit 2) naming "
                           "camera and feature. The features planepose sets from its own keys "
                           "are refused, with the key to use"),
      },
      [](const Camera& c) -> OptionError {
        // Frame timestamps are in ns and a GigE Vision camera needs at least tens of us per
        // frame: a rate above 100 kHz is a typo, and it would make the period check misfire.
        constexpr double kMaxRateHz = 1e5;
        if (c.rate_hz > kMaxRateHz)
          return {"rate_hz", "expected a frame rate of at most " + format_number(kMaxRateHz) +
                                 " Hz, found " + format_number(c.rate_hz)};
        const double period_us = 1e6 / c.rate_hz;
        if (!(c.exposure_us < period_us))
          return {"exposure_us", "expected an exposure shorter than the frame period " +
                                     format_number(period_us) + " us at " +
                                     format_number(c.rate_hz) + " Hz, found " +
                                     format_number(c.exposure_us) + " us"};
        return {};
      }};
  return section;
}

int Rig::spots_expected() const {
  int n = 0;
  for (const Disk& d : target.disks) n += 2 * static_cast<int>(d.beam_directions_in_body.size());
  return n;
}

Line3 beam_in_world(const Disk& disk, int beam, const Rigid3& world_from_body) {
  return {world_from_body * disk.center_in_body,
          world_from_body.rotation * disk.beam_directions_in_body[static_cast<size_t>(beam)]};
}

std::optional<WallHit> first_wall_hit(const Rig& rig, const Vec3& origin_in_world,
                                      const Vec3& direction_in_world) {
  WallHit best;
  double best_t = std::numeric_limits<double>::infinity();
  for (size_t w = 0; w < rig.walls.size(); ++w) {
    const Rigid3 wall_from_world = rig.walls[w].world_from_wall.inverse();
    const Vec3 origin = wall_from_world * origin_in_world;
    const Vec3 dir = wall_from_world.rotation * direction_in_world;
    if (std::abs(dir.z()) < 1e-12) continue;
    const double room_side = (wall_from_world * rig.world_from_ground.translation).z();
    if (origin.z() * room_side <= 0.0) continue;
    const double t = -origin.z() / dir.z();
    if (t <= 0.0 || t >= best_t) continue;
    best_t = t;
    best.wall = static_cast<int>(w);
    best.point_in_wall = origin + t * dir;
    best.point_in_wall.z() = 0.0;
    best.direction_in_wall = dir;
  }
  if (best.wall < 0 || !rig.walls[static_cast<size_t>(best.wall)].contains(best.point_in_wall))
    return std::nullopt;
  return best;
}

namespace {

// The spot of one beam end at a pose, if it lands: the one forward rule that predict_spots and
// both predict_pixels build on.
std::optional<PredictedSpot> predict_spot(const Rig& rig, int d, int b, int end,
                                          const Rigid3& world_from_body) {
  const Line3 beam = beam_in_world(rig.target.disks[static_cast<size_t>(d)], b, world_from_body);
  const auto hit = first_wall_hit(rig, beam.point, end * beam.direction);
  if (!hit) return std::nullopt;
  PredictedSpot s;
  s.label = {d, b, end};
  s.wall = hit->wall;
  s.point_in_wall = hit->point_in_wall;
  s.point_in_world = rig.walls[static_cast<size_t>(hit->wall)].world_from_wall * hit->point_in_wall;
  return s;
}

}  // namespace

std::vector<PredictedSpot> predict_spots(const Rig& rig, const Rigid3& world_from_body) {
  std::vector<PredictedSpot> out;
  out.reserve(static_cast<size_t>(rig.spots_expected()));
  for (size_t d = 0; d < rig.target.disks.size(); ++d)
    for (size_t b = 0; b < rig.target.disks[d].beam_directions_in_body.size(); ++b)
      for (int end : {+1, -1})
        if (const auto s =
                predict_spot(rig, static_cast<int>(d), static_cast<int>(b), end, world_from_body))
          out.push_back(*s);
  return out;
}

void predict_pixels(const Rig& rig, const Rigid3& world_from_body,
                    std::vector<PredictedPixel>* out) {
  out->clear();
  for (size_t d = 0; d < rig.target.disks.size(); ++d) {
    for (size_t b = 0; b < rig.target.disks[d].beam_directions_in_body.size(); ++b) {
      for (int end : {+1, -1}) {
        const auto s =
            predict_spot(rig, static_cast<int>(d), static_cast<int>(b), end, world_from_body);
        if (!s) continue;
        for (size_t c = 0; c < rig.cameras.size(); ++c) {
          const Camera& cam = rig.cameras[c];
          if (cam.wall != s->wall) continue;
          const auto px = project_wall_point(cam.model, s->point_in_wall);
          if (!px || !in_image(cam.model, *px)) continue;
          out->push_back({*s, static_cast<int>(c), *px});
        }
      }
    }
  }
}

std::vector<PredictedPixel> predict_pixels(const Rig& rig, const Rigid3& world_from_body) {
  std::vector<PredictedPixel> out;
  predict_pixels(rig, world_from_body, &out);
  return out;
}

std::optional<Vec3> pixel_to_world(const Rig& rig, int camera_index, const Vec2& pixel) {
  const Camera& cam = rig.cameras[static_cast<size_t>(camera_index)];
  const auto p = backproject_to_wall(cam.model, pixel);
  if (!p) return std::nullopt;
  return rig.walls[static_cast<size_t>(cam.wall)].world_from_wall * *p;
}

Rigid3 ground_from_body(const Rig& rig, const Rigid3& world_from_body) {
  return rig.world_from_ground.inverse() * world_from_body;
}

Rigid3 world_from_body(const Rig& rig, const Rigid3& ground_from_body) {
  return rig.world_from_ground * ground_from_body;
}

}  // namespace planepose
