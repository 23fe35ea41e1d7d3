// The paper's simulation study on config/paper-sim.yaml: the acceptance figures of issue 2.
#include <gtest/gtest.h>

#include <algorithm>

#include "planepose/config.hpp"
#include "planepose/study.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

// One test, one study: ctest runs each test in its own process, so splitting the checks would
// repeat the 20 x 1000-pose study for each of them.
TEST(PaperSimulation, Table2StudyMeetsTheAcceptanceFigures) {
  const Config config = load_config(std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-sim.yaml");
  MonteCarloOptions opt;  // 20 trials, paper-5.1 motion at 100 Hz for 10 s, 2 mm 3D noise
  const MonteCarloResult result = run_montecarlo(config.rig, config.solver, opt);

  // Every pose is solved.
  for (const MethodResult& m : result.methods) {
    EXPECT_EQ(m.errors.failures, 0) << m.name;
    EXPECT_EQ(m.errors.samples, 20 * 1000) << m.name;
  }

  // PM attitude within the paper's Table 2 PM figures.
  const MethodResult& pm = result.method("PM");
  EXPECT_LE(pm.errors.max[kAlphaDeg], 0.112);
  EXPECT_LE(pm.errors.max[kBetaDeg], 0.133);
  EXPECT_LE(pm.errors.max[kGammaDeg], 0.072);

  // TM's largest attitude error at least 1.5 x PM's largest.
  const auto largest = [](const MethodResult& m) {
    return std::max({m.errors.max[kAlphaDeg], m.errors.max[kBetaDeg], m.errors.max[kGammaDeg]});
  };
  EXPECT_GE(largest(result.method("TM")), 1.5 * largest(pm));

  // First-order prediction within 20% of the trials: every key of PM-LS and TM, PM's attitude.
  const MethodResult& ls = result.method("PM-LS");
  ASSERT_TRUE(ls.has_prediction);
  for (int k = 0; k < kNumErrorKeys; ++k)
    EXPECT_NEAR(ls.errors.rms[k] / ls.predicted_rms[k], 1.0, 0.2) << "PM-LS " << kErrorKeyNames[k];
  for (int k : {kAlphaDeg, kBetaDeg, kGammaDeg})
    EXPECT_NEAR(pm.errors.rms[k] / pm.predicted_rms[k], 1.0, 0.2) << "PM " << kErrorKeyNames[k];
  const MethodResult& tm = result.method("TM");
  for (int k = 0; k < kNumErrorKeys; ++k)
    EXPECT_NEAR(tm.errors.rms[k] / tm.predicted_rms[k], 1.0, 0.2) << "TM " << kErrorKeyNames[k];

  // The least-squares centre beats the paper's 1/d weights in position (about 1.5x here).
  for (int k : {kXmm, kYmm, kZmm}) EXPECT_GT(pm.errors.rms[k], 1.2 * ls.errors.rms[k]);

  // Unbiased: means far below the spread.
  for (const MethodResult& m : result.methods)
    for (int k = 0; k < kNumErrorKeys; ++k)
      EXPECT_LT(std::abs(m.errors.mean[k]), 0.1 * m.errors.std[k] + 1e-9)
          << m.name << " " << kErrorKeyNames[k];
}

TEST(MonteCarlo, DeterministicForASeed) {
  const Rig rig = testing::make_rig();
  MonteCarloOptions opt;
  opt.trials = 2;
  opt.duration_s = 0.5;
  opt.predict = false;
  const auto a = run_montecarlo(rig, SolverOptions{}, opt);
  const auto b = run_montecarlo(rig, SolverOptions{}, opt);
  ASSERT_EQ(a.methods.size(), b.methods.size());
  for (size_t i = 0; i < a.methods.size(); ++i)
    EXPECT_EQ(a.methods[i].errors.rms, b.methods[i].errors.rms);
  opt.seed = 2;
  const auto c = run_montecarlo(rig, SolverOptions{}, opt);
  EXPECT_NE(a.methods[0].errors.rms, c.methods[0].errors.rms);
}

TEST(MonteCarlo, NoiseFreeStudyHasZeroError) {
  const Rig rig = testing::make_rig();
  MonteCarloOptions opt;
  opt.trials = 1;
  opt.duration_s = 1.0;
  opt.noise_3d_mm = 0;
  const auto r = run_montecarlo(rig, SolverOptions{}, opt);
  for (const MethodResult& m : r.methods)
    for (int k = 0; k < kNumErrorKeys; ++k) EXPECT_LT(m.errors.max[k], 1e-6) << m.name;
}

TEST(MonteCarlo, ImageNoiseAndCalibrationErrorsPropagate) {
  // Pixel noise, extrinsic and straightness errors each enlarge the errors, and the
  // first-order prediction follows the trials for the smooth PM-LS.
  const Rig rig = testing::make_rig();
  for (int which = 0; which < 3; ++which) {
    MonteCarloOptions opt;
    opt.trials = 30;
    opt.duration_s = 0.5;
    opt.noise_3d_mm = 0;
    if (which == 0) opt.noise_px = 0.2;
    if (which == 1) opt.extrinsic_deg = 0.01;
    if (which == 2) opt.straightness_deg = 0.005;
    const auto r = run_montecarlo(rig, SolverOptions{}, opt);
    const MethodResult& ls = r.method("PM-LS");
    EXPECT_EQ(ls.errors.failures, 0);
    for (int k = 0; k < kNumErrorKeys; ++k) {
      EXPECT_GT(ls.errors.rms[k], 0.0) << which << " " << kErrorKeyNames[k];
      // Per-trial errors (extrinsic, straightness) give few independent draws: loose bound.
      EXPECT_NEAR(ls.errors.rms[k] / ls.predicted_rms[k], 1.0, which == 0 ? 0.2 : 0.5)
          << which << " " << kErrorKeyNames[k];
    }
  }
}

}  // namespace
}  // namespace planepose
