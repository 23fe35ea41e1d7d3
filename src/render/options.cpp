// Checks of the render options and names of the truth enumerations. Messages name the option
// as the config's simulation section spells it, so that the loader can point at its line.
#include <cmath>
#include <cstdio>
#include <string>

#include "planepose/core.hpp"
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

std::string PlumeOptions::check() const {
  return first_error(expect_count("plumes.count", count, 64),
                     expect_positive("plumes.radius_px", radius_px),
                     expect_non_negative("plumes.peak_dn", peak_dn),
                     expect_non_negative("plumes.flicker", flicker),
                     expect_positive("plumes.flicker_hz", flicker_hz),
                     expect_non_negative("plumes.speed_px_per_s", speed_px_per_s));
}

std::string GlintOptions::check() const {
  return first_error(expect_count("glints.count", count, 4096),
                     expect_positive("glints.sigma_px", sigma_px),
                     expect_non_negative("glints.peak_dn", peak_dn),
                     expect_fraction("glints.probability", probability));
}

std::string ReflectionOptions::check() const {
  return first_error(expect_fraction("reflections.fraction", fraction),
                     expect_non_negative("reflections.gain", gain),
                     expect_non_negative("reflections.offset_mm", offset_mm),
                     expect_positive("reflections.widen", widen));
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

std::string SimulationOptions::check() const {
  const std::pair<const char*, double> positive[] = {{"simulation.spot_sigma_px", spot_sigma_px},
                                                     {"simulation.spot_peak_dn", spot_peak_dn},
                                                     {"simulation.frame_rate_hz", frame_rate_hz},
                                                     {"simulation.duration_s", duration_s}};
  for (const auto& [name, v] : positive)
    if (auto e = expect_positive(name, v); !e.empty()) return e;
  const std::pair<const char*, double> non_negative[] = {
      {"simulation.background_dn", background_dn}, {"simulation.read_noise_dn", read_noise_dn},
      {"simulation.noise_3d_mm", noise_3d_mm},     {"simulation.noise_px", noise_px},
      {"simulation.gain_dn_per_e", gain_dn_per_e}, {"simulation.hot_pixel_dn", hot_pixel_dn}};
  for (const auto& [name, v] : non_negative)
    if (auto e = expect_non_negative(name, v); !e.empty()) return e;
  if (!std::isfinite(gradient_x_dn) || !std::isfinite(gradient_y_dn))
    return "simulation.gradient_dn: expected 2 finite numbers";
  const std::pair<const char*, double> fractions[] = {
      {"simulation.hot_pixel_fraction", hot_pixel_fraction},
      {"simulation.drop_probability", drop_probability}};
  for (const auto& [name, v] : fractions)
    if (!(v >= 0.0 && v <= 1.0))
      return std::string(name) + ": expected a number in [0, 1], found " + format_number(v);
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
