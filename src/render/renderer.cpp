// The spot renderer. A frame is built in four passes:
//   1. flat field: background + gradient + read and background shot noise, from a seeded noise
//      bank read at per-row random offsets (an add and a multiply per pixel, no random draws);
//   2. signal: spots, reflections, glints and plumes accumulated in a float canvas, only inside
//      their windows;
//   3. compose: inside those windows only, the pixel is rebuilt from the same flat value plus the
//      signal and its shot noise, then quantised and clipped;
//   4. hot pixels, then the windows of the canvas are zeroed again for the next frame.
// Every random choice is a counter-based hash of (seed, camera, instant, index), so a frame
// does not depend on which frames were rendered before it, or on which thread renders it.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "planepose/render.hpp"

namespace planepose {

namespace {

// --- counter-based randomness ---

constexpr uint64_t kGolden = 0x9e3779b97f4a7c15ull;

// splitmix64's finaliser: a bijection with full avalanche, good enough for simulation draws.
inline uint64_t mix64(uint64_t x) {
  x += kGolden;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
inline uint64_t hash(uint64_t key, uint64_t v) {
  return mix64(key ^ mix64(v));
}
inline double uniform(uint64_t h) {  // [0, 1)
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

enum Tag : uint64_t {
  kTagBank = 1,
  kTagFrame,
  kTagHot,
  kTagDrop,
  kTagGlintSite,
  kTagGlintLit,
  kTagPlume,
  kTagReflection,
};

// Bank samples are z * 2^12 in int16 (|z| < 8: a Gaussian beyond 8 sigma has probability 1e-15).
constexpr int kZShift = 12;
constexpr float kZScale = 1.0f / (1 << kZShift);
// Pixels of a row that share one flat-noise sigma: the background gradient changes it by a few
// 1e-3 over 32 px, far below what a 5 % variance check (or a detector) resolves.
constexpr int kSegment = 32;
// Levels are kept in 1/256 of an 8-bit DN: the Mono16 scale, and sub-DN resolution for Mono8.
constexpr double kDn16 = 256.0;
constexpr double kTwoPi = 2.0 * kPi;

struct Rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // [x0, x1) x [y0, y1)
  int width() const { return x1 - x0; }
  bool empty() const { return x1 <= x0 || y1 <= y0; }
};

// Gauss-Legendre rules on [-0.5, 0.5], weights summing to 1: exact for polynomials of degree
// 2n-1. Integrating a Gaussian of scale l over a pixel they are off by at most 7e-6 (n = 3,
// l >= 1 px; 7e-7 at 1.5 px) and 1.4e-5 (n = 4, l >= 0.5 px) of the peak pixel, below the
// 1/256 DN quantisation of a 200 DN spot.
struct Quadrature {
  int n;
  double x[4];
  double w[4];
};
constexpr Quadrature kGauss3 = {
    3, {-0.3872983346207417, 0.0, 0.3872983346207417, 0}, {5.0 / 18, 8.0 / 18, 5.0 / 18, 0}};
constexpr Quadrature kGauss4 = {
    4,
    {-0.4305681557970263, -0.1699905217924281, 0.1699905217924281, 0.4305681557970263},
    {0.1739274225687269, 0.3260725774312731, 0.3260725774312731, 0.1739274225687269}};

// Image-plane covariance of a footprint, px^2.
struct Cov {
  double a = 1, b = 0, c = 1;  // [[a, b], [b, c]]
};

struct HotPixel {
  uint32_t index;
  float level_dn;
};

struct GlintSite {
  Vec2 pixel;
  double peak_dn;
};

struct Plume {
  Vec2 anchor;
  double drift_hz[2], drift_phase[2], drift_amp[2];
  double flicker_hz[3], flicker_phase[3];
  double lobe_angle[2], lobe_rate[2];
};

// One spot (disk, beam, end) during one frame.
struct SpotWork {
  bool dropped = false;
  bool reference = false;  // has a hit on this camera's wall at mid-exposure (or t0 / t1)
  Vec3 point_in_wall = Vec3::Zero();
  Vec3 dir_in_wall = Vec3::UnitZ();
  Vec2 pixel = Vec2::Zero();
  Cov cov;
  double sigma_minor = 0;
  double path_px = 0;
  int visible = 0;   // sub-samples that reach the wall unoccluded, in front of the camera
  int occluded = 0;  // sub-samples whose hit is in an occluded region
};

struct CameraState {
  int index = -1;  // into Rig::cameras
  int wall = -1;
  int width = 0, height = 0;
  PixelFormat format = PixelFormat::kMono8;
  int64_t exposure_ns = 0;
  double level_gain = 1;  // the camera's gain_db, linear
  double shot_k = 0;      // shot-noise variance per DN of signal
  double sigma_wall_mm = 1;
  int segments = 0;
  // Background in 1/65536 DN: level at pixel (0, 0) and steps per pixel along x and y. Computed,
  // not stored: a stored map would double the memory traffic of the flat pass.
  int32_t bg0 = 0, bg_dx = 0, bg_dy = 0;
  std::vector<int32_t> sigma;  // per row segment: flat-noise sigma in 1/256 DN
  std::vector<HotPixel> hot;
  std::vector<GlintSite> glints;
  std::vector<Plume> plumes;
  std::vector<Vec2> reflection_offset;  // per label, wall mm; zero: none
  // Per-frame scratch, sized once.
  std::vector<uint32_t> offsets;  // per row: flat-noise and shot-noise bank offsets
  std::vector<float> canvas;      // signal in DN; zero outside a frame's windows
  std::vector<float> window;      // one footprint
  std::vector<double> edges;      // erf at pixel edges of one window row
  std::vector<float> lobe_x;      // one plume lobe along x (separable)
  std::vector<Rect> rects;
  std::vector<SpotWork> work;   // per label
  std::vector<Vec2> sub_pixel;  // per label x sub-sample
  std::vector<Vec2> sub_wall;   // per label x sub-sample: hit on the wall, mm
  std::vector<uint8_t> sub_ok;  // per label x sub-sample
  std::vector<Vec2> centres;    // one footprint's sub-sample centres
};

struct WindowStats {
  double flux = 0, peak = 0;
  Vec2 centroid = Vec2::Zero();
};

}  // namespace

struct Renderer::Impl {
  Rig rig;
  RenderOptions options;
  uint64_t seed = 0;
  std::vector<int16_t> bank;
  uint32_t bank_span = 0;  // offsets are drawn in [0, bank_span)
  std::vector<SpotLabel> labels;
  std::vector<CameraState> cams;

  Impl(const Rig& r, const RenderOptions& o, uint64_t s);
  RenderStatus render(int c, int64_t t0, int64_t t1, const PoseFunction& pose, const ImageView& out,
                      FrameTruth* truth);

 private:
  void build_bank();
  void build_camera(int c);
  bool hit(const Line3& beam, int end, int* wall, Vec3* in_wall, Vec3* dir_in_wall) const;
  bool spot_hit(int label, const Rigid3& world_from_body, int* wall, Vec3* in_wall,
                Vec3* dir_in_wall) const;
  bool footprint(const CameraState& cs, const Vec3& p, const Vec3& dir, Cov* cov) const;
  bool occluded(int wall, const Vec3& p) const;

  void flat(CameraState& cs, const ImageView& out) const;
  Rect window_of(const CameraState& cs, const Vec2* centres, int n, const Cov& cov) const;
  void integrate(CameraState& cs, const Rect& r, const Vec2* centres, int n, double flux_each,
                 const Cov& cov) const;
  WindowStats commit_window(CameraState& cs, const Rect& r) const;
  WindowStats draw(CameraState& cs, const Vec2* centres, int n, double flux_each,
                   const Cov& cov) const;
  void spots(CameraState& cs, int c, int64_t t0, int64_t t1, const PoseFunction& pose,
             FrameTruth* truth) const;
  void glints(CameraState& cs, int c, uint64_t frame_key, FrameTruth* truth) const;
  void plumes(CameraState& cs, int c, int64_t t_ns, FrameTruth* truth) const;
  void compose(CameraState& cs, const ImageView& out) const;
  void lit_wall(CameraState& cs, uint64_t frame_key, const ImageView& out) const;
};

namespace {

// The flat-field pass (below) under ThreadSanitizer: not instrumented. It reads the immutable
// noise bank and writes the caller's rows, nothing another thread can touch during render();
// the hand-over of those rows to other threads happens outside it and is checked. Instrumented,
// its 2.6 M accesses per frame made one render cost ~55 ms, too slow for the simulated cameras
// of the live tests. GCC inlines only between functions of the same sanitizer attributes, so
// the whole call chain of the pass carries it.
#if PLANEPOSE_TSAN
#define PLANEPOSE_PIXEL_KERNEL __attribute__((no_sanitize("thread")))
#else
#define PLANEPOSE_PIXEL_KERNEL
#endif

// std::clamp, which would not be inlined into the kernels above (different attributes).
PLANEPOSE_PIXEL_KERNEL inline int32_t clamp_to(int32_t v, int32_t lo, int32_t hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

// Pixel value in 1/256 DN of the flat field; the compose pass recomputes exactly this number, so
// a pixel without signal is bit-identical whichever pass wrote it.
// Background of a pixel in 1/256 DN, from the fixed-point plane of CameraState.
PLANEPOSE_PIXEL_KERNEL inline int32_t background16(int32_t row_level, int32_t dx, int x) {
  return clamp_to((row_level + x * dx + 128) >> 8, 0, 65535);
}

PLANEPOSE_PIXEL_KERNEL inline int32_t flat_value(int32_t base, int16_t z, int32_t sigma) {
  constexpr int32_t kHalf = 1 << (kZShift - 1);  // round, not floor: no bias in the mean
  return base + ((static_cast<int32_t>(z) * sigma + kHalf) >> kZShift);
}

inline int32_t with_signal(int32_t flat, float signal, int16_t z, float shot_k) {
  const float noisy = signal + std::sqrt(shot_k * signal) * (static_cast<float>(z) * kZScale);
  return flat + static_cast<int32_t>(std::floor(static_cast<float>(kDn16) * noisy + 0.5f));
}

PLANEPOSE_PIXEL_KERNEL inline uint8_t to_mono8(int32_t v) {
  return static_cast<uint8_t>(clamp_to((v + 128) >> 8, 0, 255));
}
PLANEPOSE_PIXEL_KERNEL inline uint16_t to_mono16(int32_t v) {
  return static_cast<uint16_t>(clamp_to(v, 0, 65535));
}

inline void store(const ImageView& out, int x, int y, int32_t v) {
  if (out.format == PixelFormat::kMono8)
    out.row(y)[x] = to_mono8(v);
  else
    reinterpret_cast<uint16_t*>(out.row(y))[x] = to_mono16(v);
}

// The flat-field pass is most of a frame's cost. Integer arithmetic gives the same bytes on any
// instruction set, so an AVX2 clone (chosen at load time) is safe for determinism. Not under
// ThreadSanitizer: the clone's ifunc resolver runs before the TSan runtime starts and crashes.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !PLANEPOSE_TSAN
#define PLANEPOSE_FLAT_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define PLANEPOSE_FLAT_CLONES
#endif

template <class Pixel>
PLANEPOSE_PIXEL_KERNEL inline void store_flat(int32_t v, Pixel* out) {
  if constexpr (sizeof(Pixel) == 1)
    *out = to_mono8(v);
  else
    *out = to_mono16(v);
}

template <class Pixel>
PLANEPOSE_PIXEL_KERNEL inline void flat_row_impl(int32_t row_level, int32_t dx, const int16_t* z,
                                                 const int32_t* sigma, int w, Pixel* out) {
  int x0 = 0, s = 0;
  // Whole segments with a constant trip count: the compiler unrolls them into full vectors with
  // no remainder handling (twice as fast as a variable bound, measured).
  for (; x0 + kSegment <= w; x0 += kSegment, ++s) {
    const int32_t sd = sigma[s], level = row_level + x0 * dx;
    const int16_t* zs = z + x0;
    Pixel* o = out + x0;
    for (int x = 0; x < kSegment; ++x)
      store_flat(flat_value(background16(level, dx, x), zs[x], sd), o + x);
  }
  for (int x = x0; x < w; ++x)
    store_flat(flat_value(background16(row_level, dx, x), z[x], sigma[s]), out + x);
}

PLANEPOSE_FLAT_CLONES PLANEPOSE_PIXEL_KERNEL void flat_row(int32_t row_level, int32_t dx,
                                                           const int16_t* z, const int32_t* sigma,
                                                           int w, uint8_t* out) {
  flat_row_impl(row_level, dx, z, sigma, w, out);
}
PLANEPOSE_FLAT_CLONES PLANEPOSE_PIXEL_KERNEL void flat_row(int32_t row_level, int32_t dx,
                                                           const int16_t* z, const int32_t* sigma,
                                                           int w, uint16_t* out) {
  flat_row_impl(row_level, dx, z, sigma, w, out);
}

// Axes of a 2x2 covariance: sigma major, sigma minor, angle of the major axis.
void axes(const Cov& c, double* major, double* minor, double* angle) {
  const double m = 0.5 * (c.a + c.c);
  const double d = std::sqrt(0.25 * (c.a - c.c) * (c.a - c.c) + c.b * c.b);
  *major = std::sqrt(std::max(m + d, 0.0));
  *minor = std::sqrt(std::max(m - d, 0.0));
  *angle = 0.5 * std::atan2(2.0 * c.b, c.a - c.c);
}

}  // namespace

Renderer::Impl::Impl(const Rig& r, const RenderOptions& o, uint64_t s)
    : rig(r), options(o), seed(s) {
  if (const std::string e = options.check(rig); !e.empty())
    throw std::invalid_argument("render options: " + e);
  for (size_t d = 0; d < rig.target.disks.size(); ++d)
    for (size_t b = 0; b < rig.target.disks[d].beam_directions_in_body.size(); ++b)
      for (int end : {+1, -1}) labels.push_back({static_cast<int>(d), static_cast<int>(b), end});
  build_bank();
  cams.resize(rig.cameras.size());
  for (size_t c = 0; c < rig.cameras.size(); ++c) build_camera(static_cast<int>(c));
}

void Renderer::Impl::build_bank() {
  const size_t n = size_t{1} << options.noise_bank_log2;
  int max_width = 1;
  for (const Camera& c : rig.cameras) max_width = std::max(max_width, c.model.width);
  // Rows start at random offsets: the bank must be much longer than a row for rows to differ.
  if (n < 16 * static_cast<size_t>(max_width))
    throw std::invalid_argument(
        "render options: noise_bank_log2 = " + std::to_string(options.noise_bank_log2) +
        " gives fewer than 16 rows of the widest camera (" + std::to_string(max_width) + " px)");
  bank.resize(n);
  bank_span = static_cast<uint32_t>(n - static_cast<size_t>(max_width));
  const uint64_t key = hash(seed, kTagBank);
  for (size_t i = 0; i < n; i += 2) {
    // Box-Muller on two hashed uniforms; u1 in (0, 1] keeps the log finite.
    const double u1 = 1.0 - uniform(hash(key, i));
    const double u2 = uniform(hash(key, i + 1));
    const double rad = std::sqrt(-2.0 * std::log(u1));
    const double z[2] = {rad * std::cos(kTwoPi * u2), rad * std::sin(kTwoPi * u2)};
    for (int k = 0; k < 2; ++k) {
      const double q = std::clamp(z[k], -7.999, 7.999) * (1 << kZShift);
      bank[i + static_cast<size_t>(k)] = static_cast<int16_t>(std::lround(q));
    }
  }
}

void Renderer::Impl::build_camera(int c) {
  const Camera& cam = rig.cameras[static_cast<size_t>(c)];
  CameraState& cs = cams[static_cast<size_t>(c)];
  const RenderOptions& o = options;
  cs.index = c;
  cs.wall = cam.wall;
  cs.width = cam.model.width;
  cs.height = cam.model.height;
  cs.format = cam.pixel_format;
  cs.exposure_ns = static_cast<int64_t>(std::llround(cam.exposure_us * 1e3));
  cs.level_gain = std::pow(10.0, cam.gain_db / 20.0);
  cs.shot_k = cs.level_gain * o.gain_dn_per_e;
  const int w = cs.width, h = cs.height;
  const size_t pixels = static_cast<size_t>(w) * static_cast<size_t>(h);

  // Background and flat-noise sigma. The gradient runs linearly across the image.
  auto background = [&](double x, double y) {
    const double fx = w > 1 ? x / (w - 1) - 0.5 : 0.0;
    const double fy = h > 1 ? y / (h - 1) - 0.5 : 0.0;
    return std::max(
        0.0, cs.level_gain * (o.background_dn + o.gradient_x_dn * fx + o.gradient_y_dn * fy));
  };
  // Fixed point 1/65536 DN; each term is capped at 2^29 so that no sum overflows (levels that
  // large are saturated anyway).
  constexpr double kFix = 65536.0, kCap = 536870912.0;
  auto fix = [&](double dn, double span) {
    return static_cast<int32_t>(std::clamp(std::round(kFix * dn), -kCap / span, kCap / span));
  };
  const double gx = w > 1 ? o.gradient_x_dn / (w - 1) : 0.0;
  const double gy = h > 1 ? o.gradient_y_dn / (h - 1) : 0.0;
  cs.bg0 = fix(cs.level_gain * (o.background_dn - 0.5 * o.gradient_x_dn * (w > 1) -
                                0.5 * o.gradient_y_dn * (h > 1)),
               1.0);
  cs.bg_dx = fix(cs.level_gain * gx, w);
  cs.bg_dy = fix(cs.level_gain * gy, h);
  cs.segments = (w + kSegment - 1) / kSegment;
  cs.sigma.resize(static_cast<size_t>(h) * cs.segments);
  const double read = cs.level_gain * o.read_noise_dn;
  for (int y = 0; y < h; ++y)
    for (int s = 0; s < cs.segments; ++s) {
      const double xc = std::min<double>(w - 1, s * kSegment + 0.5 * (kSegment - 1));
      const double sd = std::sqrt(read * read + cs.shot_k * background(xc, y));
      cs.sigma[static_cast<size_t>(y) * cs.segments + s] =
          static_cast<int32_t>(std::min(65535.0, std::round(kDn16 * sd)));
    }

  // Fixed-pattern hot pixels.
  const uint64_t hot_key = hash(hash(seed, kTagHot), static_cast<uint64_t>(c));
  const auto n_hot = static_cast<size_t>(std::llround(o.hot_pixel_fraction * pixels));
  cs.hot.clear();
  for (size_t k = 0; k < n_hot; ++k) {
    const uint64_t hk = hash(hot_key, k);
    cs.hot.push_back(
        {static_cast<uint32_t>(hk % pixels),
         static_cast<float>(cs.level_gain * o.hot_pixel_dn * (0.5 + uniform(hash(hk, 1))))});
  }
  std::sort(cs.hot.begin(), cs.hot.end(),
            [](const HotPixel& a, const HotPixel& b) { return a.index < b.index; });
  cs.hot.erase(std::unique(cs.hot.begin(), cs.hot.end(),
                           [](const HotPixel& a, const HotPixel& b) { return a.index == b.index; }),
               cs.hot.end());

  // Beam footprint on the wall: sigma_px at normal incidence where the principal point looks.
  cs.sigma_wall_mm = 1.0;
  const Intrinsics& k = cam.model.intrinsics;
  std::optional<Vec3> centre = backproject_to_wall(cam.model, Vec2(k.cx, k.cy));
  if (!centre) centre = backproject_to_wall(cam.model, Vec2(0.5 * (w - 1), 0.5 * (h - 1)));
  Cov unit;
  if (!centre || !footprint(cs, *centre, Vec3::UnitZ(), &unit))
    throw std::invalid_argument("camera '" + cam.id +
                                "' does not see its wall at the image centre");
  // footprint() used sigma_wall_mm = 1: the determinant gives the px per mm at the centre.
  cs.sigma_wall_mm = o.spot_sigma_px / std::pow(unit.a * unit.c - unit.b * unit.b, 0.25);

  // Glint sites.
  const uint64_t glint_key = hash(hash(seed, kTagGlintSite), static_cast<uint64_t>(c));
  cs.glints.clear();
  for (int g = 0; g < o.glints.count; ++g) {
    const uint64_t gk = hash(glint_key, static_cast<uint64_t>(g));
    cs.glints.push_back({Vec2(3 + uniform(hash(gk, 0)) * std::max(0, w - 7),
                              3 + uniform(hash(gk, 1)) * std::max(0, h - 7)),
                         o.glints.peak_dn * (0.5 + 0.5 * uniform(hash(gk, 2)))});
  }

  // Plumes start near one of the camera's spots at the zero pose, so that they overlap spots.
  std::vector<Vec2> zero_pixels;
  for (const PredictedPixel& p : predict_pixels(rig, rig.world_from_ground))
    if (p.camera == c) zero_pixels.push_back(p.pixel);
  const uint64_t plume_key = hash(hash(seed, kTagPlume), static_cast<uint64_t>(c));
  cs.plumes.clear();
  for (int p = 0; p < o.plumes.count; ++p) {
    const uint64_t pk = hash(plume_key, static_cast<uint64_t>(p));
    auto u = [&](uint64_t i) { return uniform(hash(pk, i)); };
    Plume pl;
    if (!zero_pixels.empty()) {
      const Vec2 near = zero_pixels[static_cast<size_t>(u(0) * zero_pixels.size())];
      const double dist = o.plumes.radius_px * (0.5 + 0.5 * u(1)), ang = kTwoPi * u(2);
      pl.anchor = near + dist * Vec2(std::cos(ang), std::sin(ang));
    } else {
      pl.anchor = Vec2(u(1) * (w - 1), u(2) * (h - 1));
    }
    for (int i = 0; i < 2; ++i) {
      pl.drift_hz[i] = 0.05 + 0.1 * u(3 + i);
      pl.drift_phase[i] = kTwoPi * u(5 + i);
      // A sine of amplitude A and frequency f moves at most 2 pi f A.
      pl.drift_amp[i] = o.plumes.speed_px_per_s / (kTwoPi * pl.drift_hz[i]);
      pl.lobe_angle[i] = kTwoPi * u(7 + i);
      pl.lobe_rate[i] = kTwoPi * (0.2 + 0.4 * u(9 + i)) * (u(11 + i) < 0.5 ? -1 : 1);
    }
    const double ratios[3] = {0.57, 1.0, 1.63};  // incommensurate: no visible period
    for (int i = 0; i < 3; ++i) {
      pl.flicker_hz[i] = o.plumes.flicker_hz * ratios[i] * (0.9 + 0.2 * u(13 + i));
      pl.flicker_phase[i] = kTwoPi * u(16 + i);
    }
    cs.plumes.push_back(pl);
  }

  // Reflections: which spots have one, and where on the wall it sits.
  const uint64_t refl_key = hash(seed, kTagReflection);
  cs.reflection_offset.assign(labels.size(), Vec2::Zero());
  for (size_t l = 0; l < labels.size(); ++l) {
    // Keyed by label only: a spot keeps its reflection in every frame and every camera.
    const uint64_t lk = hash(refl_key, l);
    if (uniform(hash(lk, 0)) >= o.reflections.fraction) continue;
    const double ang = kTwoPi * uniform(hash(lk, 1));
    cs.reflection_offset[l] = o.reflections.offset_mm * Vec2(std::cos(ang), std::sin(ang));
  }

  // Scratch, sized for the worst case so that no frame allocates.
  const size_t nl = labels.size(), ns = static_cast<size_t>(o.max_subsamples);
  cs.offsets.assign(2 * static_cast<size_t>(h), 0);
  cs.canvas.assign(pixels, 0.0f);
  cs.window.assign(pixels, 0.0f);
  cs.edges.assign(static_cast<size_t>(w) + 2, 0.0);
  cs.lobe_x.assign(static_cast<size_t>(w), 0.0f);
  cs.rects.clear();
  cs.rects.reserve(2 * nl + static_cast<size_t>(o.glints.count + o.plumes.count) + 16);
  cs.work.assign(nl, SpotWork{});
  cs.sub_pixel.assign(nl * ns, Vec2::Zero());
  cs.sub_wall.assign(nl * ns, Vec2::Zero());
  cs.sub_ok.assign(nl * ns, 0);
  cs.centres.assign(ns, Vec2::Zero());
}

bool Renderer::Impl::hit(const Line3& beam, int end, int* wall, Vec3* in_wall,
                         Vec3* dir_in_wall) const {
  const auto h = first_wall_hit(rig, beam.point, end * beam.direction);
  if (!h) return false;
  *wall = h->wall;
  *in_wall = h->point_in_wall;
  *dir_in_wall = h->direction_in_wall;
  return true;
}

bool Renderer::Impl::spot_hit(int label, const Rigid3& world_from_body, int* wall, Vec3* in_wall,
                              Vec3* dir_in_wall) const {
  const SpotLabel& l = labels[static_cast<size_t>(label)];
  const Line3 beam =
      beam_in_world(rig.target.disks[static_cast<size_t>(l.disk)], l.beam, world_from_body);
  return hit(beam, l.end, wall, in_wall, dir_in_wall);
}

// Footprint of a beam arriving along `dir` (wall frame) at wall point p: a circular beam of
// sigma_wall_mm, stretched by 1 / cos(incidence) along the in-wall direction of incidence, mapped
// into the image through the local Jacobian of the wall -> pixel projection (which also carries
// the camera's own obliquity and the lens distortion).
bool Renderer::Impl::footprint(const CameraState& cs, const Vec3& p, const Vec3& dir,
                               Cov* cov) const {
  const CameraModel& m = rig.cameras[static_cast<size_t>(cs.index)].model;
  constexpr double h = 0.5;  // mm: ~0.1 px, central differences exact to ~1e-8
  const auto xp = project_wall_point(m, p + Vec3(h, 0, 0));
  const auto xm = project_wall_point(m, p - Vec3(h, 0, 0));
  const auto yp = project_wall_point(m, p + Vec3(0, h, 0));
  const auto ym = project_wall_point(m, p - Vec3(0, h, 0));
  if (!xp || !xm || !yp || !ym) return false;
  Eigen::Matrix2d j;
  j.col(0) = (*xp - *xm) / (2 * h);
  j.col(1) = (*yp - *ym) / (2 * h);
  const Vec3 d = dir.normalized();
  // Beyond ~87 deg the footprint is a streak across the wall; cap it there.
  const double cos_inc = std::max(std::abs(d.z()), 0.05);
  Vec2 e(d.x(), d.y());
  const double en = e.norm();
  e = en > 1e-12 ? Vec2(e / en) : Vec2(1, 0);
  const double s2 = cs.sigma_wall_mm * cs.sigma_wall_mm;
  const Eigen::Matrix2d wall_cov =
      s2 * (Eigen::Matrix2d::Identity() + (1.0 / (cos_inc * cos_inc) - 1.0) * e * e.transpose());
  const Eigen::Matrix2d img = j * wall_cov * j.transpose();
  cov->a = img(0, 0);
  cov->b = 0.5 * (img(0, 1) + img(1, 0));
  cov->c = img(1, 1);
  return cov->a * cov->c - cov->b * cov->b > 0.0;
}

bool Renderer::Impl::occluded(int wall, const Vec3& p) const {
  for (const WallOcclusion& o : options.occlusions)
    if (o.wall == wall && o.contains(p.x(), p.y())) return true;
  return false;
}

void Renderer::Impl::flat(CameraState& cs, const ImageView& out) const {
  const int w = cs.width;
  for (int y = 0; y < cs.height; ++y) {
    const int32_t level = cs.bg0 + y * cs.bg_dy;
    const int16_t* z = bank.data() + cs.offsets[2 * static_cast<size_t>(y)];
    const int32_t* sig = cs.sigma.data() + static_cast<size_t>(y) * cs.segments;
    if (out.format == PixelFormat::kMono8)
      flat_row(level, cs.bg_dx, z, sig, w, out.row(y));
    else
      flat_row(level, cs.bg_dx, z, sig, w, reinterpret_cast<uint16_t*>(out.row(y)));
  }
}

// Pixels whose centre lies within window_sigmas of any sub-sample centre, clipped to the image.
Rect Renderer::Impl::window_of(const CameraState& cs, const Vec2* centres, int n,
                               const Cov& cov) const {
  double u0 = std::numeric_limits<double>::infinity(), u1 = -u0, v0 = u0, v1 = -u0;
  for (int k = 0; k < n; ++k) {
    u0 = std::min(u0, centres[k].x());
    u1 = std::max(u1, centres[k].x());
    v0 = std::min(v0, centres[k].y());
    v1 = std::max(v1, centres[k].y());
  }
  const double ru = options.window_sigmas * std::sqrt(cov.a);
  const double rv = options.window_sigmas * std::sqrt(cov.c);
  Rect r;
  r.x0 = static_cast<int>(std::clamp(std::ceil(u0 - ru), 0.0, static_cast<double>(cs.width)));
  r.x1 = static_cast<int>(std::clamp(std::floor(u1 + ru) + 1, 0.0, static_cast<double>(cs.width)));
  r.y0 = static_cast<int>(std::clamp(std::ceil(v0 - rv), 0.0, static_cast<double>(cs.height)));
  r.y1 = static_cast<int>(std::clamp(std::floor(v1 + rv) + 1, 0.0, static_cast<double>(cs.height)));
  return r;
}

// Adds flux_each times the pixel integral of N(centre_k, cov) for every centre into the window.
// The integral is exact along u and by quadrature along v: N(u, v) = N(v; cv, c) *
// N(u; cu + (b / c)(v - cv), a - b^2 / c), so for each quadrature abscissa v of a pixel row the
// u-integral over each pixel is a difference of erf at the pixel edges. For an axis-aligned
// footprint this is the product of erf differences; a rotated one is exact along u and within
// 1e-5 of the peak along v (see Quadrature). Measured: pixel values within 0.01 DN of a 32 x 32
// brute-force integral, centroids within 1.2e-4 px of the projected hit (the window's 4.5 sigma
// cut dominates); point sampling would be off by several DN.
void Renderer::Impl::integrate(CameraState& cs, const Rect& r, const Vec2* centres, int n,
                               double flux_each, const Cov& cov) const {
  const double a = cov.a, b = cov.b, c = cov.c;
  const double slope = b / c;
  const double s = std::sqrt(std::max(a - b * b / c, 1e-12));  // conditional sigma along u
  const double sv = std::sqrt(c);
  // The integrand along v varies on the scale of sv and, through the conditional mean, of
  // s / |slope|; pick the rule and the number of sub-rows from the smaller one.
  double scale = sv;
  if (std::abs(slope) > 1e-12) scale = std::min(scale, s / std::abs(slope));
  const Quadrature& q = scale >= 1.0 ? kGauss3 : kGauss4;
  const int sub_rows = scale >= 0.5 ? 1 : static_cast<int>(std::ceil(0.5 / scale));
  const double inv_s = 1.0 / (s * std::sqrt(2.0));
  const double norm_v = 1.0 / (std::sqrt(kTwoPi) * sv);
  const double reach_v = (options.window_sigmas + 1.0) * sv;
  const double reach_u = (options.window_sigmas + 1.0) * s;
  const int ww = r.width();
  double* edges = cs.edges.data();
  for (int y = r.y0; y < r.y1; ++y) {
    float* row = cs.window.data() + static_cast<size_t>(y - r.y0) * ww;
    for (int sr = 0; sr < sub_rows; ++sr) {
      for (int qi = 0; qi < q.n; ++qi) {
        const double v = y - 0.5 + (sr + 0.5 + q.x[qi]) / sub_rows;
        const double wq = q.w[qi] / sub_rows;
        for (int k = 0; k < n; ++k) {
          const double dv = v - centres[k].y();
          if (std::abs(dv) > reach_v) continue;
          const double weight = flux_each * wq * norm_v * std::exp(-0.5 * dv * dv / c);
          const double mu = centres[k].x() + slope * dv;
          // Only the columns this sub-sample reaches: long blur streaks stay cheap.
          const int i0 = std::max(r.x0, static_cast<int>(std::floor(mu - reach_u)));
          const int i1 = std::min(r.x1, static_cast<int>(std::ceil(mu + reach_u)) + 1);
          if (i1 <= i0) continue;
          for (int i = i0; i <= i1; ++i) edges[i - i0] = std::erf((i - 0.5 - mu) * inv_s);
          const double half = 0.5 * weight;
          for (int i = i0; i < i1; ++i)
            row[i - r.x0] += static_cast<float>(half * (edges[i + 1 - i0] - edges[i - i0]));
        }
      }
    }
  }
}

// Statistics of the window, its addition to the canvas, and the window buffer zeroed again.
WindowStats Renderer::Impl::commit_window(CameraState& cs, const Rect& r) const {
  WindowStats st;
  double su = 0, sv = 0;
  const int ww = r.width();
  for (int y = r.y0; y < r.y1; ++y) {
    float* row = cs.window.data() + static_cast<size_t>(y - r.y0) * ww;
    float* dst = cs.canvas.data() + static_cast<size_t>(y) * cs.width;
    for (int x = r.x0; x < r.x1; ++x) {
      const float v = row[x - r.x0];
      st.flux += v;
      su += v * static_cast<double>(x);
      sv += v * static_cast<double>(y);
      st.peak = std::max(st.peak, static_cast<double>(v));
      dst[x] += v;
      row[x - r.x0] = 0.0f;
    }
  }
  if (st.flux > 0) st.centroid = Vec2(su / st.flux, sv / st.flux);
  cs.rects.push_back(r);
  return st;
}

WindowStats Renderer::Impl::draw(CameraState& cs, const Vec2* centres, int n, double flux_each,
                                 const Cov& cov) const {
  const Rect r = window_of(cs, centres, n, cov);
  if (r.empty() || n == 0) return {};
  integrate(cs, r, centres, n, flux_each, cov);
  return commit_window(cs, r);
}

void Renderer::Impl::spots(CameraState& cs, int c, int64_t t0, int64_t t1, const PoseFunction& pose,
                           FrameTruth* truth) const {
  const CameraModel& model = rig.cameras[static_cast<size_t>(c)].model;
  const RenderOptions& o = options;
  const int nl = static_cast<int>(labels.size());
  const int64_t tm = t0 + (t1 - t0) / 2;
  const uint64_t drop_key = hash(hash(seed, kTagDrop), static_cast<uint64_t>(t0));

  // Mid-exposure geometry and footprint, and the path length from t0 over tm to t1.
  const Rigid3 p_mid = pose(tm);
  const Rigid3 p_start = t1 > t0 ? pose(t0) : p_mid;
  const Rigid3 p_end = t1 > t0 ? pose(t1) : p_mid;
  double sigma_min = std::numeric_limits<double>::infinity(), path_max = 0;
  for (int l = 0; l < nl; ++l) {
    SpotWork& sw = cs.work[static_cast<size_t>(l)];
    sw = SpotWork{};
    // Keyed by the instant, not the camera: a spot that flickers off is off in every camera.
    sw.dropped = o.drop_probability > 0 &&
                 uniform(hash(drop_key, static_cast<uint64_t>(l))) < o.drop_probability;
    const Vec2 none(std::nan(""), std::nan(""));
    Vec2 px[3] = {none, none, none};
    bool ok[3] = {false, false, false};
    const Rigid3* poses[3] = {&p_mid, &p_start, &p_end};
    for (int i = 0; i < 3; ++i) {
      int wall = -1;
      Vec3 p, d;
      if (!spot_hit(l, *poses[i], &wall, &p, &d) || wall != cs.wall) continue;
      if (!sw.reference) {
        sw.reference = true;
        sw.point_in_wall = p;
        sw.dir_in_wall = d;
      }
      if (const auto q = project_wall_point(model, p)) {
        px[i] = *q;
        ok[i] = true;
      }
    }
    if (!sw.reference) continue;
    sw.pixel = ok[0] ? px[0] : (ok[1] ? px[1] : px[2]);
    if (ok[0] && ok[1]) sw.path_px += (px[0] - px[1]).norm();
    if (ok[0] && ok[2]) sw.path_px += (px[2] - px[0]).norm();
    if (!ok[0] && ok[1] && ok[2]) sw.path_px = (px[2] - px[1]).norm();
    if (!footprint(cs, sw.point_in_wall, sw.dir_in_wall, &sw.cov)) {
      sw.reference = false;
      continue;
    }
    double major, minor, angle;
    axes(sw.cov, &major, &minor, &angle);
    sw.sigma_minor = minor;
    if (sw.dropped) continue;
    sigma_min = std::min(sigma_min, minor);
    path_max = std::max(path_max, sw.path_px);
  }

  // Sub-samples, midpoint rule over the exposure. Spaced <= blur_step_sigmas footprint sigmas,
  // the sum of Gaussians is smooth: its ripple against the continuous streak is of order
  // exp(-2 pi^2 / step^2), 1e-34 at half a sigma.
  int n = 1;
  if (t1 > t0 && std::isfinite(sigma_min) && sigma_min > 0)
    n = std::clamp(1 + static_cast<int>(std::ceil(path_max / (o.blur_step_sigmas * sigma_min))), 1,
                   o.max_subsamples);
  const size_t ns = static_cast<size_t>(o.max_subsamples);
  for (int k = 0; k < n; ++k) {
    const int64_t tk =
        n == 1 ? tm : t0 + static_cast<int64_t>(std::llround((t1 - t0) * ((k + 0.5) / n)));
    const Rigid3 pk = n == 1 ? p_mid : pose(tk);
    for (int l = 0; l < nl; ++l) {
      SpotWork& sw = cs.work[static_cast<size_t>(l)];
      const size_t slot = static_cast<size_t>(l) * ns + static_cast<size_t>(k);
      cs.sub_ok[slot] = 0;
      if (!sw.reference || sw.dropped) continue;
      int wall = -1;
      Vec3 p, d;
      if (!spot_hit(l, pk, &wall, &p, &d) || wall != cs.wall) continue;
      if (occluded(wall, p)) {
        ++sw.occluded;
        continue;
      }
      const auto q = project_wall_point(model, p);
      if (!q) continue;
      cs.sub_pixel[slot] = *q;
      cs.sub_wall[slot] = Vec2(p.x(), p.y());
      cs.sub_ok[slot] = 1;
      ++sw.visible;
    }
  }

  // Flux of a spot: peak * 2 pi sigma^2 of the normal-incidence footprint, whatever its shape.
  const double flux = cs.level_gain * o.spot_peak_dn * kTwoPi * o.spot_sigma_px * o.spot_sigma_px;
  for (int l = 0; l < nl; ++l) {
    SpotWork& sw = cs.work[static_cast<size_t>(l)];
    if (!sw.reference) continue;
    SpotTruth st;
    st.label = labels[static_cast<size_t>(l)];
    st.camera = c;
    st.wall = cs.wall;
    st.point_in_wall = sw.point_in_wall;
    st.pixel = sw.pixel;
    st.blur_px = sw.path_px;
    axes(sw.cov, &st.sigma_major_px, &st.sigma_minor_px, &st.major_angle_rad);
    const Vec2& offset = cs.reflection_offset[static_cast<size_t>(l)];
    st.has_reflection = offset.squaredNorm() > 0;
    st.visible_fraction = static_cast<double>(sw.visible) / n;
    if (sw.dropped) {
      st.state = SpotState::kDropped;
    } else if (sw.visible == 0 && sw.occluded > 0) {
      st.state = SpotState::kOccluded;
    } else {
      int m = 0;
      for (int k = 0; k < n; ++k) {
        const size_t slot = static_cast<size_t>(l) * ns + static_cast<size_t>(k);
        if (cs.sub_ok[slot]) cs.centres[static_cast<size_t>(m++)] = cs.sub_pixel[slot];
      }
      const WindowStats ws = draw(cs, cs.centres.data(), m, flux / n, sw.cov);
      st.flux_dn = ws.flux;
      st.peak_dn = ws.peak;
      st.centroid = ws.centroid;
      st.state = ws.flux > 0 ? SpotState::kVisible : SpotState::kOutsideImage;
      if (st.has_reflection && m > 0 && o.reflections.gain > 0) {
        // The duplicate follows its spot through the exposure, offset on the wall.
        int mr = 0;
        for (int k = 0; k < n; ++k) {
          const size_t slot = static_cast<size_t>(l) * ns + static_cast<size_t>(k);
          if (!cs.sub_ok[slot]) continue;
          const Vec2 wp = cs.sub_wall[slot] + offset;
          if (const auto q = project_wall_point(model, Vec3(wp.x(), wp.y(), 0)))
            cs.centres[static_cast<size_t>(mr++)] = *q;
        }
        Cov rc = sw.cov;
        const double w2 = o.reflections.widen * o.reflections.widen;
        rc.a *= w2;
        rc.b *= w2;
        rc.c *= w2;
        const WindowStats rs = draw(cs, cs.centres.data(), mr, o.reflections.gain * flux / n, rc);
        if (truth && rs.flux > 0)
          truth->distractors.push_back({DistractorKind::kReflection, c, rs.centroid, rs.peak,
                                        o.reflections.widen * st.sigma_major_px, st.label});
      }
    }
    if (truth) truth->spots.push_back(st);
  }
}

void Renderer::Impl::glints(CameraState& cs, int c, uint64_t frame_key, FrameTruth* truth) const {
  const GlintOptions& g = options.glints;
  if (cs.glints.empty() || g.probability <= 0 || g.peak_dn <= 0) return;
  const uint64_t lit_key = hash(frame_key, kTagGlintLit);
  const Cov cov{g.sigma_px * g.sigma_px, 0.0, g.sigma_px * g.sigma_px};
  for (size_t i = 0; i < cs.glints.size(); ++i) {
    if (uniform(hash(lit_key, i)) >= g.probability) continue;
    const GlintSite& site = cs.glints[i];
    const double flux = cs.level_gain * site.peak_dn * kTwoPi * g.sigma_px * g.sigma_px;
    const WindowStats ws = draw(cs, &site.pixel, 1, flux, cov);
    if (truth && ws.flux > 0)
      truth->distractors.push_back(
          {DistractorKind::kGlint, c, site.pixel, ws.peak, g.sigma_px, SpotLabel{}});
  }
}

// Plumes are smooth on the pixel scale (sigma >= 10 px): point sampling differs from the pixel
// integral by ~1 / (24 sigma^2) < 1e-3 relative, so lobes are sampled, separably.
void Renderer::Impl::plumes(CameraState& cs, int c, int64_t t_ns, FrameTruth* truth) const {
  const PlumeOptions& po = options.plumes;
  if (cs.plumes.empty() || po.peak_dn <= 0) return;
  const double t = static_cast<double>(t_ns) * 1e-9;
  const double r = po.radius_px;
  for (const Plume& pl : cs.plumes) {
    const Vec2 centre =
        pl.anchor +
        Vec2(pl.drift_amp[0] * std::sin(kTwoPi * pl.drift_hz[0] * t + pl.drift_phase[0]),
             pl.drift_amp[1] * std::sin(kTwoPi * pl.drift_hz[1] * t + pl.drift_phase[1]));
    double f = 0;
    for (int i = 0; i < 3; ++i) f += std::sin(kTwoPi * pl.flicker_hz[i] * t + pl.flicker_phase[i]);
    // Three unit sines have a std of sqrt(3/2): scale to the configured relative std.
    const double brightness =
        std::max(0.0, cs.level_gain * po.peak_dn * (1.0 + po.flicker * std::sqrt(2.0 / 3.0) * f));
    if (brightness <= 0) continue;
    struct Lobe {
      Vec2 centre;
      double sx, sy, amp;
    } lobes[3];
    // A main lobe, taller than wide as rising gas is, and two smaller ones circling it.
    lobes[0] = {centre, 0.5 * r, 0.65 * r, brightness};
    for (int i = 0; i < 2; ++i) {
      const double ang = pl.lobe_angle[i] + pl.lobe_rate[i] * t;
      lobes[i + 1] = {centre + 0.5 * r * Vec2(std::cos(ang), std::sin(ang)), r / 3, r / 3,
                      0.5 * brightness};
    }
    Rect all{cs.width, cs.height, 0, 0};
    double peak = 0;
    for (const Lobe& lb : lobes) {
      const Vec2 d = (centre - lb.centre).cwiseQuotient(Vec2(lb.sx, lb.sy));
      peak += lb.amp * std::exp(-0.5 * d.squaredNorm());
      // 4 sigma: the cut is below 1e-3 of the lobe's peak, invisible under the noise.
      Rect lr;
      lr.x0 = std::max(0, static_cast<int>(std::ceil(lb.centre.x() - 4 * lb.sx)));
      lr.x1 = std::min(cs.width, static_cast<int>(std::floor(lb.centre.x() + 4 * lb.sx)) + 1);
      lr.y0 = std::max(0, static_cast<int>(std::ceil(lb.centre.y() - 4 * lb.sy)));
      lr.y1 = std::min(cs.height, static_cast<int>(std::floor(lb.centre.y() + 4 * lb.sy)) + 1);
      if (lr.empty()) continue;
      for (int x = lr.x0; x < lr.x1; ++x) {
        const double dx = (x - lb.centre.x()) / lb.sx;
        cs.lobe_x[static_cast<size_t>(x)] = static_cast<float>(std::exp(-0.5 * dx * dx));
      }
      for (int y = lr.y0; y < lr.y1; ++y) {
        const double dy = (y - lb.centre.y()) / lb.sy;
        const float ay = static_cast<float>(lb.amp * std::exp(-0.5 * dy * dy));
        float* dst = cs.canvas.data() + static_cast<size_t>(y) * cs.width;
        for (int x = lr.x0; x < lr.x1; ++x) dst[x] += ay * cs.lobe_x[static_cast<size_t>(x)];
      }
      all = {std::min(all.x0, lr.x0), std::min(all.y0, lr.y0), std::max(all.x1, lr.x1),
             std::max(all.y1, lr.y1)};
    }
    if (all.empty()) continue;
    cs.rects.push_back(all);
    if (truth) truth->distractors.push_back({DistractorKind::kPlume, c, centre, peak, r, {}});
  }
}

// Rebuilds the pixels that received signal; idempotent, so overlapping windows are harmless.
void Renderer::Impl::compose(CameraState& cs, const ImageView& out) const {
  const int w = cs.width;
  const auto shot_k = static_cast<float>(cs.shot_k);
  auto pixel = [&](int x, int y, float signal) {
    const int32_t f = flat_value(background16(cs.bg0 + y * cs.bg_dy, cs.bg_dx, x),
                                 bank[cs.offsets[2 * static_cast<size_t>(y)] + x],
                                 cs.sigma[static_cast<size_t>(y) * cs.segments + x / kSegment]);
    store(out, x, y,
          with_signal(f, signal, bank[cs.offsets[2 * static_cast<size_t>(y) + 1] + x], shot_k));
  };
  for (const Rect& r : cs.rects)
    for (int y = r.y0; y < r.y1; ++y) {
      const float* sig = cs.canvas.data() + static_cast<size_t>(y) * w;
      for (int x = r.x0; x < r.x1; ++x)
        if (sig[x] > 0.0f) pixel(x, y, sig[x]);
    }
  for (const HotPixel& hp : cs.hot) {
    const int y = static_cast<int>(hp.index / static_cast<uint32_t>(w));
    const int x = static_cast<int>(hp.index % static_cast<uint32_t>(w));
    pixel(x, y, cs.canvas[hp.index] + hp.level_dn);
  }
  for (const Rect& r : cs.rects)
    for (int y = r.y0; y < r.y1; ++y)
      std::fill_n(cs.canvas.data() + static_cast<size_t>(y) * w + r.x0, r.width(), 0.0f);
  cs.rects.clear();
}

// The lit wall with its calibration marks over the finished frame: each pixel gains the wall's
// level times (1 - coverage * (1 - reflectance)), with shot noise from a row offset of its own.
void Renderer::Impl::lit_wall(CameraState& cs, uint64_t frame_key, const ImageView& out) const {
  const MarkRenderOptions& mo = options.marks;
  const CameraModel& cam = rig.cameras[static_cast<size_t>(cs.index)].model;
  const int w = cs.width, h = cs.height, ss = mo.supersample;
  float* cover = cs.window.data();  // free between frames' footprints: no allocation here
  std::fill_n(cover, static_cast<size_t>(w) * static_cast<size_t>(h), 0.0f);
  const Rigid3 wall_from_camera = cam.camera_from_wall.inverse();
  const Intrinsics& k = cam.intrinsics;
  for (const CalibrationMark& m : mo.marks) {
    if (m.wall != cs.wall) continue;
    // Pixel box of the disc from its rim.
    double u0 = 1e300, u1 = -1e300, v0 = 1e300, v1 = -1e300;
    bool seen = true;
    for (int i = 0; i < 32 && seen; ++i) {
      const double a = kTwoPi * i / 32;
      const auto p = project_wall_point(
          cam, m.center_in_wall + m.radius_mm * Vec3(std::cos(a), std::sin(a), 0.0));
      if (!p)
        seen = false;
      else
        u0 = std::min(u0, p->x()), u1 = std::max(u1, p->x()), v0 = std::min(v0, p->y()),
        v1 = std::max(v1, p->y());
    }
    if (!seen) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(u0)) - 2);
    const int x1 = std::min(w, static_cast<int>(std::ceil(u1)) + 3);
    const int y0 = std::max(0, static_cast<int>(std::floor(v0)) - 2);
    const int y1 = std::min(h, static_cast<int>(std::ceil(v1)) + 3);
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        int inside = 0;
        for (int j = 0; j < ss; ++j)
          for (int i = 0; i < ss; ++i) {
            const Vec2 px(x + (i + 0.5) / ss - 0.5, y + (j + 0.5) / ss - 0.5);
            const auto xn =
                undistort(cam.distortion, Vec2((px.x() - k.cx) / k.fx, (px.y() - k.cy) / k.fy));
            if (!xn) continue;
            // The ray met with the disc's plane, parallel to the wall at the mark's z.
            const Vec3 d = wall_from_camera.rotation * Vec3(xn->x(), xn->y(), 1.0);
            const Vec3& o = wall_from_camera.translation;
            if (std::abs(d.z()) < 1e-12) continue;
            const double t = (m.center_in_wall.z() - o.z()) / d.z();
            if (t <= 0) continue;
            const Vec3 q = o + t * d;
            inside += (q.head<2>() - m.center_in_wall.head<2>()).norm() <= m.radius_mm;
          }
        float& c = cover[static_cast<size_t>(y) * w + x];
        c = std::min(1.0f, c + static_cast<float>(inside) / static_cast<float>(ss * ss));
      }
  }
  const auto lit = static_cast<float>(cs.level_gain * mo.wall_dn);
  const auto dim = static_cast<float>(1.0 - mo.mark_reflectance);
  const auto shot_k = static_cast<float>(cs.shot_k);
  for (int y = 0; y < h; ++y) {
    const int16_t* z =
        bank.data() + hash(frame_key, cs.offsets.size() + static_cast<size_t>(y)) % bank_span;
    for (int x = 0; x < w; ++x) {
      const int32_t v = out.format == PixelFormat::kMono8
                            ? static_cast<int32_t>(out.row(y)[x]) << 8
                            : reinterpret_cast<const uint16_t*>(out.row(y))[x];
      const float signal = lit * (1.0f - dim * cover[static_cast<size_t>(y) * w + x]);
      store(out, x, y, with_signal(v, signal, z[x], shot_k));
    }
  }
}

RenderStatus Renderer::Impl::render(int c, int64_t t0, int64_t t1, const PoseFunction& pose,
                                    const ImageView& out, FrameTruth* truth) {
  if (c < 0 || c >= static_cast<int>(cams.size())) return RenderStatus::kBadCamera;
  CameraState& cs = cams[static_cast<size_t>(c)];
  if (out.data == nullptr || out.width != cs.width || out.height != cs.height ||
      out.format != cs.format ||
      out.stride < static_cast<std::ptrdiff_t>(cs.width) * bytes_per_pixel(cs.format) || t1 < t0)
    return RenderStatus::kBadImage;
  if (truth) {
    truth->spots.clear();
    truth->distractors.clear();
  }
  const uint64_t key =
      hash(hash(hash(seed, kTagFrame), static_cast<uint64_t>(c)), static_cast<uint64_t>(t0));
  for (size_t i = 0; i < cs.offsets.size(); ++i)
    cs.offsets[i] = static_cast<uint32_t>(hash(key, i) % bank_span);
  flat(cs, out);
  cs.rects.clear();
  spots(cs, c, t0, t1, pose, truth);
  glints(cs, c, key, truth);
  plumes(cs, c, t0 + (t1 - t0) / 2, truth);
  compose(cs, out);
  if (!options.marks.marks.empty()) lit_wall(cs, key, out);
  return RenderStatus::kOk;
}

// --- public ---

Renderer::Renderer(const Rig& rig, const RenderOptions& options, uint64_t seed)
    : impl_(std::make_unique<Impl>(rig, options, seed)) {}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

RenderStatus Renderer::render(int camera, int64_t t0_ns, int64_t t1_ns,
                              const PoseFunction& world_from_body, const ImageView& out,
                              FrameTruth* truth) {
  return impl_->render(camera, t0_ns, t1_ns, world_from_body, out, truth);
}

RenderStatus Renderer::render(int camera, int64_t trigger_ns, const PoseFunction& world_from_body,
                              const ImageView& out, FrameTruth* truth) {
  if (camera < 0 || camera >= static_cast<int>(impl_->cams.size())) return RenderStatus::kBadCamera;
  const int64_t exposure = impl_->cams[static_cast<size_t>(camera)].exposure_ns;
  return impl_->render(camera, trigger_ns, trigger_ns + exposure, world_from_body, out, truth);
}

const Rig& Renderer::rig() const {
  return impl_->rig;
}
const RenderOptions& Renderer::options() const {
  return impl_->options;
}
uint64_t Renderer::seed() const {
  return impl_->seed;
}

int64_t render_frames(Renderer& renderer, const Trajectory& trajectory, int camera,
                      int64_t origin_ns, int64_t first_trigger_ns, int frames,
                      const ImageView& out) {
  const Rig& rig = renderer.rig();
  if (camera < 0 || camera >= static_cast<int>(rig.cameras.size())) return 0;
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(rig,
                           trajectory.ground_from_body(static_cast<double>(t - origin_ns) * 1e-9));
  };
  const int64_t period = frame_period_ns(rig.cameras[static_cast<size_t>(camera)].rate_hz);
  FrameTruth truth;
  int64_t spots = 0;
  for (int k = 0; k < frames; ++k) {
    if (renderer.render(camera, first_trigger_ns + k * period, pose, out, &truth) !=
        RenderStatus::kOk)
      return spots;
    for (const SpotTruth& s : truth.spots) spots += s.state == SpotState::kVisible;
  }
  return spots;
}

}  // namespace planepose
