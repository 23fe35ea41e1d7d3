// Pixel formats and the detector's options.
#include <cmath>

#include "planepose/image.hpp"

namespace planepose {

const char* to_string(PixelFormat f) {
  return f == PixelFormat::kMono8 ? "Mono8" : "Mono16";
}

int bytes_per_pixel(PixelFormat f) {
  return f == PixelFormat::kMono8 ? 1 : 2;
}

int full_scale(PixelFormat f) {
  return f == PixelFormat::kMono8 ? 255 : 65535;
}

double level_scale(PixelFormat f) {
  return f == PixelFormat::kMono8 ? 1.0 : 256.0;
}

int DetectorOptions::effective_window_radius() const {
  return window_radius_px > 0 ? window_radius_px : static_cast<int>(std::ceil(4.0 * spot_sigma_px));
}

double DetectorOptions::saturation_level(PixelFormat f) const {
  // A deeper ADC left-aligned in Mono16 tops out at 255 x 256 or a little above.
  const double level = (saturation_dn > 0 ? saturation_dn : 255.0) * level_scale(f);
  return std::min<double>(full_scale(f), level);
}

const OptionSection<DetectorOptions>& detector_options_section() {
  using O = DetectorOptions;
  static const OptionSection<O> section{
      "detector",
      {
          option<O>("spot_sigma_px", &O::spot_sigma_px, positive(),
                    "expected Gaussian footprint sigma of a spot at normal incidence, image centre",
                    "number in (0, 16]"),
          option<O>("threshold_sigma", &O::threshold_sigma, positive(),
                    "a pixel belongs to a blob when it stands this many noise sigmas above the "
                    "local background"),
          option<O>("min_area_px", &O::min_area_px, at_least(1),
                    "blobs with fewer pixels above threshold are noise or hot pixels "
                    "(`too-small`)"),
          option<O>("max_area_px", &O::max_area_px, any_value(),
                    "larger blobs are glare or flames (`too-large`); spot-shaped peaks inside "
                    "them are still sought",
                    "integer >= `min_area_px`"),
          option<O>("window_radius_px", &O::window_radius_px, at_least(0, "0: 4 sigma"),
                    "half-size of the centroid window; `0` = `ceil(4 * spot_sigma_px)` (6 px at "
                    "sigma 1.5); at most 64",
                    "integer >= 0"),
          option<O>("tile_px", &O::tile_px, at_least(4),
                    "background mesh: tiles of this size, robust statistics (median, lower-half "
                    "sigma) per tile, interpolated bilinearly between tile centres"),
          option<O>("gain_dn_per_e", &O::gain_dn_per_e, at_least(0),
                    "noise model: variance of a pixel = background sigma² + gain * signal (DN²); "
                    "gives each spot's centroid uncertainty and SNR"),
          option<O>("saturation_dn", &O::saturation_dn, at_least(0, "0: full scale"),
                    "pixels at or above this level are saturated (their spot is fitted from its "
                    "unsaturated rim); `0` = the format's full scale",
                    "number >= 0"),
          option<O>("min_sigma_ratio", &O::min_sigma_ratio, positive(),
                    "a spot's minor footprint sigma below this times `spot_sigma_px` is a glint, "
                    "hot pixel or cosmic (`too-sharp`)"),
          option<O>("max_sigma_ratio", &O::max_sigma_ratio, any_value(),
                    "its major sigma above this times `spot_sigma_px` is a reflection or plume "
                    "texture (`too-wide`)",
                    "number >= `min_sigma_ratio`"),
          option<O>("max_elongation", &O::max_elongation, at_least(1),
                    "major / minor sigma above this is a streak (`elongated`)"),
          option<O>("peak_flux_tolerance", &O::peak_flux_tolerance, at_least(1),
                    "peak / flux of a Gaussian is 1 / (2 pi sigma²); a blob outside [1/k, k] "
                    "times that is rejected (`peak-flux`)"),
          option<O>("track_radius_px", &O::track_radius_px, at_least(2),
                    "tracking mode: half-size of the search window around each predicted spot"),
          option<O>("max_spots", &O::max_spots, at_least(1),
                    "capacity of one frame's results; beyond it the frame is reported as "
                    "overflowing (glare)"),
          option<O>("tolerance_px", &O::tolerance_px, positive(),
                    "iterated windowed centroid: stop when a step is shorter than this"),
          option<O>("max_iterations", &O::max_iterations, at_least(1),
                    "... or after this many iterations (`no-convergence` if it has not settled)"),
      },
      [](const O& o) -> OptionError {
        if (o.max_area_px < o.min_area_px)
          return {"max_area_px",
                  "expected an integer >= min_area_px = " + std::to_string(o.min_area_px) +
                      ", found " + std::to_string(o.max_area_px)};
        if (o.max_sigma_ratio < o.min_sigma_ratio || !std::isfinite(o.max_sigma_ratio))
          return {"max_sigma_ratio", "expected a number >= min_sigma_ratio, found " +
                                         format_number(o.max_sigma_ratio)};
        if (o.effective_window_radius() > 64)
          return {"window_radius_px",
                  "expected at most 64 px, found " + std::to_string(o.effective_window_radius())};
        if (o.spot_sigma_px > 16)
          return {"spot_sigma_px",
                  "expected at most 16 px, found " + format_number(o.spot_sigma_px)};
        return {};
      }};
  return section;
}

std::string DetectorOptions::check() const {
  return check_options(detector_options_section(), *this);
}

const char* to_string(BlobReason r) {
  switch (r) {
    case BlobReason::kSpot:
      return "spot";
    case BlobReason::kTooSmall:
      return "too-small";
    case BlobReason::kTooLarge:
      return "too-large";
    case BlobReason::kTooSharp:
      return "too-sharp";
    case BlobReason::kTooWide:
      return "too-wide";
    case BlobReason::kElongated:
      return "elongated";
    case BlobReason::kPeakFlux:
      return "peak-flux";
    case BlobReason::kEdge:
      return "edge";
    case BlobReason::kNoConvergence:
      return "no-convergence";
    case BlobReason::kSaturatedNoRim:
      return "saturated-no-rim";
    case BlobReason::kDuplicate:
      return "duplicate";
    case BlobReason::kFaint:
      return "faint";
  }
  return "?";
}

const char* to_string(DetectStatus s) {
  switch (s) {
    case DetectStatus::kOk:
      return "ok";
    case DetectStatus::kBadImage:
      return "bad-image";
    case DetectStatus::kOverflow:
      return "overflow";
  }
  return "?";
}

}  // namespace planepose
