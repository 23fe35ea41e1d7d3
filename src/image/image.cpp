// Pixel formats and the detector's options.
#include <cmath>
#include <sstream>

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

namespace {

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string positive(const char* key, double v) {
  return check_positive("detector", key, v);
}

std::string at_least(const char* key, double v, double lo, const char* what) {
  return check_at_least("detector", key, v, lo, what);
}

}  // namespace

int DetectorOptions::effective_window_radius() const {
  return window_radius_px > 0 ? window_radius_px : static_cast<int>(std::ceil(4.0 * spot_sigma_px));
}

double DetectorOptions::saturation_level(PixelFormat f) const {
  // A deeper ADC left-aligned in Mono16 tops out at 255 x 256 or a little above.
  const double level = (saturation_dn > 0 ? saturation_dn : 255.0) * level_scale(f);
  return std::min<double>(full_scale(f), level);
}

std::string DetectorOptions::check() const {
  for (const auto& e : {
           positive("spot_sigma_px", spot_sigma_px),
           positive("threshold_sigma", threshold_sigma),
           at_least("min_area_px", min_area_px, 1, "an integer >= 1"),
           at_least("max_area_px", max_area_px, min_area_px,
                    ("an integer >= min_area_px = " + std::to_string(min_area_px)).c_str()),
           at_least("window_radius_px", window_radius_px, 0, "an integer >= 0 (0: 4 sigma)"),
           at_least("tile_px", tile_px, 4, "an integer >= 4"),
           at_least("gain_dn_per_e", gain_dn_per_e, 0, "a number >= 0"),
           at_least("saturation_dn", saturation_dn, 0, "a number >= 0 (0: full scale)"),
           positive("min_sigma_ratio", min_sigma_ratio),
           at_least("max_sigma_ratio", max_sigma_ratio, min_sigma_ratio,
                    "a number >= min_sigma_ratio"),
           at_least("max_elongation", max_elongation, 1, "a number >= 1"),
           at_least("peak_flux_tolerance", peak_flux_tolerance, 1, "a number >= 1"),
           at_least("track_radius_px", track_radius_px, 2, "an integer >= 2"),
           at_least("max_spots", max_spots, 1, "an integer >= 1"),
           positive("tolerance_px", tolerance_px),
           at_least("max_iterations", max_iterations, 1, "an integer >= 1"),
       })
    if (!e.empty()) return e;
  if (effective_window_radius() > 64)
    return "detector.window_radius_px: expected at most 64 px, found " +
           std::to_string(effective_window_radius());
  if (spot_sigma_px > 16)
    return "detector.spot_sigma_px: expected at most 16 px, found " + num(spot_sigma_px);
  return {};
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
