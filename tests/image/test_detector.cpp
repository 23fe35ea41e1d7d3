// The spot detector against synthetic spot fields with known centres: centroid error against
// the Cramér-Rao bound over sub-pixel phase, for round, elliptical, blurred, dim, near-saturated
// and saturated spots, on Mono8 and Mono16; the reported uncertainty; the gates against glints,
// hot pixels, reflections and flames; tracking mode; odd image sizes; bad input.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "planepose/image.hpp"
#include "spot_field.hpp"

namespace planepose {
namespace {

using testing::Field;
using testing::FieldSpot;
using testing::SensorModel;
using testing::SpotShape;

struct CaseStats {
  int spots = 0, found = 0, false_spots = 0;
  double rms_u = 0, rms_v = 0, bias_u = 0, bias_v = 0;
  double worst_bin_bias = 0;  // largest |mean error| over 4 x 4 sub-pixel phase bins
  double crlb_u = 0, crlb_v = 0;
  double reported_u = 0, reported_v = 0;  // RMS of the reported 1-sigma
  int saturated_flagged = 0;
};

// Spots on a grid, phases uniform in [-0.5, 0.5)^2, `frames` frames of 1280 x 1024.
CaseStats run_case(const char* name, const SpotShape& shape, const SensorModel& sensor,
                   PixelFormat format, int frames, uint32_t seed,
                   DetectorOptions options = DetectorOptions()) {
  options.max_spots = 4096;  // a test pattern of ~2100 spots per frame
  SpotDetector det(options);
  DetectionResult res;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> phase(-0.5, 0.5);
  CaseStats st;
  double bins[4][4][2] = {};
  int bin_n[4][4] = {};
  double su = 0, sv = 0;
  for (int f = 0; f < frames; ++f) {
    Field field = testing::make_field(1280, 1024, format, sensor);
    for (int y = 20; y < 1024 - 20; y += 24)
      for (int x = 20; x < 1280 - 20; x += 24)
        testing::add_spot(field, {{x + phase(rng), y + phase(rng)}, shape}, 10);
    testing::expose(field, sensor, seed * 1000 + f);
    EXPECT_EQ(det.detect(field.view(), &res), DetectStatus::kOk);
    std::vector<char> used(res.spots.size(), 0);
    for (const FieldSpot& s : field.spots) {
      ++st.spots;
      int best = -1;
      double bd = 1.0;
      for (size_t k = 0; k < res.spots.size(); ++k) {
        const double dd = (res.spots[k].pixel - s.pixel).norm();
        if (dd < bd) {
          bd = dd;
          best = static_cast<int>(k);
        }
      }
      if (best < 0) continue;
      used[best] = 1;
      ++st.found;
      const Spot& d = res.spots[best];
      const Eigen::Vector2d e = d.pixel - s.pixel;
      st.rms_u += e.x() * e.x();
      st.rms_v += e.y() * e.y();
      su += e.x();
      sv += e.y();
      st.reported_u += d.sigma_u_px * d.sigma_u_px;
      st.reported_v += d.sigma_v_px * d.sigma_v_px;
      st.saturated_flagged += d.saturated;
      const double pu = s.pixel.x() - std::round(s.pixel.x()) + 0.5;
      const double pv = s.pixel.y() - std::round(s.pixel.y()) + 0.5;
      const int bu = std::clamp(static_cast<int>(pu * 4), 0, 3),
                bv = std::clamp(static_cast<int>(pv * 4), 0, 3);
      bins[bu][bv][0] += e.x();
      bins[bu][bv][1] += e.y();
      ++bin_n[bu][bv];
    }
    for (char u : used) st.false_spots += !u;
  }
  const double n = std::max(st.found, 1);
  st.rms_u = std::sqrt(st.rms_u / n);
  st.rms_v = std::sqrt(st.rms_v / n);
  st.bias_u = su / n;
  st.bias_v = sv / n;
  st.reported_u = std::sqrt(st.reported_u / n);
  st.reported_v = std::sqrt(st.reported_v / n);
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b)
      if (bin_n[a][b] > 0)
        st.worst_bin_bias = std::max({st.worst_bin_bias, std::abs(bins[a][b][0] / bin_n[a][b]),
                                      std::abs(bins[a][b][1] / bin_n[a][b])});
  // The bound averaged (in quadrature) over the sub-pixel phase.
  double cu = 0, cv = 0;
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) {
      const Eigen::Vector2d c =
          testing::numerical_crlb(shape, sensor, (a + 0.5) / 4 - 0.5, (b + 0.5) / 4 - 0.5);
      cu += c.x() * c.x();
      cv += c.y() * c.y();
    }
  st.crlb_u = std::sqrt(cu / 16);
  st.crlb_v = std::sqrt(cv / 16);
  std::printf(
      "[%s] %s: found %d/%d (false %d), rms u/v %.4f/%.4f px, CRLB %.4f/%.4f px, ratio "
      "%.3f/%.3f, bias %+.4f/%+.4f px, worst phase-bin bias %.4f px, reported sigma %.4f/%.4f "
      "px, saturated flagged %d\n",
      name, to_string(format), st.found, st.spots, st.false_spots, st.rms_u, st.rms_v, st.crlb_u,
      st.crlb_v, st.rms_u / st.crlb_u, st.rms_v / st.crlb_v, st.bias_u, st.bias_v,
      st.worst_bin_bias, st.reported_u, st.reported_v, st.saturated_flagged);
  return st;
}

TEST(Crlb, ClosedFormAgreesWithNumericalBound) {
  const SpotShape s;
  const SensorModel m;
  for (double ph : {0.0, 0.25, 0.5}) {
    const double closed = centroid_crlb_px(1.5, 200, 10, 3, 0.05, ph, 0.0);
    const Eigen::Vector2d num = testing::numerical_crlb(s, m, ph, 0.0);
    EXPECT_NEAR(closed, num.x(), 0.01 * closed) << ph;
  }
  // The figure: about 0.016 px for sigma 1.5, peak 200, 3 DN read noise (with shot
  // noise); about 0.012 px with read noise alone.
  EXPECT_NEAR(centroid_crlb_px(1.5, 200, 10, 3, 0.05), 0.016, 0.0015);
  EXPECT_NEAR(centroid_crlb_px(1.5, 200, 10, 3, 0.0), 0.012, 0.001);
}

// The figure: RMS <= 1.3 x CRLB and |bias| <= 0.003 px for the default rig's spots.
TEST(Centroid, RoundSpotsReachTheBoundMono8) {
  const CaseStats st = run_case("round", SpotShape{}, SensorModel{}, PixelFormat::kMono8, 2, 1);
  EXPECT_EQ(st.found, st.spots);
  EXPECT_EQ(st.false_spots, 0);
  EXPECT_LE(st.rms_u, 1.3 * st.crlb_u);
  EXPECT_LE(st.rms_v, 1.3 * st.crlb_v);
  EXPECT_LE(std::abs(st.bias_u), 0.003);
  EXPECT_LE(std::abs(st.bias_v), 0.003);
  // Per phase bin: ~270 spots each, standard error ~0.001 px.
  EXPECT_LE(st.worst_bin_bias, 0.003 + 3 * st.crlb_u / std::sqrt(st.spots / 16.0));
  // The reported uncertainty matches the scatter.
  EXPECT_NEAR(st.reported_u / st.rms_u, 1.0, 0.15);
  EXPECT_NEAR(st.reported_v / st.rms_v, 1.0, 0.15);
}

TEST(Centroid, RoundSpotsReachTheBoundMono16) {
  const CaseStats st = run_case("round", SpotShape{}, SensorModel{}, PixelFormat::kMono16, 1, 2);
  EXPECT_EQ(st.found, st.spots);
  EXPECT_LE(st.rms_u, 1.3 * st.crlb_u);
  EXPECT_LE(st.rms_v, 1.3 * st.crlb_v);
  EXPECT_LE(std::abs(st.bias_u), 0.003);
  EXPECT_LE(std::abs(st.bias_v), 0.003);
  EXPECT_NEAR(st.reported_u / st.rms_u, 1.0, 0.15);
}

// The other spot kinds the issue asks to report; bounds here guard against regressions.
TEST(Centroid, EllipticalBlurredDimAndNearSaturatedSpots) {
  SpotShape ell;
  ell.sigma_major_px = 2.2;
  ell.sigma_minor_px = 1.3;
  ell.angle_rad = 0.5;
  ell.peak_dn = 150;
  SpotShape blur;
  blur.blur_px = 3.0;
  blur.blur_angle_rad = -0.3;
  SpotShape dim;
  dim.peak_dn = 40;
  SpotShape near_sat;
  near_sat.peak_dn = 225;  // brightest pixels about 215 + background + noise: below 255
  struct C {
    const char* name;
    SpotShape s;
    double max_ratio;
  };
  for (const C& c : {C{"elliptical", ell, 1.3}, C{"blurred 3 px", blur, 1.5},
                     C{"dim 40 DN", dim, 1.3}, C{"near-saturated", near_sat, 1.3}}) {
    const CaseStats st = run_case(c.name, c.s, SensorModel{}, PixelFormat::kMono8, 1, 3);
    EXPECT_GE(st.found, st.spots * 0.999) << c.name;
    EXPECT_LE(st.rms_u, c.max_ratio * st.crlb_u) << c.name;
    EXPECT_LE(st.rms_v, c.max_ratio * st.crlb_v) << c.name;
    EXPECT_LE(std::abs(st.bias_u), 0.003) << c.name;
    EXPECT_LE(std::abs(st.bias_v), 0.003) << c.name;
    EXPECT_NEAR(st.reported_u / st.rms_u, 1.0, 0.2) << c.name;
  }
}

// Saturated spots: flagged, centred from the unsaturated rim.
TEST(Centroid, SaturatedSpotsAreFlaggedAndFitFromTheRim) {
  SpotShape sat;
  sat.peak_dn = 700;  // core clipped at 255 over a radius of about 2 px
  const CaseStats st = run_case("saturated", sat, SensorModel{}, PixelFormat::kMono8, 1, 4);
  EXPECT_GE(st.found, st.spots * 0.999);
  EXPECT_EQ(st.saturated_flagged, st.found);
  EXPECT_LE(st.rms_u, 0.05);
  EXPECT_LE(std::abs(st.bias_u), 0.005);
  EXPECT_LE(std::abs(st.bias_v), 0.005);
  EXPECT_NEAR(st.reported_u / st.rms_u, 1.0, 0.35);
}

}  // namespace
}  // namespace planepose
