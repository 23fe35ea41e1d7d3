// planepose design's computation (design_study): its bound is the one montecarlo reports and
// ML reaches on the same setup, and its spot losses agree with the rig's forward model.
#include <gtest/gtest.h>

#include "planepose/config.hpp"
#include "planepose/study.hpp"

namespace planepose {
namespace {

std::vector<Rigid3> trajectory_poses(const Trajectory& t, double rate_hz, double duration_s) {
  std::vector<Rigid3> out;
  for (int64_t i = 0; i < std::llround(rate_hz * duration_s); ++i)
    out.push_back(t.ground_from_body(static_cast<double>(i) / rate_hz));
  return out;
}

TEST(Design, BoundMatchesMonteCarloOnTheSameSetup) {
  const Config c = load_config(std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-sim.yaml");
  MonteCarloOptions o;
  o.trials = 5;
  o.seed = 3;
  o.noise_3d_mm = 0.0;
  o.noise_px = 0.5;
  o.predict = false;
  const MonteCarloResult mc = run_montecarlo(c.rig, c.solver, o);
  const DesignResult d =
      design_study(c.rig, trajectory_poses(o.trajectory, o.rate_hz, o.duration_s), {0.0, 0.5});
  EXPECT_EQ(d.poses, mc.instants);
  EXPECT_EQ(d.crlb.failures, 0);
  EXPECT_EQ(d.all_spots_poses, d.poses);  // paper-sim's walls hold every spot
  const MethodResult* ml = nullptr;
  for (const MethodResult& m : mc.methods)
    if (m.name == "ML") ml = &m;
  ASSERT_NE(ml, nullptr);
  for (int k = 0; k < kNumErrorKeys; ++k) {
    EXPECT_NEAR(d.crlb.rms[k], mc.crlb_rms[k], 1e-9 * mc.crlb_rms[k]) << kErrorKeyNames[k];
    EXPECT_NEAR(ml->errors.rms[k] / d.crlb.rms[k], 1.0, 0.15) << kErrorKeyNames[k];
    EXPECT_GE(d.crlb.worst[k], d.crlb.rms[k]) << kErrorKeyNames[k];
  }
}

TEST(Design, SpotLossesAgreeWithTheForwardModel) {
  // A wide envelope on the default rig: spots leave the walls; each beam end's lost count
  // must be the poses where predict_pixels does not give it.
  const Config c = load_config(std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-rig.yaml");
  std::vector<Rigid3> poses;
  for (double a : {-30.0, 0.0, 30.0})
    for (double b : {-40.0, 0.0, 40.0})
      for (double x : {-800.0, 0.0, 800.0})
        poses.push_back(
            {rotation_from_euler({deg_to_rad(a), deg_to_rad(b), 0.0, false}), Vec3(x, 0, 0)});
  const DesignResult d = design_study(c.rig, poses, {0.0, 0.05});
  ASSERT_EQ(d.spots.size(), static_cast<size_t>(c.rig.spots_expected()));
  int64_t any_lost = 0, all_seen = 0;
  for (const SpotCoverage& s : d.spots) {
    int64_t missing = 0;
    for (const Rigid3& g : poses) {
      bool seen = false;
      for (const PredictedPixel& p : predict_pixels(c.rig, world_from_body(c.rig, g)))
        seen = seen || p.spot.label == s.label;
      missing += !seen;
    }
    EXPECT_EQ(s.lost, missing) << s.label.disk << " " << s.label.beam << " " << s.label.end;
    int64_t where = 0;
    for (const SpotCoverage::Where& w : s.where) {
      where += w.poses;
      if (w.loss <= SpotLoss::kYMax) {
        EXPECT_GT(w.beyond_mm, 0.0);
      }
    }
    EXPECT_EQ(where, s.lost);
    any_lost += s.lost > 0;
  }
  for (const Rigid3& g : poses)
    all_seen += static_cast<int>(predict_pixels(c.rig, world_from_body(c.rig, g)).size()) ==
                c.rig.spots_expected();
  EXPECT_GT(any_lost, 0);
  EXPECT_EQ(d.all_spots_poses, all_seen);
}

}  // namespace
}  // namespace planepose
