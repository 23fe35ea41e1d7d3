// The detector's gates against false spots, its tracking mode, odd image sizes and bad input.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "planepose/image.hpp"
#include "spot_field.hpp"

namespace planepose {
namespace {

using testing::Field;
using testing::SensorModel;
using testing::SpotShape;

const Spot* nearest(const DetectionResult& r, const Vec2& p, double within) {
  const Spot* best = nullptr;
  for (const Spot& s : r.spots)
    if ((s.pixel - p).norm() < within && (!best || (s.pixel - p).norm() < (best->pixel - p).norm()))
      best = &s;
  return best;
}

const RejectedBlob* rejected_near(const DetectionResult& r, const Vec2& p, double within) {
  for (const RejectedBlob& b : r.rejected)
    if ((b.pixel - p).norm() < within) return &b;
  return nullptr;
}

// Glints, hot pixels, wide blobs and streaks next to real spots: only the spots survive, and
// each false blob is reported with the reason.
TEST(Gates, FalseBlobsAreRejectedWithTheirReason) {
  const SensorModel m;
  Field f = testing::make_field(640, 480, PixelFormat::kMono8, m);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ph(-0.5, 0.5);
  struct Planted {
    Vec2 at;
    BlobReason expect;
  };
  std::vector<Planted> planted;
  SpotShape spot;
  SpotShape glint;
  glint.sigma_major_px = glint.sigma_minor_px = 0.6;
  glint.peak_dn = 220;
  SpotShape wide;
  wide.sigma_major_px = wide.sigma_minor_px = 3.2;
  wide.peak_dn = 90;
  SpotShape streak;
  streak.blur_px = 30;   // far longer than the centroid window
  streak.peak_dn = 600;  // about 75 DN along the streak: one solid region
  for (int k = 0; k < 8; ++k) {
    const double y = 40 + 50 * k;
    const Vec2 a(40 + ph(rng), y + ph(rng)), b(120 + ph(rng), y + ph(rng)),
        c(200 + ph(rng), y + ph(rng)), d(300 + ph(rng), y + ph(rng));
    testing::add_spot(f, {a, spot}, 10);
    testing::add_spot(f, {b, glint}, 10);
    testing::add_spot(f, {c, wide}, 16);
    testing::add_spot(f, {d, streak}, 24);
    planted.push_back({a, BlobReason::kSpot});
    planted.push_back({b, BlobReason::kTooSharp});
    planted.push_back({c, BlobReason::kTooWide});
    planted.push_back({d, BlobReason::kElongated});
    // A hot pixel.
    f.signal[static_cast<size_t>(y) * f.width + 400] += 120;
    planted.push_back({Vec2(400, y), BlobReason::kTooSmall});
  }
  testing::expose(f, m, 12);
  SpotDetector det{DetectorOptions{}};
  DetectionResult r;
  ASSERT_EQ(det.detect(f.view(), &r), DetectStatus::kOk);
  int spots = 0;
  for (const Planted& p : planted) {
    const Spot* s = nearest(r, p.at, 3.0);
    if (p.expect == BlobReason::kSpot) {
      ASSERT_NE(s, nullptr) << p.at.transpose();
      EXPECT_LT((s->pixel - p.at).norm(), 0.1);
      ++spots;
      continue;
    }
    EXPECT_EQ(s, nullptr) << "accepted a " << to_string(p.expect) << " blob at "
                          << p.at.transpose();
    const RejectedBlob* b = rejected_near(r, p.at, 8.0);
    ASSERT_NE(b, nullptr) << p.at.transpose();
    EXPECT_EQ(b->reason, p.expect) << p.at.transpose() << ": " << to_string(b->reason);
  }
  for (const Spot& s : r.spots) {
    bool planted_spot = false;
    for (const Planted& p : planted)
      planted_spot =
          planted_spot || (p.expect == BlobReason::kSpot && (s.pixel - p.at).norm() < 0.1);
    EXPECT_TRUE(planted_spot) << "false spot at " << s.pixel.transpose() << " sigma "
                              << s.sigma_minor_px << "/" << s.sigma_major_px;
  }
  EXPECT_EQ(static_cast<int>(r.spots.size()), spots);
}

// Spots on a bright flame plume (a broad lobe of 150 DN) are still found and centred near
// the bound for their (higher) noise; the plume itself leaves no spot.
TEST(Gates, SpotsOnAFlamePlume) {
  SensorModel m;
  Field f = testing::make_field(640, 480, PixelFormat::kMono8, m);
  // The plume: sigma 30 x 39 px, 150 DN, centred in the image.
  for (int y = 0; y < f.height; ++y)
    for (int x = 0; x < f.width; ++x) {
      const double dx = (x - 320) / 30.0, dy = (y - 240) / 39.0;
      f.signal[static_cast<size_t>(y) * f.width + x] += 150 * std::exp(-0.5 * (dx * dx + dy * dy));
    }
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> ph(-0.5, 0.5);
  std::vector<Vec2> truth;
  for (int frame = 0; frame < 1; ++frame)
    for (int y = 160; y <= 320; y += 20)
      for (int x = 240; x <= 400; x += 20) {
        const Vec2 p(x + ph(rng), y + ph(rng));
        testing::add_spot(f, {p, SpotShape{}}, 10);
        truth.push_back(p);
      }
  double se = 0, crlb = 0;
  int found = 0, trials = 0;
  SpotDetector det{DetectorOptions{}};
  DetectionResult r;
  for (uint32_t seed = 1; seed <= 10; ++seed) {
    testing::expose(f, m, 100 + seed);
    ASSERT_EQ(det.detect(f.view(), &r), DetectStatus::kOk);
    EXPECT_EQ(r.spots.size(), truth.size()) << "seed " << seed;
    for (const Vec2& p : truth) {
      ++trials;
      const Spot* s = nearest(r, p, 1.0);
      if (!s) continue;
      ++found;
      se += (s->pixel - p).squaredNorm() / 2;
      const int ix = static_cast<int>(std::lround(p.x())),
                iy = static_cast<int>(std::lround(p.y()));
      SensorModel local = m;
      local.background_dn = f.signal[static_cast<size_t>(iy) * f.width + ix] -
                            testing::spot_signal(SpotShape{}, p.x(), p.y(), ix, iy);
      const Eigen::Vector2d c = testing::numerical_crlb(SpotShape{}, local, 0.0, 0.0);
      crlb += 0.5 * (c.x() * c.x() + c.y() * c.y());
    }
  }
  const double rms = std::sqrt(se / found), bound = std::sqrt(crlb / found);
  std::printf("[plume] found %d/%d, rms %.4f px, CRLB %.4f px, ratio %.3f\n", found, trials, rms,
              bound, rms / bound);
  EXPECT_EQ(found, trials);
  // The plume's slope and curvature under the window cost a little against the flat bound.
  EXPECT_LE(rms, 1.4 * bound);
}

// Tracking mode finds what the full frame finds, inside the windows only.
TEST(Tracking, WindowsAgreeWithTheFullFrame) {
  const SensorModel m;
  for (PixelFormat fmt : {PixelFormat::kMono8, PixelFormat::kMono16}) {
    Field f = testing::make_field(1280, 1024, fmt, m);
    std::mt19937_64 rng(31);
    std::uniform_real_distribution<double> ux(30, 1250), uy(30, 994), off(-3, 3);
    std::vector<Vec2> truth;
    while (truth.size() < 16) {
      const Vec2 p(ux(rng), uy(rng));
      bool apart = true;
      for (const Vec2& q : truth) apart = apart && (q - p).norm() > 30;
      if (!apart) continue;
      testing::add_spot(f, {p, SpotShape{}}, 10);
      truth.push_back(p);
    }
    testing::expose(f, m, 32);
    SpotDetector det{DetectorOptions{}};
    DetectionResult full, win;
    ASSERT_EQ(det.detect(f.view(), &full), DetectStatus::kOk);
    ASSERT_EQ(full.spots.size(), truth.size());
    // Windows for 12 of the spots, predicted up to 3 px off; one window where there is nothing.
    std::vector<TrackingWindow> windows;
    for (int k = 0; k < 12; ++k) windows.push_back({truth[k] + Vec2(off(rng), off(rng)), 0});
    windows.push_back({Vec2(640, 512), 0});
    ASSERT_EQ(det.detect_windows(f.view(), windows, &win), DetectStatus::kOk);
    ASSERT_EQ(win.spots.size(), 12u) << to_string(fmt);
    for (const Spot& s : win.spots) {
      ASSERT_GE(s.window, 0);
      ASSERT_LT(s.window, 12);
      const Spot* g = nearest(full, s.pixel, 0.5);
      ASSERT_NE(g, nullptr);
      EXPECT_LT((g->pixel - s.pixel).norm(), 0.003) << to_string(fmt);
      EXPECT_LT((truth[s.window] - s.pixel).norm(), 0.1) << to_string(fmt);
      EXPECT_NEAR(g->sigma_u_px, s.sigma_u_px, 0.1 * g->sigma_u_px);
    }
  }
}

// Any resolution, either format: sizes that are no multiple of the tile or the SIMD width.
TEST(Images, OddSizesAndBothFormats) {
  const SensorModel m;
  for (PixelFormat fmt : {PixelFormat::kMono8, PixelFormat::kMono16})
    for (const auto& [w, h] : {std::pair{333, 217}, std::pair{64, 48}, std::pair{1937, 61}}) {
      Field f = testing::make_field(w, h, fmt, m);
      std::vector<Vec2> truth;
      for (int y = 12; y + 12 < h; y += 24)
        for (int x = 12; x + 12 < w; x += 24) {
          truth.emplace_back(x + 0.3, y - 0.2);
          testing::add_spot(f, {truth.back(), SpotShape{}}, 10);
        }
      testing::expose(f, m, 41);
      DetectorOptions o;
      o.max_spots = 4096;
      SpotDetector det(o);
      DetectionResult r;
      ASSERT_EQ(det.detect(f.view(), &r), DetectStatus::kOk) << w << "x" << h;
      EXPECT_EQ(r.spots.size(), truth.size()) << w << "x" << h << " " << to_string(fmt);
      for (const Vec2& p : truth) {
        const Spot* s = nearest(r, p, 0.2);
        EXPECT_NE(s, nullptr) << w << "x" << h << " " << p.transpose();
      }
      // The frame noise (read noise and the background's shot noise), on the same size
      // without spots.
      Field empty = testing::make_field(w, h, fmt, m);
      testing::expose(empty, m, 42);
      ASSERT_EQ(det.detect(empty.view(), &r), DetectStatus::kOk);
      EXPECT_TRUE(r.spots.empty());
      EXPECT_NEAR(r.noise_dn / level_scale(fmt), std::sqrt(9 + 0.05 * 10), 0.25) << w << "x" << h;
    }
}

TEST(Images, BadInputAndGlare) {
  SpotDetector det{DetectorOptions{}};
  DetectionResult r;
  ImageView none;
  EXPECT_EQ(det.detect(none, &r), DetectStatus::kBadImage);
  std::vector<uint8_t> buf(100 * 100, 10);
  ImageView small{buf.data(), 100, 100, 50, PixelFormat::kMono8};  // stride too short
  EXPECT_EQ(det.detect(small, &r), DetectStatus::kBadImage);
  // Noise thresholded at 0.5 sigma: the whole frame is candidates; the result is partial and
  // says so, and nothing breaks.
  SensorModel m;
  Field f = testing::make_field(640, 480, PixelFormat::kMono8, m);
  testing::expose(f, m, 51);
  DetectorOptions o;
  o.threshold_sigma = 0.5;
  o.min_area_px = 1;
  SpotDetector loose(o);
  EXPECT_EQ(loose.detect(f.view(), &r), DetectStatus::kOverflow);
  EXPECT_LE(static_cast<int>(r.spots.size()), o.max_spots);
}

TEST(Options, CheckNamesTheKey) {
  DetectorOptions o;
  EXPECT_EQ(o.check(), "");
  EXPECT_EQ(o.effective_window_radius(), 6);
  o.tile_px = 2;
  EXPECT_NE(o.check().find("detector.tile_px"), std::string::npos) << o.check();
  o = DetectorOptions();
  o.max_sigma_ratio = 0.5;
  EXPECT_NE(o.check().find("detector.max_sigma_ratio"), std::string::npos) << o.check();
  o = DetectorOptions();
  o.spot_sigma_px = -1;
  EXPECT_THROW(SpotDetector{o}, std::invalid_argument);
  EXPECT_EQ(DetectorOptions().saturation_level(PixelFormat::kMono8), 255);
  EXPECT_EQ(DetectorOptions().saturation_level(PixelFormat::kMono16), 65280);
}

}  // namespace
}  // namespace planepose
