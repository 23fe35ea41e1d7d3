// Shared helpers of the renderer tests: renders into owned buffers, noise-free options, moments.
#pragma once

#include <cmath>
#include <cstring>
#include <vector>

#include "planepose/render.hpp"
#include "support/rigs.hpp"

namespace planepose::testing {

// An owned image of a camera's size and format.
struct Frame {
  int width = 0, height = 0;
  PixelFormat format = PixelFormat::kMono8;
  std::vector<uint8_t> bytes;
  Frame(const Camera& c)
      : width(c.model.width),
        height(c.model.height),
        format(c.pixel_format),
        bytes(static_cast<size_t>(c.model.width) * c.model.height *
              bytes_per_pixel(c.pixel_format)) {}
  ImageView view() {
    return {bytes.data(), width, height,
            static_cast<std::ptrdiff_t>(width) * bytes_per_pixel(format), format};
  }
  // Level in 8-bit DN (Mono16 / 256).
  double dn(int x, int y) const {
    const size_t i = static_cast<size_t>(y) * width + x;
    if (format == PixelFormat::kMono8) return bytes[i];
    uint16_t v;
    std::memcpy(&v, bytes.data() + 2 * i, 2);
    return v / 256.0;
  }
  int raw(int x, int y) const {
    const size_t i = static_cast<size_t>(y) * width + x;
    if (format == PixelFormat::kMono8) return bytes[i];
    uint16_t v;
    std::memcpy(&v, bytes.data() + 2 * i, 2);
    return v;
  }
};

// Small banks keep the tests' warm-up short; the bytes change, the statistics do not.
inline RenderOptions test_options() {
  RenderOptions o;
  o.noise_bank_log2 = 18;
  return o;
}

inline RenderOptions noise_free_options() {
  RenderOptions o = test_options();
  o.background_dn = 0;
  o.gradient_x_dn = o.gradient_y_dn = 0;
  o.read_noise_dn = 0;
  o.gain_dn_per_e = 0;
  return o;
}

// Every distractor and sensor defect on: every code path of a frame.
inline RenderOptions all_distractors_options(double drop_probability) {
  RenderOptions o = test_options();
  o.plumes.count = 2;
  o.glints.count = 10;
  o.reflections.fraction = 0.5;
  o.drop_probability = drop_probability;
  o.hot_pixel_fraction = 1e-4;
  o.occlusions.push_back({1, 3000, 4000, 1500, 2500});
  return o;
}

inline PoseFunction fixed_pose(const Rigid3& world_from_body) {
  return [world_from_body](int64_t) { return world_from_body; };
}

inline Rig mono16(Rig rig) {
  for (Camera& c : rig.cameras) c.pixel_format = PixelFormat::kMono16;
  return rig;
}

// Intensity-weighted centre of a frame's levels above `floor` within radius r of `around`.
inline Vec2 centroid(const Frame& f, const Vec2& around, int r, double floor = 0.0,
                     double* flux = nullptr) {
  double s = 0, su = 0, sv = 0;
  const int cx = static_cast<int>(std::lround(around.x()));
  const int cy = static_cast<int>(std::lround(around.y()));
  for (int y = std::max(0, cy - r); y <= std::min(f.height - 1, cy + r); ++y)
    for (int x = std::max(0, cx - r); x <= std::min(f.width - 1, cx + r); ++x) {
      const double v = f.dn(x, y) - floor;
      s += v;
      su += v * x;
      sv += v * y;
    }
  if (flux) *flux = s;
  return s > 0 ? Vec2(su / s, sv / s) : Vec2(NAN, NAN);
}

inline bool inside(const Frame& f, const Vec2& p, double margin) {
  return p.x() >= margin && p.y() >= margin && p.x() <= f.width - 1 - margin &&
         p.y() <= f.height - 1 - margin;
}

}  // namespace planepose::testing
