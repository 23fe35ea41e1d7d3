// The spot renderer of the simulated rig (issue 3): the image a camera of the rig takes of the
// laser spots during one exposure, with a sensor model and the distractors of real ground tests.
// Pure code: no I/O, no threads, no allocation per frame once warmed up. Deterministic: the bytes
// of a frame depend only on the rig, the options, the seed, the camera and the exposure.
//
// Levels (`_dn`) are on an 8-bit scale (full scale 255) whatever the pixel format; a Mono16
// camera delivers them x 256, as a camera that left-aligns a deeper ADC does, so that one
// configuration gives the same scene on either format. A camera's gain_db scales every level.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "planepose/core.hpp"
#include "planepose/image.hpp"
#include "planepose/options.hpp"
#include "planepose/rig.hpp"
#include "planepose/trajectory.hpp"

namespace planepose {

// --- options (the config's simulation section maps onto these, see config.hpp) ---

// Flame or hot-gas plumes: large, bright, flickering blobs drifting over the image.
struct PlumeOptions {
  int count = 0;                 // per camera; 0 = off
  double radius_px = 60.0;       // about 2 sigma of the main lobe
  double peak_dn = 150.0;        // mean peak level; the flicker modulates it
  double flicker = 0.5;          // relative std of the brightness
  double flicker_hz = 8.0;       // dominant flicker frequency
  double speed_px_per_s = 40.0;  // peak drift speed of a plume's centre
  std::string check() const;     // "plumes.KEY: what was expected", empty when fine
};

// Small specular glints at fixed sites of the scene that twinkle on and off.
struct GlintOptions {
  int count = 0;              // sites per camera; 0 = off
  double sigma_px = 0.7;      // footprint
  double peak_dn = 255.0;     // brightest glint (each site draws 0.5..1 x this)
  double probability = 0.3;   // chance that a site is lit in a frame
  std::string check() const;  // "glints.KEY: ..."
};

// Reflections of spots on nearby structure: weak, wider duplicates at a fixed offset on the wall.
struct ReflectionOptions {
  double fraction = 0.0;      // share of the spots that have one (chosen once from the seed)
  double gain = 0.15;         // flux of the duplicate relative to its spot
  double offset_mm = 60.0;    // distance on the wall (direction chosen per spot from the seed)
  double widen = 1.5;         // footprint sigma relative to the spot's
  std::string check() const;  // "reflections.KEY: ..."
};

// A wall region hidden from the beams (an object between vehicle and wall): spots whose beam
// hits the rectangle do not appear.
struct WallOcclusion {
  int wall = -1;  // index into Rig::walls
  double x_min_mm = 0, x_max_mm = 0, y_min_mm = 0, y_max_mm = 0;
  bool contains(double x, double y) const {
    return x >= x_min_mm && x <= x_max_mm && y >= y_min_mm && y <= y_max_mm;
  }
};

// Dark calibration marks on a lit wall, as `planepose calibrate camera` reads them (issue 8).
// With marks set, the whole image gets the lit wall's level (with its shot noise) and each mark
// is a disc of lower reflectance, anti-aliased by supersampling; without (the default) a frame
// is unchanged.
struct CalibrationMark {
  int wall = -1;                       // index into Rig::walls
  Vec3 center_in_wall = Vec3::Zero();  // mm; z may be off the surface (a disc parallel to it)
  double radius_mm = 25.0;
};

struct MarkRenderOptions {
  std::vector<CalibrationMark> marks;
  double wall_dn = 150.0;                   // lit wall, added to the background
  double mark_reflectance = 0.1;            // a mark's level relative to the lit wall's
  int supersample = 4;                      // sub-samples per pixel axis for the disc edges
  std::string check(const Rig& rig) const;  // "marks...: ...", empty when fine
};

struct RenderOptions {
  // Spots.
  double spot_sigma_px = 1.5;     // footprint at normal incidence, image centre
  double spot_peak_dn = 200.0;    // peak of that footprint (flux = peak * 2 pi sigma^2)
  double drop_probability = 0.0;  // laser flicker: a spot is missing from a frame
  // Sensor.
  double background_dn = 10.0;
  double gradient_x_dn = 4.0;  // background change from the left to the right image edge
  double gradient_y_dn = 2.0;  // ... from the top to the bottom edge
  double read_noise_dn = 3.0;
  double gain_dn_per_e = 0.05;  // shot noise: variance = gain * signal (DN^2); 0 = none
  double hot_pixel_fraction = 0.0;
  double hot_pixel_dn = 100.0;  // each hot pixel draws 0.5..1.5 x this, fixed from the seed
  // Distractors.
  PlumeOptions plumes;
  GlintOptions glints;
  ReflectionOptions reflections;
  std::vector<WallOcclusion> occlusions;
  MarkRenderOptions marks;  // calibration images only
  // Accuracy and cost of the render (not config keys: they change the output bytes).
  double window_sigmas = 4.5;  // spot window half-size, in footprint sigmas (tail < 1e-5 of flux)
  double blur_step_sigmas = 0.5;  // largest motion between exposure sub-samples
  int max_subsamples = 64;
  int noise_bank_log2 = 23;  // 8 Mi noise samples (16 MiB), shared by the cameras

  // Empty when fine, else "KEY: what was expected" (keys as in the config's simulation section).
  std::string check(const Rig& rig) const;
};

// --- truth reported with every frame ---

enum class SpotState : int8_t {
  kVisible,       // rendered (maybe partly: see visible_fraction)
  kDropped,       // the laser flickered off for this frame
  kOccluded,      // its beam hit an occluded wall region for the whole exposure
  kOutsideImage,  // on this camera's wall but outside the image
};
const char* to_string(SpotState s);

struct SpotTruth {
  SpotLabel label;
  int camera = -1;
  int wall = -1;
  SpotState state = SpotState::kVisible;
  Vec3 point_in_wall = Vec3::Zero();  // beam hit at mid-exposure (mm)
  Vec2 pixel = Vec2::Zero();          // its projection: the spot centre at mid-exposure
  // Intensity-weighted centre of the rendered, noise-free footprint (pixel centres, origin at
  // the centre of the top-left pixel); equals `pixel` up to motion blur along a curved path.
  Vec2 centroid = Vec2::Zero();
  double flux_dn = 0.0;         // rendered signal summed over pixels
  double peak_dn = 0.0;         // brightest pixel of the noise-free footprint
  double sigma_major_px = 0.0;  // footprint axes at mid-exposure, without blur
  double sigma_minor_px = 0.0;
  double major_angle_rad = 0.0;   // direction of the major axis from the image u axis
  double blur_px = 0.0;           // length of the spot's path during the exposure
  double visible_fraction = 0.0;  // share of the exposure it was on the wall and unoccluded
  bool has_reflection = false;
};

enum class DistractorKind : int8_t { kPlume, kGlint, kReflection };
const char* to_string(DistractorKind k);

struct DistractorTruth {
  DistractorKind kind = DistractorKind::kPlume;
  int camera = -1;
  Vec2 pixel = Vec2::Zero();  // centre (mid-exposure)
  double peak_dn = 0.0;
  double size_px = 0.0;  // plume radius, glint or reflection sigma
  SpotLabel source;      // reflections: the spot reflected
};

struct FrameTruth {
  std::vector<SpotTruth> spots;
  std::vector<DistractorTruth> distractors;
};

// world_from_body at an instant (ns); the caller composes its trajectory with the rig's
// world_from_ground and its own time origin.
using PoseFunction = std::function<Rigid3(int64_t t_ns)>;

enum class RenderStatus : int8_t { kOk, kBadCamera, kBadImage };
const char* to_string(RenderStatus s);

class Renderer {
 public:
  // Builds the noise bank and each camera's fixed maps (background, noise sigma, hot pixels,
  // distractor sites) and sizes the scratch buffers: the warm-up, about 0.3 s for the default
  // bank. Throws std::invalid_argument when options.check(rig) fails.
  Renderer(const Rig& rig, const RenderOptions& options, uint64_t seed);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  // Renders camera `camera` exposed over [t0_ns, t1_ns] into `out`, which must have the
  // camera's size and pixel format (stride >= width * bytes per pixel). The frame's noise and
  // distractors are keyed by (seed, camera, t0_ns). `truth`, when given, is cleared and filled;
  // it stops allocating once it has held one frame. Calls for different cameras may run
  // concurrently; calls for one camera must not.
  RenderStatus render(int camera, int64_t t0_ns, int64_t t1_ns, const PoseFunction& world_from_body,
                      const ImageView& out, FrameTruth* truth = nullptr);
  // The same with the camera's configured exposure starting at the trigger instant.
  RenderStatus render(int camera, int64_t trigger_ns, const PoseFunction& world_from_body,
                      const ImageView& out, FrameTruth* truth = nullptr);

  const Rig& rig() const;
  const RenderOptions& options() const;
  uint64_t seed() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The frame instants of the simulated rig: trigger k is at origin + start + k * period, the
// period 1e9 / rate rounded to whole ns.
int64_t frame_period_ns(double rate_hz);

// Renders `frames` consecutive frames of `camera` on its grid from `first_trigger_ns` into one
// buffer (no I/O): the workload of `planepose bench`'s render_frames_per_s. The trajectory's
// time 0 is at `origin_ns`. Returns the number of spots rendered (so the work cannot be elided).
int64_t render_frames(Renderer& renderer, const Trajectory& trajectory, int camera,
                      int64_t origin_ns, int64_t first_trigger_ns, int frames,
                      const ImageView& out);

// What the simulated rig renders and what the Monte Carlo study perturbs by default.
struct SimulationOptions {
  double spot_sigma_px = 1.5;
  double spot_peak_dn = 200.0;
  double background_dn = 10.0;
  double read_noise_dn = 3.0;
  double noise_3d_mm = 2.0;      // montecarlo default 3D spot noise (per in-wall axis)
  double noise_px = 0.0;         // montecarlo default image-coordinate noise
  double frame_rate_hz = 100.0;  // common time grid of the simulated cameras
  double duration_s = 10.0;
  // Sensor model and distractors of the renderer (render.hpp; levels on the 8-bit scale).
  double gain_dn_per_e = 0.05;  // shot noise: variance = gain * signal
  double gradient_x_dn = 4.0;   // background change across the image width (key gradient_dn)
  double gradient_y_dn = 2.0;   // ... and height
  double hot_pixel_fraction = 0.0;
  double hot_pixel_dn = 100.0;
  double drop_probability = 0.0;  // laser flicker, per spot and frame
  PlumeOptions plumes;
  GlintOptions glints;
  ReflectionOptions reflections;
  std::vector<WallOcclusion> occlusions;
  std::string check() const;
  // The renderer's options for this section (accuracy settings at their defaults).
  RenderOptions render_options() const;
};

// The `simulation` section of the config (options.hpp): its scalar keys, and the keys of its
// maps plumes, glints and reflections.
const OptionSection<SimulationOptions>& simulation_options_section();
const OptionSection<PlumeOptions>& plume_options_section();
const OptionSection<GlintOptions>& glint_options_section();
const OptionSection<ReflectionOptions>& reflection_options_section();

}  // namespace planepose
