// Each distractor switch changes the image as a ground test's distractor would.
#include <gtest/gtest.h>

#include <cmath>
#include <queue>

#include "planepose/render.hpp"
#include "render_test_util.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

using testing::fixed_pose;
using testing::Frame;
using testing::inside;
using testing::make_rig;
using testing::noise_free_options;

struct Rendered {
  Frame frame;
  FrameTruth truth;
};

Rendered render(const Rig& rig, const RenderOptions& o, int camera, int64_t t, const Rigid3& pose,
                uint64_t seed = 3) {
  Renderer r(rig, o, seed);
  Rendered out{Frame(rig.cameras[static_cast<size_t>(camera)]), {}};
  EXPECT_EQ(r.render(camera, t, fixed_pose(pose), out.frame.view(), &out.truth), RenderStatus::kOk);
  return out;
}

// Pixels brighter in `a` than in `b` by more than `by` DN, grouped 8-connected.
std::vector<int> blobs(const Frame& a, const Frame& b, double by) {
  std::vector<uint8_t> mask(static_cast<size_t>(a.width) * a.height, 0);
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      mask[static_cast<size_t>(y) * a.width + x] = a.dn(x, y) - b.dn(x, y) > by;
  std::vector<int> sizes;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i] != 1) continue;
    int n = 0;
    std::queue<size_t> q;
    q.push(i);
    mask[i] = 2;
    while (!q.empty()) {
      const size_t p = q.front();
      q.pop();
      ++n;
      const int x = static_cast<int>(p % a.width), y = static_cast<int>(p / a.width);
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= a.width || ny >= a.height) continue;
          const size_t k = static_cast<size_t>(ny) * a.width + nx;
          if (mask[k] == 1) {
            mask[k] = 2;
            q.push(k);
          }
        }
    }
    sizes.push_back(n);
  }
  return sizes;
}

int count_kind(const FrameTruth& t, DistractorKind k) {
  int n = 0;
  for (const DistractorTruth& d : t.distractors) n += d.kind == k;
  return n;
}

TEST(Distractors, PlumeAddsALargeBrightFlickeringMovingBlobNearTheSpots) {
  const Rig rig = make_rig();
  RenderOptions o = noise_free_options();
  o.background_dn = 10;
  const Rendered base = render(rig, o, 0, 0, rig.world_from_ground);
  o.plumes.count = 1;
  const Rendered with = render(rig, o, 0, 0, rig.world_from_ground);
  ASSERT_EQ(count_kind(with.truth, DistractorKind::kPlume), 1);
  const DistractorTruth& p = with.truth.distractors.front();
  const auto sizes = blobs(with.frame, base.frame, 20);
  ASSERT_FALSE(sizes.empty());
  // radius 60 px, peak ~150 DN: thousands of pixels 20 DN above the background.
  EXPECT_GT(*std::max_element(sizes.begin(), sizes.end()), 3000);
  // Born near a spot (within ~2 radii plus its drift), so that it overlaps spots.
  double nearest = 1e9;
  for (const SpotTruth& s : with.truth.spots)
    nearest = std::min(nearest, (s.pixel - p.pixel).norm());
  EXPECT_LT(nearest, 3 * o.plumes.radius_px + 100);
  // Spots are unchanged by the switch itself.
  EXPECT_EQ(with.truth.spots.size(), base.truth.spots.size());
  // Flicker and drift: over a second the brightness varies and the centre moves.
  double lo = 1e9, hi = 0;
  Vec2 first = p.pixel, last = p.pixel;
  Renderer r(rig, o, 3);
  Frame f(rig.cameras[0]);
  FrameTruth t;
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(r.render(0, k * 10'000'000LL, fixed_pose(rig.world_from_ground), f.view(), &t),
              RenderStatus::kOk);
    ASSERT_EQ(count_kind(t, DistractorKind::kPlume), 1);
    lo = std::min(lo, t.distractors.front().peak_dn);
    hi = std::max(hi, t.distractors.front().peak_dn);
    if (k == 0) first = t.distractors.front().pixel;
    last = t.distractors.front().pixel;
  }
  EXPECT_GT(hi - lo, 0.5 * o.plumes.peak_dn);
  EXPECT_GT((last - first).norm(), 5.0);
}

TEST(Distractors, GlintsAreSmallBrightSpotsThatTwinkle) {
  const Rig rig = make_rig();
  RenderOptions o = noise_free_options();
  const Rendered base = render(rig, o, 0, 0, rig.world_from_ground);
  o.glints.count = 30;
  o.glints.probability = 1.0;
  const Rendered with = render(rig, o, 0, 0, rig.world_from_ground);
  EXPECT_EQ(count_kind(with.truth, DistractorKind::kGlint), 30);
  const auto sizes = blobs(with.frame, base.frame, 10);
  EXPECT_GE(sizes.size(), 25u);  // a few may touch each other or a spot
  int small = 0;
  for (int s : sizes) small += s <= 12;
  EXPECT_GE(small, 25);
  for (const DistractorTruth& d : with.truth.distractors) EXPECT_GT(d.peak_dn, 40);
  // Twinkling: each site is lit in about `probability` of the frames.
  o.glints.probability = 0.3;
  Renderer r(rig, o, 3);
  Frame f(rig.cameras[0]);
  FrameTruth t;
  int lit = 0;
  const int frames = 100;
  for (int k = 0; k < frames; ++k) {
    ASSERT_EQ(r.render(0, k * 10'000'000LL, fixed_pose(rig.world_from_ground), f.view(), &t),
              RenderStatus::kOk);
    lit += count_kind(t, DistractorKind::kGlint);
  }
  const double n = 30.0 * frames, sd = std::sqrt(n * 0.3 * 0.7);
  EXPECT_NEAR(lit, 0.3 * n, 4 * sd);
}

TEST(Distractors, ReflectionsAreWeakWiderDuplicatesAtAnOffset) {
  const Rig rig = testing::mono16(make_rig());
  RenderOptions o = noise_free_options();
  const Rendered base = render(rig, o, 0, 0, rig.world_from_ground);
  o.reflections.fraction = 1.0;
  const Rendered with = render(rig, o, 0, 0, rig.world_from_ground);
  ASSERT_EQ(count_kind(with.truth, DistractorKind::kReflection),
            static_cast<int>(with.truth.spots.size()));
  for (const DistractorTruth& d : with.truth.distractors) {
    const SpotTruth* s = nullptr;
    for (const SpotTruth& st : with.truth.spots)
      if (st.label == d.source) s = &st;
    ASSERT_TRUE(s);
    EXPECT_TRUE(s->has_reflection);
    // 60 mm on the wall at ~4.7 mm/px.
    EXPECT_NEAR((d.pixel - s->pixel).norm(), 60 / 4.7, 2.0);
    // Gain 0.15 spread over widen^2 = 2.25 the area: peak ~ 0.067 of the spot's.
    EXPECT_NEAR(d.peak_dn / s->peak_dn, 0.15 / 2.25, 0.01);
    if (!inside(with.frame, d.pixel, 10)) continue;
    const int x = static_cast<int>(std::lround(d.pixel.x())),
              y = static_cast<int>(std::lround(d.pixel.y()));
    EXPECT_NEAR(with.frame.dn(x, y) - base.frame.dn(x, y), d.peak_dn, 0.15 * d.peak_dn);
  }
  // The spots themselves are untouched.
  for (size_t i = 0; i < base.truth.spots.size(); ++i)
    EXPECT_EQ(base.truth.spots[i].centroid, with.truth.spots[i].centroid);
}

TEST(Distractors, OcclusionRemovesTheSpotsInItsRectangle) {
  const Rig rig = make_rig();
  RenderOptions o = noise_free_options();
  // Wall 1, left of x = 3000 mm and below y = 2000 mm... the zero pose puts the disk B beams at
  // x = 3000 and the disk A beams at y = 2000, so cover x < 3000 across the whole height.
  o.occlusions.push_back({0, -1e4, 2990, -1e4, 1e4});
  const Rendered with = render(rig, o, 0, 0, rig.world_from_ground);
  int occluded = 0, visible = 0;
  for (const SpotTruth& s : with.truth.spots) {
    const bool in = s.point_in_wall.x() < 2990;
    EXPECT_EQ(s.state, in ? SpotState::kOccluded : SpotState::kVisible);
    if (!in) {
      ++visible;
      continue;
    }
    ++occluded;
    EXPECT_EQ(s.flux_dn, 0);
    // Nothing at all where the spot would have been.
    double sum = 0;
    testing::centroid(with.frame, s.pixel, 8, 0, &sum);
    EXPECT_EQ(sum, 0);
  }
  EXPECT_GE(occluded, 2);
  EXPECT_GE(visible, 2);
  // Another wall's occlusion leaves camera 0 alone.
  o.occlusions = {{1, -1e4, 1e4, -1e4, 1e4}};
  const Rendered other = render(rig, o, 0, 0, rig.world_from_ground);
  for (const SpotTruth& s : other.truth.spots) EXPECT_EQ(s.state, SpotState::kVisible);
}

TEST(Distractors, DroppedSpotsVanishAtTheConfiguredRate) {
  const Rig rig = make_rig();
  RenderOptions o = noise_free_options();
  o.drop_probability = 0.3;
  Renderer r(rig, o, 3);
  Frame f(rig.cameras[1]);
  FrameTruth t;
  int dropped = 0, total = 0;
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(r.render(1, k * 10'000'000LL, fixed_pose(rig.world_from_ground), f.view(), &t),
              RenderStatus::kOk);
    for (const SpotTruth& s : t.spots) {
      ++total;
      if (s.state != SpotState::kDropped) continue;
      ++dropped;
      EXPECT_EQ(s.flux_dn, 0);
      double sum = 0;
      testing::centroid(f, s.pixel, 6, 0, &sum);
      EXPECT_EQ(sum, 0);
    }
  }
  ASSERT_EQ(total, 1600);
  const double sd = std::sqrt(total * 0.3 * 0.7);
  EXPECT_NEAR(dropped, 0.3 * total, 4 * sd);
}

TEST(Distractors, EveryDistractorIsDeterministicToo) {
  const Rig rig = make_rig();
  const RenderOptions o = testing::all_distractors_options(0.2);
  const Rendered a = render(rig, o, 1, 777'000'000, rig.world_from_ground, 5);
  const Rendered b = render(rig, o, 1, 777'000'000, rig.world_from_ground, 5);
  EXPECT_EQ(a.frame.bytes, b.frame.bytes);
  EXPECT_EQ(a.truth.distractors.size(), b.truth.distractors.size());
}

}  // namespace
}  // namespace planepose
