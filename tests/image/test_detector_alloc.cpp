// Detection allocates nothing once the detector and its result have seen a frame of the size:
// the live path runs it 100 times a second per camera.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "planepose/image.hpp"
#include "spot_field.hpp"

#include "support/count_allocations.hpp"

using planepose::testing::g_allocations;

namespace planepose {
namespace {

TEST(DetectorAllocation, NoAllocationPerFrameAfterWarmUp) {
  const testing::SensorModel m;
  // Frames with spots, a saturated spot, a glint, a plume and hot pixels: every code path.
  std::vector<testing::Field> frames;
  for (int k = 0; k < 4; ++k) {
    testing::Field f = testing::make_field(640, 480, PixelFormat::kMono8, m);
    for (int i = 0; i < 12; ++i)
      testing::add_spot(f, {{40.0 + 45 * i + 0.1 * k, 60.0 + 30 * k}, testing::SpotShape{}}, 10);
    testing::SpotShape sat;
    sat.peak_dn = 700;
    testing::add_spot(f, {{300.3, 300.0 + k}, sat}, 12);
    testing::SpotShape glint;
    glint.sigma_major_px = glint.sigma_minor_px = 0.6;
    testing::add_spot(f, {{500.0, 400.0 - k}, glint}, 6);
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x) {
        const double dx = (x - 200 - 5 * k) / 30.0, dy = (y - 350) / 39.0;
        f.signal[static_cast<size_t>(y) * f.width + x] +=
            150 * std::exp(-0.5 * (dx * dx + dy * dy));
      }
    f.signal[100 * 640 + 100 + k] += 120;
    testing::expose(f, m, 60 + k);
    frames.push_back(std::move(f));
  }
  SpotDetector det{DetectorOptions{}};
  DetectionResult r;
  std::vector<TrackingWindow> windows;
  for (int i = 0; i < 12; ++i) windows.push_back({Vec2(40.0 + 45 * i, 60.0), 0});
  for (auto& f : frames) {  // warm-up
    ASSERT_EQ(det.detect(f.view(), &r), DetectStatus::kOk);
    ASSERT_EQ(det.detect_windows(f.view(), windows, &r), DetectStatus::kOk);
  }
  const long before = g_allocations.load();
  size_t spots = 0;
  for (int rep = 0; rep < 5; ++rep)
    for (auto& f : frames) {
      ASSERT_EQ(det.detect(f.view(), &r), DetectStatus::kOk);
      spots += r.spots.size();
      ASSERT_EQ(det.detect_windows(f.view(), windows, &r), DetectStatus::kOk);
      spots += r.spots.size();
    }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(spots, 5u * 4u * 13u);
}

}  // namespace
}  // namespace planepose
