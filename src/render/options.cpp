// Checks of the render options and names of the truth enumerations. Messages name the option
// as the config's simulation section spells it, so that the loader can point at its line.
#include <cmath>
#include <cstdio>
#include <string>

#include "planepose/core.hpp"
#include "planepose/options.hpp"
#include "planepose/render.hpp"

namespace planepose {

namespace {

std::string expect_count(const std::string& key, int v, int max) {
  if (v >= 0 && v <= max) return {};
  return key + ": expected an integer in [0, " + std::to_string(max) + "], found " +
         std::to_string(v);
}

template <class... S>
std::string first_error(const S&... errors) {
  std::string out;
  ((out.empty() ? (void)(out = errors) : (void)0), ...);
  return out;
}

}  // namespace

const OptionSection<PlumeOptions>& plume_options_section() {
  using O = PlumeOptions;
  static const OptionSection<O> s{
      "plumes",
      {option<O>("count", &O::count, in_range(0, 64), "plumes per camera"),
       option<O>("radius_px", &O::radius_px, positive(), "size (about 2 sigma of the main lobe)"),
       option<O>("peak_dn", &O::peak_dn, at_least(0), "mean peak level above the background"),
       option<O>("flicker", &O::flicker, at_least(0),
                 "relative standard deviation of the brightness"),
       option<O>("flicker_hz", &O::flicker_hz, positive(), "dominant flicker frequency"),
       option<O>("speed_px_per_s", &O::speed_px_per_s, at_least(0), "peak drift speed")}};
  return s;
}

const OptionSection<GlintOptions>& glint_options_section() {
  using O = GlintOptions;
  static const OptionSection<O> s{
      "glints",
      {option<O>("count", &O::count, in_range(0, 4096), "sites per camera"),
       option<O>("sigma_px", &O::sigma_px, positive(), "footprint"),
       option<O>("peak_dn", &O::peak_dn, at_least(0),
                 "brightest glint; each site draws 0.5 to 1 times it"),
       option<O>("probability", &O::probability, in_range(0, 1),
                 "chance that a site is lit in a frame")}};
  return s;
}

const OptionSection<ReflectionOptions>& reflection_options_section() {
  using O = ReflectionOptions;
  static const OptionSection<O> s{
      "reflections",
      {option<O>("fraction", &O::fraction, in_range(0, 1),
                 "share of the spots that have a reflection (chosen once from the seed)"),
       option<O>("gain", &O::gain, at_least(0), "flux of the duplicate relative to its spot"),
       option<O>("offset_mm", &O::offset_mm, at_least(0),
                 "distance from the spot on the wall (direction fixed per spot by the seed)"),
       option<O>("widen", &O::widen, positive(), "footprint sigma relative to the spot's")}};
  return s;
}

std::string PlumeOptions::check() const {
  return check_options(plume_options_section(), *this);
}

std::string GlintOptions::check() const {
  return check_options(glint_options_section(), *this);
}

std::string ReflectionOptions::check() const {
  return check_options(reflection_options_section(), *this);
}

std::string MarkRenderOptions::check(const Rig& rig) const {
  std::string e = first_error(expect_non_negative("marks.wall_dn", wall_dn),
                              expect_fraction("marks.mark_reflectance", mark_reflectance),
                              expect_count("marks.supersample", supersample, 16));
  if (!e.empty()) return e;
  if (supersample < 1) return "marks.supersample: expected an integer in [1, 16], found 0";
  for (size_t i = 0; i < marks.size(); ++i) {
    const std::string key = "marks[" + std::to_string(i) + "]";
    if (marks[i].wall < 0 || marks[i].wall >= static_cast<int>(rig.walls.size()))
      return key + ".wall: expected the index of a wall of the rig, found " +
             std::to_string(marks[i].wall);
    if (e = expect_positive(key + ".radius_mm", marks[i].radius_mm); !e.empty()) return e;
  }
  return {};
}

std::string RenderOptions::check(const Rig& rig) const {
  std::string e = first_error(expect_positive("spot_sigma_px", spot_sigma_px),
                              expect_non_negative("spot_peak_dn", spot_peak_dn),
                              expect_fraction("drop_probability", drop_probability),
                              expect_non_negative("background_dn", background_dn),
                              expect_finite("gradient_dn", gradient_x_dn),
                              expect_finite("gradient_dn", gradient_y_dn),
                              expect_non_negative("read_noise_dn", read_noise_dn),
                              expect_non_negative("gain_dn_per_e", gain_dn_per_e),
                              expect_fraction("hot_pixel_fraction", hot_pixel_fraction),
                              expect_non_negative("hot_pixel_dn", hot_pixel_dn), plumes.check(),
                              glints.check(), reflections.check());
  if (!e.empty()) return e;
  for (size_t i = 0; i < occlusions.size(); ++i) {
    const WallOcclusion& o = occlusions[i];
    const std::string key = "occlusions[" + std::to_string(i) + "]";
    if (o.wall < 0 || o.wall >= static_cast<int>(rig.walls.size()))
      return key + ".wall: expected the index of a wall of the rig, found " +
             std::to_string(o.wall);
    if (!(o.x_min_mm < o.x_max_mm))
      return key + ".x_range_mm: expected [min, max] with min < max, found [" +
             format_number(o.x_min_mm) + ", " + format_number(o.x_max_mm) + "]";
    if (!(o.y_min_mm < o.y_max_mm))
      return key + ".y_range_mm: expected [min, max] with min < max, found [" +
             format_number(o.y_min_mm) + ", " + format_number(o.y_max_mm) + "]";
  }
  if (e = marks.check(rig); !e.empty()) return e;
  e = first_error(expect_positive("window_sigmas", window_sigmas),
                  expect_positive("blur_step_sigmas", blur_step_sigmas),
                  expect_count("max_subsamples", max_subsamples, 4096),
                  expect_count("noise_bank_log2", noise_bank_log2, 28));
  if (!e.empty()) return e;
  if (max_subsamples < 1) return "max_subsamples: expected at least 1, found 0";
  if (noise_bank_log2 < 12)
    return "noise_bank_log2: expected at least 12, found " + std::to_string(noise_bank_log2);
  return {};
}

const char* to_string(SpotState s) {
  switch (s) {
    case SpotState::kVisible:
      return "visible";
    case SpotState::kDropped:
      return "dropped";
    case SpotState::kOccluded:
      return "occluded";
    case SpotState::kOutsideImage:
      return "outside-image";
  }
  return "?";
}

const char* to_string(DistractorKind k) {
  switch (k) {
    case DistractorKind::kPlume:
      return "plume";
    case DistractorKind::kGlint:
      return "glint";
    case DistractorKind::kReflection:
      return "reflection";
  }
  return "?";
}

const char* to_string(RenderStatus s) {
  switch (s) {
    case RenderStatus::kOk:
      return "ok";
    case RenderStatus::kBadCamera:
      return "no such camera";
    case RenderStatus::kBadImage:
      return "image does not match the camera's size and pixel format";
  }
  return "?";
}

int64_t frame_period_ns(double rate_hz) {
  return static_cast<int64_t>(std::llround(1e9 / rate_hz));
}

// The scalar keys of the simulation section; its maps (plumes, glints, reflections) have their
// own sections and its occlusions are a list.
const OptionSection<SimulationOptions>& simulation_options_section() {
  using O = SimulationOptions;
  static const OptionSection<O> s{
      "simulation",
      {option<O>("spot_sigma_px", &O::spot_sigma_px, positive(),
                 "rendered spot footprint (Gaussian sigma)"),
       option<O>("spot_peak_dn", &O::spot_peak_dn, positive(), "spot peak above background"),
       option<O>("background_dn", &O::background_dn, at_least(0),
                 "background level at the image centre"),
       option<O>("read_noise_dn", &O::read_noise_dn, at_least(0), "sensor noise sigma"),
       option<O>("noise_3d_mm", &O::noise_3d_mm, at_least(0),
                 "Monte Carlo default 3D spot noise, per in-wall axis"),
       option<O>("noise_px", &O::noise_px, at_least(0),
                 "Monte Carlo default image-coordinate noise"),
       option<O>("frame_rate_hz", &O::frame_rate_hz, positive(),
                 "common time grid of the simulated cameras"),
       option<O>("duration_s", &O::duration_s, positive(), "default length of a simulated run"),
       option<O>("gain_dn_per_e", &O::gain_dn_per_e, at_least(0),
                 "sensor gain: shot-noise variance = gain * signal (DN²); 0 = no shot noise"),
       option<O>("gradient_dn", NumberPair<O>{&O::gradient_x_dn, &O::gradient_y_dn},
                 finite_number(),
                 "smooth illumination gradient: background change from the left to the right and "
                 "from the top to the bottom image edge (the background is `background_dn` at "
                 "the image centre)",
                 "`[x, y]`"),
       option<O>("hot_pixel_fraction", &O::hot_pixel_fraction, in_range(0, 1),
                 "share of fixed-pattern hot pixels (positions fixed by the seed)"),
       option<O>("hot_pixel_dn", &O::hot_pixel_dn, at_least(0),
                 "level of a hot pixel above the background (each draws 0.5 to 1.5 times it)"),
       option<O>("drop_probability", &O::drop_probability, in_range(0, 1),
                 "laser flicker: probability that a spot is missing from a frame")}};
  return s;
}

std::string SimulationOptions::check() const {
  if (std::string e = check_options(simulation_options_section(), *this); !e.empty()) return e;
  for (const std::string& e : {plumes.check(), glints.check(), reflections.check()})
    if (!e.empty()) return "simulation." + e;
  for (size_t i = 0; i < occlusions.size(); ++i)
    if (!(occlusions[i].x_min_mm < occlusions[i].x_max_mm &&
          occlusions[i].y_min_mm < occlusions[i].y_max_mm))
      return "simulation.occlusions[" + std::to_string(i) +
             "]: expected ranges [min, max] with min < max";
  return {};
}

RenderOptions SimulationOptions::render_options() const {
  RenderOptions o;
  o.spot_sigma_px = spot_sigma_px;
  o.spot_peak_dn = spot_peak_dn;
  o.drop_probability = drop_probability;
  o.background_dn = background_dn;
  o.gradient_x_dn = gradient_x_dn;
  o.gradient_y_dn = gradient_y_dn;
  o.read_noise_dn = read_noise_dn;
  o.gain_dn_per_e = gain_dn_per_e;
  o.hot_pixel_fraction = hot_pixel_fraction;
  o.hot_pixel_dn = hot_pixel_dn;
  o.plumes = plumes;
  o.glints = glints;
  o.reflections = reflections;
  o.occlusions = occlusions;
  return o;
}

}  // namespace planepose
