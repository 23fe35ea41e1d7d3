// The target's beam directions and disk centres from spots at 20 known attitudes (and stage
// positions), with one beam bent by 60 arcsec in the truth.
#include <gtest/gtest.h>

#include <random>

#include "calib_fixture.hpp"

namespace planepose {
namespace {

constexpr double kArcsec = 180.0 / kPi * 3600.0;

struct TargetTruth {
  std::vector<Vec3> centres;
  std::map<std::array<int, 3>, Vec3> ends;  // (disk, beam, end) -> unit direction, body
};

// Manufacturing errors: centres off by up to a millimetre, every end tilted by ~20 arcsec, and
// beam A2's + end bent 60 arcsec out of its fan plane.
TargetTruth make_truth(const Target& nominal, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> mm(0, 0.5), as(0, 20.0 / kArcsec);
  TargetTruth t;
  for (size_t k = 0; k < nominal.disks.size(); ++k) {
    const Disk& d = nominal.disks[k];
    t.centres.push_back(d.center_in_body + Vec3(mm(rng), mm(rng), mm(rng)));
    for (size_t b = 0; b < d.beam_directions_in_body.size(); ++b) {
      const Vec3 base = exp_so3(Vec3(as(rng), as(rng), as(rng))) * d.beam_directions_in_body[b];
      t.ends[{static_cast<int>(k), static_cast<int>(b), +1}] = base;
      t.ends[{static_cast<int>(k), static_cast<int>(b), -1}] = -base;
    }
  }
  const Disk& a = nominal.disks[0];
  const Vec3 d = t.ends[{0, 1, +1}];
  const Vec3 across = d.cross(a.normal_in_body).normalized();   // in the fan plane, normal to d
  t.ends[{0, 1, +1}] = exp_so3(across * (60.0 / kArcsec)) * d;  // tilts d towards the normal
  return t;
}

TEST(CalibTarget, BeamDirectionsFromTwentyAttitudesAndABentBeam) {
  const Config cfg = testing::paper_rig();
  const Rig& rig = cfg.rig;
  const TargetTruth truth = make_truth(rig.target, 17);
  std::mt19937_64 rng(23);
  std::normal_distribution<double> noise(0, 0.03);
  std::vector<Rigid3> poses;
  std::vector<TargetObservation> obs;
  for (int i = 0; i < 20; ++i) {
    const double ph = 2 * kPi * i / 20;
    // The attitude device's angles (paper 5.1 motion, sampled) and its stage's position: moving
    // across the room changes each beam's lever arm, which separates a disk centre's offset
    // from its beams' tilts (at one position they trade off: about 35 arcsec per mm here).
    Rigid3 g;
    g.rotation = rotation_from_euler({deg_to_rad(10 * std::sin(ph)), deg_to_rad(20 * std::cos(ph)),
                                      deg_to_rad(10 * std::cos(2 * ph))});
    g.translation = Vec3(300 * std::sin(3 * ph), 200 * std::cos(3 * ph), 1500 * std::sin(2 * ph));
    poses.push_back(rig.world_from_ground * g);
    for (const auto& [key, d] : truth.ends) {
      const Rigid3& wb = poses.back();
      const auto hit =
          first_wall_hit(rig, wb * truth.centres[static_cast<size_t>(key[0])], wb.rotation * d);
      if (!hit) continue;
      for (size_t c = 0; c < rig.cameras.size(); ++c) {
        if (rig.cameras[c].wall != hit->wall) continue;
        const auto px = project_wall_point(rig.cameras[c].model, hit->point_in_wall);
        if (!px || !in_image(rig.cameras[c].model, *px)) continue;
        obs.push_back({i, static_cast<int>(c), SpotLabel{key[0], key[1], key[2]},
                       *px + Vec2(noise(rng), noise(rng))});
      }
    }
  }
  ASSERT_GT(obs.size(), 250u);
  const TargetCalibration t = calibrate_target(rig, poses, obs, TargetCalibOptions{});
  EXPECT_TRUE(t.passed) << (t.problems.empty() ? "" : t.problems[0]);
  EXPECT_LT(t.rms_px, 0.04);
  ASSERT_EQ(t.beams.size(), 8u);
  for (const BeamCalib& b : t.beams) {
    const double ep =
        std::acos(std::min(1.0, b.plus_in_body.dot(truth.ends.at({b.disk, b.beam, +1}))));
    const double em =
        std::acos(std::min(1.0, b.minus_in_body.dot(truth.ends.at({b.disk, b.beam, -1}))));
    // The beam's line within 5 arcsec (the figure); each end on its own is coupled to
    // the disk centre and is checked against its reported sigma.
    const Vec3 line =
        (truth.ends.at({b.disk, b.beam, +1}) - truth.ends.at({b.disk, b.beam, -1})).normalized();
    const double el = std::acos(std::min(1.0, b.line_in_body.dot(line))) * kArcsec;
    EXPECT_LT(el, 5.0) << "disk " << b.disk << " beam " << b.beam;
    EXPECT_LT(el, 4 * b.line_sigma_arcsec);
    EXPECT_LT(ep * kArcsec, 4 * b.direction_sigma_arcsec.norm());
    std::printf(
        "beam %c%d: line error %.2f (sigma %.2f) arcsec, straightness %.1f +- %.1f arcsec, "
        "off plane %.1f +- %.1f arcsec, end errors %.2f / %.2f arcsec%s\n",
        'A' + b.disk, b.beam + 1, el, b.line_sigma_arcsec, b.straightness_arcsec,
        b.straightness_sigma_arcsec, b.off_plane_arcsec, b.off_plane_sigma_arcsec, ep * kArcsec,
        em * kArcsec, b.bent ? "  BENT" : "");
    // The bent beam is flagged and measured; the straight ones stay well below it (each is
    // flagged by chance with about 1 % probability, so the test asserts the margin, not the flag).
    if (b.disk == 0 && b.beam == 1) {
      EXPECT_TRUE(b.bent);
      EXPECT_NEAR(b.straightness_arcsec, 60.0, 3 * b.straightness_sigma_arcsec);
    } else {
      EXPECT_LT(b.straightness_arcsec, 30.0) << "disk " << b.disk << " beam " << b.beam;
    }
    EXPECT_GT(b.straightness_sigma_arcsec, 0.0);
  }
  ASSERT_EQ(t.disks.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    EXPECT_LT((t.disks[k].center_in_body - truth.centres[k]).norm(),
              4 * t.disks[k].center_sigma_mm.norm() + 1e-9);
  }
}

TEST(CalibTarget, TooFewAttitudesOrSpots) {
  const Config cfg = testing::paper_rig();
  std::vector<Rigid3> poses(3, cfg.rig.world_from_ground);
  EXPECT_THROW(calibrate_target(cfg.rig, poses, {}, TargetCalibOptions{}), CalibInputError);
  poses.assign(6, cfg.rig.world_from_ground);
  std::vector<TargetObservation> obs = {{0, 0, SpotLabel{0, 0, +1}, Vec2(600, 500)}};
  try {
    calibrate_target(cfg.rig, poses, obs, TargetCalibOptions{});
    FAIL();
  } catch (const CalibInputError& e) {
    EXPECT_NE(std::string(e.what()).find("beam end A1+ has 1 spots"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace planepose
