// Synthetic spot fields for the detector tests: pixel-integrated elliptical Gaussian spots, with
// motion blur, on a sloped background with read and shot noise, quantised to Mono8 or Mono16
// (levels on the 8-bit scale, x 256 for Mono16 as the renderer does). The noise-free model is
// also what the tests' numerical Cramér-Rao bound differentiates.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "planepose/image.hpp"

namespace planepose::testing {

struct SpotShape {
  double sigma_major_px = 1.5;
  double sigma_minor_px = 1.5;
  double angle_rad = 0.0;
  double blur_px = 0.0;  // streak length along blur_angle_rad
  double blur_angle_rad = 0.0;
  double peak_dn = 200.0;  // peak of the unblurred continuous footprint; flux = peak 2pi s1 s2
};

struct SensorModel {
  double background_dn = 10.0;
  double gradient_u_dn_per_px = 0.0;
  double read_noise_dn = 3.0;
  double gain_dn_per_e = 0.05;
};

// Noise-free signal of a spot centred at (u0, v0), integrated over pixel (x, y): 6 x 6 points per
// pixel, 9 points along the streak.
inline double spot_signal(const SpotShape& s, double u0, double v0, int x, int y) {
  const double c = std::cos(s.angle_rad), sn = std::sin(s.angle_rad);
  const double flux = s.peak_dn * 2 * M_PI * s.sigma_major_px * s.sigma_minor_px;
  const int kSub = 6, kBlur = s.blur_px > 0 ? 9 : 1;
  double sum = 0;
  for (int b = 0; b < kBlur; ++b) {
    const double t = kBlur == 1 ? 0.0 : (b / (kBlur - 1.0) - 0.5) * s.blur_px;
    const double cu = u0 + t * std::cos(s.blur_angle_rad), cv = v0 + t * std::sin(s.blur_angle_rad);
    for (int j = 0; j < kSub; ++j)
      for (int i = 0; i < kSub; ++i) {
        const double du = x - 0.5 + (i + 0.5) / kSub - cu, dv = y - 0.5 + (j + 0.5) / kSub - cv;
        const double a = c * du + sn * dv, bq = -sn * du + c * dv;
        sum += std::exp(-0.5 * (a * a / (s.sigma_major_px * s.sigma_major_px) +
                                bq * bq / (s.sigma_minor_px * s.sigma_minor_px)));
      }
  }
  return flux * sum / (kSub * kSub * kBlur) / (2 * M_PI * s.sigma_major_px * s.sigma_minor_px);
}

struct FieldSpot {
  Eigen::Vector2d pixel;
  SpotShape shape;
};

struct Field {
  int width = 0, height = 0;
  PixelFormat format = PixelFormat::kMono8;
  std::vector<uint8_t> bytes;
  std::vector<double> signal;  // noise-free, 8-bit scale
  std::vector<FieldSpot> spots;
  ImageView view() {
    return {bytes.data(), width, height,
            static_cast<std::ptrdiff_t>(width) * bytes_per_pixel(format), format};
  }
};

// Adds a spot's noise-free signal to field.signal.
inline void add_spot(Field& f, const FieldSpot& s, int radius) {
  const int cx = static_cast<int>(std::lround(s.pixel.x())),
            cy = static_cast<int>(std::lround(s.pixel.y()));
  for (int y = std::max(cy - radius, 0); y <= std::min(cy + radius, f.height - 1); ++y)
    for (int x = std::max(cx - radius, 0); x <= std::min(cx + radius, f.width - 1); ++x)
      f.signal[static_cast<size_t>(y) * f.width + x] +=
          spot_signal(s.shape, s.pixel.x(), s.pixel.y(), x, y);
  f.spots.push_back(s);
}

inline Field make_field(int width, int height, PixelFormat format, const SensorModel& m) {
  Field f;
  f.width = width;
  f.height = height;
  f.format = format;
  f.bytes.assign(static_cast<size_t>(width) * height * bytes_per_pixel(format), 0);
  f.signal.assign(static_cast<size_t>(width) * height, 0.0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      f.signal[static_cast<size_t>(y) * width + x] = m.background_dn + m.gradient_u_dn_per_px * x;
  return f;
}

// Noise, quantisation and clipping of field.signal into field.bytes.
inline void expose(Field& f, const SensorModel& m, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  const double scale = level_scale(f.format), top = full_scale(f.format);
  for (size_t i = 0; i < f.signal.size(); ++i) {
    const double s = f.signal[i];
    const double sd =
        std::sqrt(m.read_noise_dn * m.read_noise_dn + m.gain_dn_per_e * std::max(s, 0.0));
    const double v = std::clamp(std::round((s + sd * n01(rng)) * scale), 0.0, top);
    if (f.format == PixelFormat::kMono8) {
      f.bytes[i] = static_cast<uint8_t>(v);
    } else {
      const uint16_t w = static_cast<uint16_t>(v);
      std::memcpy(f.bytes.data() + 2 * i, &w, 2);
    }
  }
}

// Numerical Cramér-Rao bound (per axis, px) for a spot of this shape and sensor, parameters
// (u, v, flux scale, background); Fisher information sum g g^T / var.
inline Eigen::Vector2d numerical_crlb(const SpotShape& s, const SensorModel& m, double phase_u,
                                      double phase_v) {
  const int r = static_cast<int>(std::ceil(5 * std::max(s.sigma_major_px, 1.0) + s.blur_px));
  const double h = 1e-3;
  Eigen::Matrix4d F = Eigen::Matrix4d::Zero();
  for (int y = -r; y <= r; ++y)
    for (int x = -r; x <= r; ++x) {
      const double mu = spot_signal(s, phase_u, phase_v, x, y);
      const double du = (spot_signal(s, phase_u + h, phase_v, x, y) -
                         spot_signal(s, phase_u - h, phase_v, x, y)) /
                        (2 * h);
      const double dv = (spot_signal(s, phase_u, phase_v + h, x, y) -
                         spot_signal(s, phase_u, phase_v - h, x, y)) /
                        (2 * h);
      const double var =
          m.read_noise_dn * m.read_noise_dn + m.gain_dn_per_e * (mu + m.background_dn);
      const Eigen::Vector4d g(du, dv, mu, 1.0);
      F += g * g.transpose() / var;
    }
  const Eigen::Matrix4d C = F.inverse();
  return {std::sqrt(C(0, 0)), std::sqrt(C(1, 1))};
}

}  // namespace planepose::testing
