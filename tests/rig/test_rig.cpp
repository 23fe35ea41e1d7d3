#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "planepose/rig.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

using testing::make_rig;

TEST(ForwardModel, EveryBeamEndLandsOnTheFacingWall) {
  const Rig rig = make_rig();
  const Rigid3 w = world_from_body(rig, Rigid3::identity());
  const auto spots = predict_spots(rig, w);
  ASSERT_EQ(spots.size(), 16u);
  for (const PredictedSpot& s : spots) {
    // Body z points at wall 2 at the zero pose, so + ends hit wall 2 and - ends wall 1.
    EXPECT_EQ(s.wall, s.label.end > 0 ? 1 : 0);
    EXPECT_NEAR(s.point_in_wall.z(), 0.0, 1e-12);
    const Line3 beam =
        beam_in_world(rig.target.disks[static_cast<size_t>(s.label.disk)], s.label.beam, w);
    // The spot lies on its beam.
    const Vec3 off = (s.point_in_world - beam.point) -
                     (s.point_in_world - beam.point).dot(beam.direction) * beam.direction;
    EXPECT_LT(off.norm(), 1e-9);
  }
  // Disk A (centre z = +100 in body) at beam +7.5 deg: hit on wall 2 at x = 3000 + 3900 tan 7.5.
  for (const PredictedSpot& s : spots) {
    if (s.label == SpotLabel{0, 3, +1}) {
      EXPECT_NEAR(s.point_in_world.x(), 3000 + 3900 * std::tan(deg_to_rad(7.5)), 1e-9);
      EXPECT_NEAR(s.point_in_world.y(), 2000, 1e-9);
    }
  }
}

TEST(ForwardModel, SpotsOffTheWallOrFromBehindAreAbsent) {
  Rig rig = make_rig();
  rig.walls[1].x_max_mm = 3000;  // the right half of wall 2 is missing
  const auto spots = predict_spots(rig, world_from_body(rig, Rigid3::identity()));
  for (const PredictedSpot& s : spots) {
    if (s.wall == 1) {
      EXPECT_LE(s.point_in_wall.x(), 3000);
    }
  }
  EXPECT_LT(spots.size(), 16u);
  // A vehicle behind wall 2 (outside the room) leaves nothing on it.
  Rigid3 outside = world_from_body(rig, Rigid3::identity());
  outside.translation.z() = 9000;
  for (const PredictedSpot& s : predict_spots(rig, outside)) EXPECT_NE(s.wall, 1);
}

TEST(ForwardModel, BeamParallelToTheWallsLeavesNoSpot) {
  Rig rig = make_rig();
  // A beam along body x is along world x at the zero pose: parallel to both walls.
  rig.target.disks[0].beam_directions_in_body = {Vec3(0, 0, 1), Vec3(1, 0, 0)};
  const auto spots = predict_spots(rig, world_from_body(rig, Rigid3::identity()));
  int disk_a_beam1 = 0;
  for (const PredictedSpot& s : spots)
    if (s.label.disk == 0 && s.label.beam == 1) ++disk_a_beam1;
  EXPECT_EQ(disk_a_beam1, 0);
}

TEST(ForwardModel, PixelsBackProjectToTheirSpots) {
  const Rig rig = make_rig();
  const Rigid3 w = world_from_body(
      rig, Rigid3{rotation_from_euler({deg_to_rad(8), deg_to_rad(-15), deg_to_rad(4), false}),
                  Vec3(20, -30, 40)});
  const auto pixels = predict_pixels(rig, w);
  EXPECT_EQ(pixels.size(), 16u);
  for (const PredictedPixel& p : pixels) {
    const auto back = pixel_to_world(rig, p.camera, p.pixel);
    ASSERT_TRUE(back);
    EXPECT_LT((*back - p.spot.point_in_world).norm(), 1e-8);
  }
}

TEST(Frames, GroundConversionIsEquation34) {
  Rig rig = make_rig();
  rig.world_from_ground.rotation = rot_z(0.1) * rot_x(-0.05);
  const Rigid3 g{rot_y(0.3), Vec3(1, 2, 3)};
  const Rigid3 w = world_from_body(rig, g);
  // R_mg = R_gw^-1 R_mw ..., T = R_gw (T_w - T_gw): the inverse of the zero pose applied.
  const Rigid3 back = ground_from_body(rig, w);
  EXPECT_TRUE(back.rotation.isApprox(g.rotation, 1e-14));
  EXPECT_TRUE(back.translation.isApprox(g.translation, 1e-12));
  EXPECT_TRUE(ground_from_body(rig, rig.world_from_ground).rotation.isIdentity(1e-15));
  EXPECT_EQ(rig.spots_expected(), 16);
}

TEST(FeatureSetting, ParsesTheSyntaxOfArvToolControl) {
  FeatureSetting f;
  ASSERT_EQ(parse_feature_setting("GevSCBWR=10", &f), "");
  EXPECT_EQ(f.name, "GevSCBWR");
  ASSERT_TRUE(f.value.has_value());
  EXPECT_EQ(*f.value, "10");
  // The value is everything after the first '=', as the camera's feature will read it.
  ASSERT_EQ(parse_feature_setting("DeviceUserID=left=wall", &f), "");
  EXPECT_EQ(f.name, "DeviceUserID");
  EXPECT_EQ(*f.value, "left=wall");
  ASSERT_EQ(parse_feature_setting("_Vendor2Reset", &f), "");
  EXPECT_EQ(f.name, "_Vendor2Reset");
  EXPECT_FALSE(f.value.has_value());  // a command
}

TEST(FeatureSetting, RefusesBadNamesEmptyValuesAndWhatPlaneposeSetsItself) {
  struct Case {
    const char* text;
    const char* expected;
  };
  for (const Case& k : std::vector<Case>{
           {"", "a GenICam feature name"},
           {"=5", "a GenICam feature name"},
           {"2Gain=5", "a GenICam feature name"},
           {"Gev SCBWR=10", "a GenICam feature name"},
           {"R[0x100]=5", "a GenICam feature name"},
           {"GevSCBWR=", "expected a value after 'GevSCBWR='"},
           {"ExposureTime=3000", "from exposure_us"},
           {"TriggerSource=Line1", "from trigger"},
           {"Width=640", "from resolution"},
           {"GevTimestampControlLatch", "from time_source"},
           {"TriggerDelay=10", "would not include the delay"},
       }) {
    FeatureSetting f;
    f.name = "unchanged";
    const std::string why = parse_feature_setting(k.text, &f);
    EXPECT_NE(why.find(k.expected), std::string::npos) << k.text << ": " << why;
    EXPECT_EQ(f.name, "unchanged") << k.text;  // *out only on success
  }
}

}  // namespace
}  // namespace planepose
