// Images and the spot detector (issue 4): background estimation robust to flames, one-pass
// connected regions, iterated windowed centroids with a per-spot uncertainty from the noise
// model, gates against false spots, and a tracking mode that searches only windows around
// predicted spots. Pure code over caller-owned image views: no threads, no I/O, and no
// allocation per frame once a detector has seen its first frames.
//
// Pixel coordinates: u right, v down, origin at the centre of the top-left pixel (docs/frames.md).
// Levels in results are in the image's own DN (0..255 for Mono8, 0..65535 for Mono16); levels
// in the options are on the 8-bit scale, as in the renderer, and scale with the format.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "planepose/core.hpp"
#include "planepose/options.hpp"

namespace planepose {

enum class PixelFormat { kMono8, kMono16 };
const char* to_string(PixelFormat f);
int bytes_per_pixel(PixelFormat f);
// Full-scale level of a format: 255 or 65535.
int full_scale(PixelFormat f);
// DN of the format per DN of the 8-bit scale: 1 or 256 (a left-aligned deeper ADC).
double level_scale(PixelFormat f);

// A caller-owned image buffer: rows of width pixels, `stride` bytes apart.
struct ImageView {
  uint8_t* data = nullptr;
  int width = 0, height = 0;
  std::ptrdiff_t stride = 0;  // bytes
  PixelFormat format = PixelFormat::kMono8;
  uint8_t* row(int y) const { return data + static_cast<std::ptrdiff_t>(y) * stride; }
  // Level of pixel (x, y) in the image's DN.
  int at(int x, int y) const {
    return format == PixelFormat::kMono8 ? row(y)[x] : reinterpret_cast<const uint16_t*>(row(y))[x];
  }
  bool valid() const {
    return data != nullptr && width > 0 && height > 0 &&
           stride >= static_cast<std::ptrdiff_t>(width) * bytes_per_pixel(format);
  }
};

// --- detector ---

struct DetectorOptions {
  // Expected footprint: Gaussian sigma at the image centre for a spot at normal incidence.
  double spot_sigma_px = 1.5;
  // A pixel belongs to a blob when it stands this many noise sigmas above the local background.
  double threshold_sigma = 5.0;
  int min_area_px = 3;    // blobs with fewer pixels above threshold are noise or hot pixels
  int max_area_px = 400;  // larger ones are glare or flames (spots inside them are still sought)
  // Centroid window half-size; 0 picks ceil(4 * spot_sigma_px).
  int window_radius_px = 0;
  // Background mesh: tiles of this size, robust statistics (median, lower-half sigma) of a
  // sample of their pixels, interpolated bilinearly between tile centres.
  int tile_px = 16;
  // Noise model: variance of a pixel = sigma_background^2 + gain * signal (8-bit scale, DN/e-).
  double gain_dn_per_e = 0.05;
  // Pixels at or above this level are saturated (8-bit scale; 0: 255, i.e. 65280 in Mono16).
  double saturation_dn = 0.0;
  // Shape gates, against the expected footprint (adaptive second moments of the background-
  // subtracted window, deconvolved from the window): the spot's minor sigma must lie within
  // [min_sigma_ratio, max_sigma_ratio] x expected (narrower: glints, hot pixels; wider:
  // reflections, flame texture; motion blur stretches only the major axis), and major / minor
  // may not exceed max_elongation (streaks).
  double min_sigma_ratio = 0.6;
  double max_sigma_ratio = 1.35;
  double max_elongation = 3.0;  // a streak over ~15 px no longer fits the default window
  // Peak / flux of a Gaussian is 1 / (2 pi sigma^2); a spot outside [1/k, k] x that is rejected.
  double peak_flux_tolerance = 2.5;
  // Tracking mode: half-size of the search window around each predicted spot.
  int track_radius_px = 10;
  // Capacity of one frame's results; further spots are not reported and the result says so.
  int max_spots = 512;
  // Iterated windowed centroid: stop when a step is below tolerance_px or after max_iterations.
  double tolerance_px = 1e-4;
  int max_iterations = 20;

  int effective_window_radius() const;
  double saturation_level(PixelFormat f) const;  // in the format's DN
  // Empty when consistent, else "KEY: what was expected, found ..." (keys as in the config).
  std::string check() const;
};

// The `detector` section of the config: keys, rules, defaults, docs (options.hpp).
const OptionSection<DetectorOptions>& detector_options_section();

// Why a blob did not become a spot.
enum class BlobReason : int8_t {
  kSpot = 0,
  kTooSmall,        // fewer than min_area_px pixels above threshold
  kTooLarge,        // more than max_area_px pixels and no spot-shaped peak inside
  kTooSharp,        // narrower than the footprint: glint, hot pixel, cosmic
  kTooWide,         // wider than the footprint: reflection, plume texture
  kElongated,       // major / minor sigma above max_elongation
  kPeakFlux,        // peak / flux not that of the footprint
  kEdge,            // its window leaves the image
  kNoConvergence,   // the windowed centroid wandered out of its window or did not settle
  kSaturatedNoRim,  // saturated and too few unsaturated pixels around it to fit
  kDuplicate,       // converged onto a spot already reported
  kFaint,           // below threshold_sigma over its own local background and noise
};
const char* to_string(BlobReason r);

struct Spot {
  Vec2 pixel = Vec2::Zero();  // centroid (u, v)
  double sigma_u_px = 0.0;    // 1-sigma uncertainty of the centroid from the noise model
  double sigma_v_px = 0.0;
  double cov_uv_px2 = 0.0;
  double flux_dn = 0.0;         // background-subtracted signal in the window
  double peak_dn = 0.0;         // brightest background-subtracted pixel
  double background_dn = 0.0;   // local background level at the centroid
  double noise_dn = 0.0;        // local background noise sigma
  double snr = 0.0;             // flux / its noise
  double sigma_major_px = 0.0;  // footprint from second moments
  double sigma_minor_px = 0.0;
  double major_angle_rad = 0.0;  // from the u axis
  int area_px = 0;               // pixels above threshold
  int saturated_px = 0;
  bool saturated = false;  // position from a Gaussian fit to the unsaturated rim
  int iterations = 0;
  int window = -1;  // tracking window it was found in; -1 in full-frame mode
};

struct RejectedBlob {
  Vec2 pixel = Vec2::Zero();  // peak pixel, or the centroid where one was computed
  int area_px = 0;
  double peak_dn = 0.0;
  double flux_dn = 0.0;
  double sigma_major_px = 0.0;
  double sigma_minor_px = 0.0;
  BlobReason reason = BlobReason::kTooSmall;
};

enum class DetectStatus : int8_t {
  kOk = 0,
  kBadImage,  // null data, non-positive size or too small a stride
  kOverflow,  // more than max_spots candidates: the frame is glare; results are partial
};
const char* to_string(DetectStatus s);

struct DetectionResult {
  std::vector<Spot> spots;
  std::vector<RejectedBlob> rejected;  // the first 4 x max_spots of them
  int rejected_total = 0;              // every rejected blob, listed or not
  int blobs = 0;                       // connected regions found (or windows searched, tracking)
  double background_dn = 0.0;          // median background of the frame (or of the windows)
  double noise_dn = 0.0;               // median background noise sigma
  void clear() {
    spots.clear();
    rejected.clear();
    rejected_total = 0;
    blobs = 0;
    background_dn = noise_dn = 0.0;
  }
};

// Where to look in tracking mode: a predicted spot position.
struct TrackingWindow {
  Vec2 center = Vec2::Zero();
  int radius_px = 0;  // 0: options.track_radius_px
};

class SpotDetector {
 public:
  // Throws std::invalid_argument when options.check() fails (start-up only).
  explicit SpotDetector(const DetectorOptions& options);
  ~SpotDetector();
  SpotDetector(SpotDetector&&) noexcept;
  SpotDetector& operator=(SpotDetector&&) noexcept;
  SpotDetector(const SpotDetector&) = delete;
  SpotDetector& operator=(const SpotDetector&) = delete;

  // Full-frame detection. `out` is cleared and filled; it stops allocating once it has held
  // one frame's results, as does the detector for one image size.
  DetectStatus detect(const ImageView& image, DetectionResult* out);
  // Tracking mode: searches only the windows (each spot's `window` says which one found it).
  // A window with no spot in it is simply absent from the results; the caller falls back to
  // detect() when a spot it expects is lost.
  DetectStatus detect_windows(const ImageView& image, std::span<const TrackingWindow> windows,
                              DetectionResult* out);

  const DetectorOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Cramér-Rao bound on the position of a pixel-integrated Gaussian spot (per axis, px) under
// read noise `read_noise_dn` plus shot noise gain * signal (same DN as the levels): the
// yardstick the centroid tests and benchmarks report against.
double centroid_crlb_px(double sigma_px, double peak_dn, double background_dn, double read_noise_dn,
                        double gain_dn_per_e, double phase_u = 0.0, double phase_v = 0.0);

}  // namespace planepose
