// The renderer's geometry, determinism and sensor model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <stdexcept>

#include "planepose/render.hpp"
#include "render_test_util.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

using testing::centroid;
using testing::fixed_pose;
using testing::Frame;
using testing::inside;
using testing::make_rig;
using testing::mono16;
using testing::noise_free_options;
using testing::test_options;

Rigid3 pose_of(const Rig& rig, double pitch_deg, double yaw_deg, double roll_deg,
               const Vec3& t = Vec3::Zero()) {
  return world_from_body(
      rig, Rigid3{rotation_from_euler(
                      {deg_to_rad(pitch_deg), deg_to_rad(yaw_deg), deg_to_rad(roll_deg), false}),
                  t});
}

const SpotTruth* find(const FrameTruth& t, const SpotLabel& l) {
  for (const SpotTruth& s : t.spots)
    if (s.label == l) return &s;
  return nullptr;
}

// Footprints of the noise-free 16-bit rig: what the spots look like before any noise.
class RenderFootprint : public ::testing::Test {
 protected:
  const Rig rig = mono16(make_rig());
  const RenderOptions o = noise_free_options();
  Renderer r{rig, o, 5};
};

TEST(Render, SameSeedSameBytesOtherSeedOtherBytes) {
  const Rig rig = make_rig();
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(rig, Trajectory(TrajectoryKind::kPaper52).ground_from_body(t * 1e-9));
  };
  Renderer a(rig, test_options(), 7), b(rig, test_options(), 7), c(rig, test_options(), 8);
  Frame fa(rig.cameras[0]), fb(rig.cameras[0]), fc(rig.cameras[0]), fd(rig.cameras[0]);
  const int64_t t = 1'230'000'000;
  ASSERT_EQ(a.render(0, t, pose, fa.view()), RenderStatus::kOk);
  // Other frames in between must not change what a frame looks like.
  ASSERT_EQ(b.render(0, t + 10'000'000, pose, fb.view()), RenderStatus::kOk);
  ASSERT_EQ(b.render(1, t, pose, fd.view()), RenderStatus::kOk);
  ASSERT_EQ(b.render(0, t, pose, fb.view()), RenderStatus::kOk);
  EXPECT_EQ(fa.bytes, fb.bytes);
  ASSERT_EQ(c.render(0, t, pose, fc.view()), RenderStatus::kOk);
  EXPECT_NE(fa.bytes, fc.bytes);
  // Another instant of the same seed differs too (fresh noise every frame).
  ASSERT_EQ(a.render(0, t + 10'000'000, pose, fd.view()), RenderStatus::kOk);
  EXPECT_NE(fa.bytes, fd.bytes);
  // A second render of the same frame by the same renderer is identical.
  ASSERT_EQ(a.render(0, t, pose, fd.view()), RenderStatus::kOk);
  EXPECT_EQ(fa.bytes, fd.bytes);
}

TEST(Render, BadArgumentsAreReportedNotRendered) {
  const Rig rig = make_rig();
  Renderer r(rig, test_options(), 1);
  Frame f(rig.cameras[0]);
  const PoseFunction pose = fixed_pose(rig.world_from_ground);
  EXPECT_EQ(r.render(2, 0, pose, f.view()), RenderStatus::kBadCamera);
  ImageView small = f.view();
  small.width = 640;
  EXPECT_EQ(r.render(0, 0, pose, small), RenderStatus::kBadImage);
  ImageView wrong = f.view();
  wrong.format = PixelFormat::kMono16;
  EXPECT_EQ(r.render(0, 0, pose, wrong), RenderStatus::kBadImage);
  EXPECT_EQ(r.render(0, 10, 5, pose, f.view()), RenderStatus::kBadImage);  // t1 < t0
  RenderOptions bad = test_options();
  bad.spot_sigma_px = -1;
  EXPECT_THROW(Renderer(rig, bad, 1), std::invalid_argument);
  bad = test_options();
  bad.occlusions.push_back({5, 0, 1, 0, 1});
  try {
    Renderer(rig, bad, 1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("occlusions[0].wall"), std::string::npos) << e.what();
  }
}

// The renderer's own beam-wall hit must follow predict_spots() / predict_pixels() exactly,
// including the spots that miss a wall's rectangle.
TEST(RenderGeometry, SpotsAgreeWithTheMeasurementCoresProjection) {
  Rig rig = make_rig();
  rig.walls[0].x_min_mm = 2500;  // part of wall 1 is missing: some spots fall beside it
  rig.walls[1].y_max_mm = 2100;
  Renderer r(rig, noise_free_options(), 3);
  Frame f0(rig.cameras[0]), f1(rig.cameras[1]);
  FrameTruth truth;
  int compared = 0;
  for (int i = 0; i < 12; ++i) {
    const Rigid3 w = pose_of(rig, 9 * std::sin(i), 18 * std::cos(1.3 * i), 5 * std::sin(0.7 * i),
                             Vec3(30 * std::sin(i), -20 * std::cos(i), 15));
    std::map<std::pair<int, int>, Vec2> want;  // (camera, label index) -> pixel
    for (const PredictedPixel& p : predict_pixels(rig, w))
      want[{p.camera, p.spot.label.disk * 100 + p.spot.label.beam * 2 + (p.spot.label.end > 0)}] =
          p.pixel;
    std::set<std::pair<int, int>> got;
    for (int c = 0; c < 2; ++c) {
      ASSERT_EQ(r.render(c, 0, 0, fixed_pose(w), c ? f1.view() : f0.view(), &truth),
                RenderStatus::kOk);
      for (const SpotTruth& s : truth.spots) {
        EXPECT_EQ(s.camera, c);
        const int key = s.label.disk * 100 + s.label.beam * 2 + (s.label.end > 0);
        if (s.state != SpotState::kVisible) continue;
        const auto it = want.find({c, key});
        ASSERT_NE(it, want.end()) << "spot rendered that predict_pixels does not have";
        EXPECT_LT((s.pixel - it->second).norm(), 1e-9);
        got.insert({c, key});
        ++compared;
      }
    }
    for (const auto& [k, px] : want)
      EXPECT_TRUE(got.count(k)) << "spot missing at " << px.transpose();
  }
  EXPECT_GT(compared, 100);
}

// Noise-free Mono16: the intensity-weighted centre of a rendered spot is the projected beam hit,
// at every sub-pixel phase, round and oblique.
TEST_F(RenderFootprint, NoiseFreeCentroidIsTheProjectedBeamHit) {
  Frame f(rig.cameras[1]);
  FrameTruth truth;
  double worst = 0, worst_truth = 0, max_elongation = 1;
  int checked = 0;
  for (const double yaw : {0.0, 25.0}) {
    for (int ix = 0; ix < 4; ++ix)
      for (int iy = 0; iy < 4; ++iy) {
        // ~4.7 mm per px on the wall: quarter-pixel steps of the whole spot pattern.
        const Rigid3 w = pose_of(rig, yaw > 0 ? 8 : 0, yaw, 0, Vec3(1.2 * ix, 1.2 * iy, 0));
        ASSERT_EQ(r.render(1, 0, 0, fixed_pose(w), f.view(), &truth), RenderStatus::kOk);
        for (const SpotTruth& s : truth.spots) {
          if (s.state != SpotState::kVisible || !inside(f, s.pixel, 12)) continue;
          const Vec2 c = centroid(f, s.pixel, 10);
          worst = std::max(worst, (c - s.pixel).norm());
          worst_truth = std::max(worst_truth, (s.centroid - s.pixel).norm());
          max_elongation = std::max(max_elongation, s.sigma_major_px / s.sigma_minor_px);
          ++checked;
        }
      }
  }
  std::printf("noise-free centroid vs projected beam hit: max %.1e px (image), %.1e px (truth)\n",
              worst, worst_truth);
  EXPECT_GT(checked, 100);
  EXPECT_LT(worst, 0.005);
  EXPECT_LT(worst_truth, 0.001);
  // The yawed pose makes the beams meet wall 2 at up to ~33 deg: clearly elliptical footprints.
  EXPECT_GT(max_elongation, 1.12);
}

// Pixel integration, checked against brute-force integration of the truth's footprint over
// 32 x 32 points per pixel, for an oblique (rotated) footprint.
TEST_F(RenderFootprint, PixelValuesAreTheFootprintIntegratedOverEachPixel) {
  Frame f(rig.cameras[1]);
  FrameTruth truth;
  const Rigid3 w = pose_of(rig, 20, 28, 10);
  ASSERT_EQ(r.render(1, 0, 0, fixed_pose(w), f.view(), &truth), RenderStatus::kOk);
  const double flux = o.spot_peak_dn * 2 * kPi * o.spot_sigma_px * o.spot_sigma_px;
  int spots = 0;
  for (const SpotTruth& s : truth.spots) {
    if (s.state != SpotState::kVisible || !inside(f, s.pixel, 15)) continue;
    ++spots;
    const double c = std::cos(s.major_angle_rad), sn = std::sin(s.major_angle_rad);
    Eigen::Matrix2d rot;
    rot << c, -sn, sn, c;
    const Eigen::Matrix2d cov =
        rot *
        Vec2(s.sigma_major_px * s.sigma_major_px, s.sigma_minor_px * s.sigma_minor_px)
            .asDiagonal() *
        rot.transpose();
    const Eigen::Matrix2d inv = cov.inverse();
    const double norm = flux / (2 * kPi * std::sqrt(cov.determinant()));
    double max_err = 0, max_point_err = 0;
    const int cx = static_cast<int>(std::lround(s.pixel.x()));
    const int cy = static_cast<int>(std::lround(s.pixel.y()));
    for (int y = cy - 5; y <= cy + 5; ++y)
      for (int x = cx - 5; x <= cx + 5; ++x) {
        double sum = 0;
        constexpr int n = 32;
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) {
            const Vec2 d = Vec2(x - 0.5 + (i + 0.5) / n, y - 0.5 + (j + 0.5) / n) - s.pixel;
            sum += std::exp(-0.5 * d.dot(inv * d));
          }
        const double want = norm * sum / (n * n);
        const Vec2 d = Vec2(x, y) - s.pixel;
        const double point = norm * std::exp(-0.5 * d.dot(inv * d));
        max_err = std::max(max_err, std::abs(f.dn(x, y) - want));
        max_point_err = std::max(max_point_err, std::abs(point - want));
      }
    // Quantisation is 1/256 DN; the remainder is the brute force's own midpoint error.
    EXPECT_LT(max_err, 0.01) << "peak " << s.peak_dn;
    // Point sampling would be off by several DN: the check can tell the two apart.
    EXPECT_GT(max_point_err, 1.0);
  }
  EXPECT_GE(spots, 6);
}

TEST_F(RenderFootprint, FluxIsConservedWhateverTheFootprint) {
  Frame f(rig.cameras[0]);
  FrameTruth straight, oblique;
  ASSERT_EQ(r.render(0, 0, 0, fixed_pose(rig.world_from_ground), f.view(), &straight),
            RenderStatus::kOk);
  const double flux = o.spot_peak_dn * 2 * kPi * o.spot_sigma_px * o.spot_sigma_px;
  for (const SpotTruth& s : straight.spots) {
    ASSERT_EQ(s.state, SpotState::kVisible);
    EXPECT_NEAR(s.flux_dn, flux, 1e-4 * flux);
    double image_flux = 0;
    centroid(f, s.pixel, 10, 0, &image_flux);
    EXPECT_NEAR(image_flux, flux, 1e-3 * flux);
    // Near normal incidence at the zero pose: about the configured sigma.
    EXPECT_NEAR(s.sigma_minor_px, o.spot_sigma_px, 0.1);
  }
  ASSERT_EQ(r.render(0, 0, 0, fixed_pose(pose_of(rig, 0, 30, 0)), f.view(), &oblique),
            RenderStatus::kOk);
  for (const SpotTruth& s : oblique.spots) {
    if (s.state != SpotState::kVisible) continue;
    const SpotTruth* z = find(straight, s.label);
    ASSERT_TRUE(z);
    // Same flux over another footprint area: the peak scales with 1 / (sigma_major sigma_minor).
    EXPECT_NEAR(s.flux_dn, flux, 1e-3 * flux);
    const double area = s.sigma_major_px * s.sigma_minor_px;
    const double area0 = z->sigma_major_px * z->sigma_minor_px;
    EXPECT_NEAR(s.peak_dn / z->peak_dn, area0 / area, 0.05 * area0 / area);
  }
}

// Where the camera sees the wall head-on (the image centre), the footprint is the beam's
// 1 / cos(incidence) stretch alone, along the direction of incidence.
TEST_F(RenderFootprint, ObliqueIncidenceStretchesTheFootprintByOneOverCosine) {
  Frame f(rig.cameras[0]);
  FrameTruth truth;
  const Vec2 pp(rig.cameras[0].model.intrinsics.cx, rig.cameras[0].model.intrinsics.cy);
  // The vehicle 2000 mm to the side, yawed until a beam lands at the image centre.
  double best = 1e9;
  SpotTruth pick;
  Rigid3 pick_pose;
  for (double yaw = -40; yaw <= 40; yaw += 0.25) {
    const Rigid3 w = pose_of(rig, 0, yaw, 0, Vec3(-2000, 0, 0));
    ASSERT_EQ(r.render(0, 0, 0, fixed_pose(w), f.view(), &truth), RenderStatus::kOk);
    for (const SpotTruth& s : truth.spots)
      if (s.state == SpotState::kVisible && (s.pixel - pp).norm() < best) {
        best = (s.pixel - pp).norm();
        pick = s;
        pick_pose = w;
      }
  }
  ASSERT_LT(best, 15);
  const Disk& disk = rig.target.disks[static_cast<size_t>(pick.label.disk)];
  const Vec3 d = beam_in_world(disk, pick.label.beam, pick_pose).direction;
  const double cos_inc = std::abs(d.z());
  ASSERT_LT(cos_inc, std::cos(deg_to_rad(20)));
  EXPECT_NEAR(pick.sigma_major_px / pick.sigma_minor_px, 1 / cos_inc, 0.015 / cos_inc);
  EXPECT_NEAR(pick.sigma_minor_px, 1.5, 0.03);
  // Incidence along wall x, which this camera images along -u: the major axis is horizontal.
  EXPECT_LT(std::abs(std::sin(pick.major_angle_rad)), 0.1);
}

TEST_F(RenderFootprint, MotionBlurSmearsAlongThePathAroundTheMidExposureCentre) {
  Frame f(rig.cameras[0]);
  // Yawing at 40 deg/s: the spots move ~3 px during the 5 ms exposure.
  const PoseFunction pose = [&](int64_t t) { return pose_of(rig, 0, 40.0 * t * 1e-9, 0); };
  FrameTruth moving, still;
  const int64_t t0 = 100'000'000, t1 = t0 + 5'000'000;
  ASSERT_EQ(r.render(0, t0, t1, pose, f.view(), &moving), RenderStatus::kOk);
  Frame g(rig.cameras[0]);
  ASSERT_EQ(r.render(0, (t0 + t1) / 2, (t0 + t1) / 2, pose, g.view(), &still), RenderStatus::kOk);
  int n = 0;
  for (const SpotTruth& s : moving.spots) {
    if (s.state != SpotState::kVisible || !inside(f, s.pixel, 15)) continue;
    const SpotTruth* z = find(still, s.label);
    ASSERT_TRUE(z);
    EXPECT_GT(s.blur_px, 2.0);
    EXPECT_LT((s.pixel - z->pixel).norm(), 1e-9);  // the same mid-exposure centre
    // A nearly straight, uniform path: the blurred centroid stays on the mid-exposure centre.
    EXPECT_LT((s.centroid - s.pixel).norm(), 0.02);
    EXPECT_LT((centroid(f, s.pixel, 12) - s.pixel).norm(), 0.02);
    EXPECT_NEAR(s.flux_dn, z->flux_dn, 1e-3 * z->flux_dn);
    // Second moment along the path grows by L^2 / 12 (a box of length L convolved in).
    auto moment = [&](const Frame& im, const Vec2& c, const Vec2& dir) {
      double s0 = 0, s2 = 0;
      for (int y = static_cast<int>(c.y()) - 12; y <= static_cast<int>(c.y()) + 12; ++y)
        for (int x = static_cast<int>(c.x()) - 12; x <= static_cast<int>(c.x()) + 12; ++x) {
          const double v = im.dn(x, y), d = (Vec2(x, y) - c).dot(dir);
          s0 += v;
          s2 += v * d * d;
        }
      return s2 / s0;
    };
    // Direction of motion: from the spot at t0 to the spot at t1, via predict_pixels.
    Vec2 a = Vec2::Zero(), b = Vec2::Zero();
    for (const PredictedPixel& p : predict_pixels(rig, pose(t0)))
      if (p.camera == 0 && p.spot.label == s.label) a = p.pixel;
    for (const PredictedPixel& p : predict_pixels(rig, pose(t1)))
      if (p.camera == 0 && p.spot.label == s.label) b = p.pixel;
    const Vec2 dir = (b - a).normalized();
    const double grow = moment(f, s.pixel, dir) - moment(g, z->pixel, dir);
    const double want = (b - a).squaredNorm() / 12;
    EXPECT_NEAR(grow, want, 0.05 * want + 0.01);
    ++n;
  }
  EXPECT_GE(n, 6);
}

TEST(RenderGeometry, SpotsOffTheImageAreReportedAsSuch) {
  Rig rig = make_rig();
  rig.cameras[0].model.intrinsics.cx += 900;  // the camera looks far to one side
  Renderer r(rig, noise_free_options(), 5);
  Frame f(rig.cameras[0]);
  FrameTruth truth;
  ASSERT_EQ(r.render(0, 0, 0, fixed_pose(rig.world_from_ground), f.view(), &truth),
            RenderStatus::kOk);
  int outside = 0;
  for (const SpotTruth& s : truth.spots) {
    if (s.state == SpotState::kOutsideImage) {
      ++outside;
      EXPECT_EQ(s.flux_dn, 0);
    }
  }
  EXPECT_GT(outside, 0);
}

// --- sensor model ---

// A rig with cameras but no target: flat fields.
Rig flat_rig(PixelFormat format, int w = 256, int h = 200) {
  Rig rig = make_rig();
  rig.target.disks.clear();
  for (Camera& c : rig.cameras) {
    c = testing::make_camera(c.id.c_str(), c.wall, c.wall == 0, 3000, 2000, 4500, 960, w, h);
    c.pixel_format = format;
  }
  return rig;
}

struct Moments {
  double mean = 0, var = 0;
};
Moments moments(const std::vector<double>& v) {
  Moments m;
  for (double x : v) m.mean += x;
  m.mean /= v.size();
  for (double x : v) m.var += (x - m.mean) * (x - m.mean);
  m.var /= v.size() - 1;
  return m;
}

TEST(RenderSensor, FlatFieldMeanAndVarianceFollowTheModel) {
  for (const PixelFormat format : {PixelFormat::kMono16, PixelFormat::kMono8}) {
    const Rig rig = flat_rig(format);
    RenderOptions o = test_options();
    o.background_dn = 60;
    o.gradient_x_dn = o.gradient_y_dn = 0;  // flat: the spatial variance is the noise alone
    o.read_noise_dn = 3;
    o.gain_dn_per_e = 0.5;
    Renderer r(rig, o, 11);
    Frame f(rig.cameras[0]);
    // Spatial statistics over frames, and temporal statistics of fixed pixels.
    std::vector<double> spatial;
    std::vector<std::vector<double>> temporal(64);
    for (int k = 0; k < 40; ++k) {
      ASSERT_EQ(r.render(0, k * 10'000'000LL, fixed_pose(rig.world_from_ground), f.view()),
                RenderStatus::kOk);
      for (int y = 0; y < f.height; ++y)
        for (int x = 0; x < f.width; ++x) spatial.push_back(f.dn(x, y));
      for (int p = 0; p < 64; ++p) temporal[p].push_back(f.dn(3 + 3 * p, 7 + 2 * p));
    }
    // Model: read^2 + gain * level, plus the quantisation step^2 / 12.
    const double step = format == PixelFormat::kMono8 ? 1.0 : 1.0 / 256;
    const double want_var = 9 + 0.5 * 60 + step * step / 12;
    const Moments m = moments(spatial);
    EXPECT_NEAR(m.mean, 60, 0.05 * 60);
    EXPECT_NEAR(m.mean, 60, 0.02);  // in fact far closer than 5 %
    EXPECT_NEAR(m.var, want_var, 0.05 * want_var);
    double tvar = 0;
    for (const auto& t : temporal) tvar += moments(t).var / temporal.size();
    // 64 x 39 degrees of freedom: ~2.5 % standard error on the variance.
    EXPECT_NEAR(tvar, want_var, 0.1 * want_var) << "frames must not repeat their noise";
  }
}

TEST(RenderSensor, GradientShapesTheBackground) {
  const Rig rig = flat_rig(PixelFormat::kMono16);
  RenderOptions o = noise_free_options();
  o.background_dn = 20;
  o.gradient_x_dn = 8;
  o.gradient_y_dn = -4;
  Renderer r(rig, o, 1);
  Frame f(rig.cameras[0]);
  ASSERT_EQ(r.render(0, 0, fixed_pose(rig.world_from_ground), f.view()), RenderStatus::kOk);
  EXPECT_NEAR(f.dn(0, 0), 20 - 4 + 2, 0.01);
  EXPECT_NEAR(f.dn(f.width - 1, 0), 20 + 4 + 2, 0.01);
  EXPECT_NEAR(f.dn(0, f.height - 1), 20 - 4 - 2, 0.01);
  EXPECT_NEAR(f.dn(f.width / 2, f.height / 2), 20, 0.05);
}

TEST(RenderSensor, SpotShotNoiseGrowsWithSignal) {
  const Rig rig = mono16(make_rig());
  RenderOptions o = test_options();
  o.background_dn = 10;
  o.gradient_x_dn = o.gradient_y_dn = 0;
  o.read_noise_dn = 2;
  o.gain_dn_per_e = 0.2;
  Renderer r(rig, o, 4);
  RenderOptions quiet = noise_free_options();
  Renderer clean(rig, quiet, 4);
  Frame f(rig.cameras[0]), g(rig.cameras[0]);
  FrameTruth truth;
  ASSERT_EQ(clean.render(0, 0, 0, fixed_pose(rig.world_from_ground), g.view(), &truth),
            RenderStatus::kOk);
  const SpotTruth& s = truth.spots.front();
  const int px = static_cast<int>(std::lround(s.pixel.x())),
            py = static_cast<int>(std::lround(s.pixel.y()));
  const double signal = g.dn(px, py);
  ASSERT_GT(signal, 100);
  std::vector<double> at_peak;
  for (int k = 0; k < 400; ++k) {
    ASSERT_EQ(r.render(0, k * 10'000'000LL, k * 10'000'000LL, fixed_pose(rig.world_from_ground),
                       f.view()),
              RenderStatus::kOk);
    at_peak.push_back(f.dn(px, py));
  }
  const Moments m = moments(at_peak);
  const double want_var = 4 + 0.2 * (10 + signal);
  EXPECT_NEAR(m.mean, 10 + signal, 0.01 * (10 + signal));
  // 400 samples: ~7 % standard error of a variance; 4 sigma.
  EXPECT_NEAR(m.var, want_var, 0.28 * want_var);
}

TEST(RenderSensor, SaturationClipsAndMono16MatchesMono8) {
  Rig rig8 = make_rig();
  const Rig rig16 = mono16(rig8);
  RenderOptions o = test_options();
  o.spot_peak_dn = 400;  // above full scale
  Renderer r8(rig8, o, 9), r16(rig16, o, 9);
  Frame f8(rig8.cameras[0]), f16(rig16.cameras[0]);
  FrameTruth truth;
  ASSERT_EQ(r8.render(0, 0, fixed_pose(rig8.world_from_ground), f8.view(), &truth),
            RenderStatus::kOk);
  ASSERT_EQ(r16.render(0, 0, fixed_pose(rig8.world_from_ground), f16.view()), RenderStatus::kOk);
  int max8 = 0, max16 = 0, worst = 0;
  for (int y = 0; y < f8.height; ++y)
    for (int x = 0; x < f8.width; ++x) {
      max8 = std::max(max8, f8.raw(x, y));
      max16 = std::max(max16, f16.raw(x, y));
      // Same scene and noise, finer quantisation: Mono16 / 256 rounds to the Mono8 value.
      worst = std::max(worst, std::abs(f8.raw(x, y) - ((f16.raw(x, y) + 128) >> 8)));
    }
  EXPECT_EQ(max8, 255);
  EXPECT_EQ(max16, 65535);
  EXPECT_LE(worst, 1);
  // The truth keeps the unclipped footprint.
  EXPECT_GT(truth.spots.front().peak_dn, 300);
}

TEST(RenderSensor, HotPixelsAreAFixedPatternOfTheSeed) {
  const Rig rig = flat_rig(PixelFormat::kMono8, 400, 300);
  RenderOptions o = noise_free_options();
  o.background_dn = 10;
  o.hot_pixel_fraction = 1e-3;
  o.hot_pixel_dn = 100;
  auto hot_set = [&](uint64_t seed, int64_t t) {
    Renderer r(rig, o, seed);
    Frame f(rig.cameras[0]);
    EXPECT_EQ(r.render(0, t, fixed_pose(rig.world_from_ground), f.view()), RenderStatus::kOk);
    std::set<int> hot;
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x)
        if (f.raw(x, y) > 40) hot.insert(y * f.width + x);
    return hot;
  };
  const auto a = hot_set(1, 0), b = hot_set(1, 990'000'000), c = hot_set(2, 0);
  EXPECT_NEAR(static_cast<double>(a.size()), 120, 12);  // 1e-3 of 120000, few collisions
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(Render, RenderFramesRendersTheGrid) {
  const Rig rig = make_rig();
  Renderer r(rig, test_options(), 1);
  Frame f(rig.cameras[0]);
  const int64_t spots =
      render_frames(r, Trajectory(TrajectoryKind::kPaper52), 0, 0, 0, 5, f.view());
  EXPECT_EQ(spots, 5 * 8);  // 8 beam ends on wall 1, all in view
  EXPECT_EQ(frame_period_ns(100.0), 10'000'000);
  EXPECT_EQ(frame_period_ns(30.0), 33'333'333);
}

}  // namespace
}  // namespace planepose
