// Issue 7's end-to-end numbers: the pipeline with the ML solver (config/paper-rig.yaml,
// method ml) on rendered frames of the paper-5.2 motion (10 s at 100 Hz): ML's RMS within 25%
// of the Cramer-Rao bound per axis (the bound from the detector's own centroid covariances of
// each frame's spots, at the true pose), attitude max <= 0.03 deg, position max <= 1 mm (x, y)
// and <= 2.5 mm (z), and the published covariance honest (NEES).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "planepose/client.hpp"
#include "planepose/config.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/simcam.hpp"
#include "planepose/study.hpp"

namespace planepose {
namespace {

struct MlRecord {
  int64_t t_ns = 0;
  PoseStatus status = PoseStatus::kInvalid;
  PoseReason reason = PoseReason::kNone;
  SolverMethod solver = SolverMethod::kPm;
  Rigid3 ground_from_body;
  Mat6 covariance = Mat6::Zero();
  RateEstimate rates;
  std::vector<Observation> observations;  // the labelled spots, with their covariances
};

class MlSink final : public PoseSink {
 public:
  void on_pose(const PoseOutput& p) override {
    MlRecord r;
    r.t_ns = p.t_ns;
    r.status = p.status;
    r.reason = p.reason;
    r.solver = p.solver;
    r.ground_from_body = p.ground_from_body;
    r.rates = p.rates;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) r.covariance(i, j) = p.covariance[static_cast<size_t>(6 * i + j)];
    for (size_t c = 0; c < p.cameras.size(); ++c)
      for (size_t k = 0; k < p.cameras[c].spots.size(); ++k)
        if (p.cameras[c].labels[k].disk >= 0)
          r.observations.push_back(image_observation(p.cameras[c].spots[k], p.cameras[c].labels[k],
                                                     static_cast<int>(c), -1));
    std::lock_guard<std::mutex> lock(mutex);
    poses.push_back(std::move(r));
  }
  void on_health(const HealthSnapshot&) override {}
  std::mutex mutex;
  std::vector<MlRecord> poses;
};

// The rendered spots run through the pipeline with the default rig; `configure` may change the
// solver options. Returns the sink's poses (one per instant) and the source for the truth.
std::vector<MlRecord> run_rendered(const Config& cfg, const SolverOptions& solver, int frames,
                                   std::unique_ptr<RenderSource>* source_out) {
  PipelineOptions o;
  o.frame_period_ns = 10'000'000;
  o.tolerance_us = cfg.pipeline.tolerance_us;
  RenderOptions render = cfg.simulation.render_options();
  render.noise_bank_log2 = 20;
  MlSink sink;
  auto source = std::make_unique<RenderSource>(
      cfg.rig, render, Trajectory(TrajectoryKind::kPaper52), frames, 10'000'000, 11);
  Pipeline pipeline(cfg.rig, cfg.detector, solver, cfg.association, o, &sink);
  pipeline.start(source.get());
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!pipeline.drained() && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  pipeline.stop();
  *source_out = std::move(source);
  return std::move(sink.poses);
}

// Spots that fail ML's chi-square test never go out as a silent OK: the pose is DEGRADED with
// reason kInconsistent, from PM, without a covariance. A consistency threshold of 1 - 1e-6
// makes practically every instant fail the test (the p-value of a consistent frame is uniform).
TEST(PipelineMl, SpotsThatFailTheChiSquareTestDegradeThePose) {
  const Config cfg = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  SolverOptions solver = cfg.solver;
  solver.ml_consistency_p = 1.0 - 1e-6;
  std::unique_ptr<RenderSource> source;
  const std::vector<MlRecord> poses = run_rendered(cfg, solver, 100, &source);
  ASSERT_EQ(poses.size(), 100u);
  int inconsistent = 0;
  for (const MlRecord& r : poses) {
    if (r.reason != PoseReason::kInconsistent) continue;
    ++inconsistent;
    EXPECT_EQ(r.status, PoseStatus::kDegraded);
    EXPECT_EQ(r.solver, SolverMethod::kPm);
    EXPECT_EQ(r.covariance, Mat6::Zero());
    // PM's pose still stands: within PM's accuracy of the truth.
    const Rigid3 truth =
        source->trajectory().ground_from_body((r.t_ns - source->origin_ns()) * 1e-9);
    const ErrorVector e = pose_error(r.ground_from_body, truth);
    for (int k : {kAlphaDeg, kBetaDeg, kGammaDeg}) EXPECT_LE(std::abs(e[k]), 0.05);
    for (int k : {kXmm, kYmm, kZmm}) EXPECT_LE(std::abs(e[k]), 5.0);
  }
  EXPECT_GE(inconsistent, 99);
}

// One run of the paper motion for the suite's tests (ctest runs PipelineMlPaper in one
// process): 1000 instants of config/paper-rig.yaml with its ML solver.
struct PaperRun {
  Config cfg;
  std::unique_ptr<RenderSource> source;
  std::vector<MlRecord> poses;
};

const PaperRun& paper_run() {
  static const PaperRun* run = [] {
    auto* r = new PaperRun;
    r->cfg = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
    r->poses = run_rendered(r->cfg, r->cfg.solver, 1000, &r->source);
    return r;
  }();
  return *run;
}

TEST(PipelineMlPaper, PosesReachTheBound) {
  const PaperRun& run = paper_run();
  const Config& cfg = run.cfg;
  ASSERT_EQ(cfg.solver.method, SolverMethod::kMl);
  const int frames = 1000;
  std::vector<MlRecord> poses = run.poses;
  const RenderSource& source = *run.source;
  ASSERT_EQ(static_cast<int>(poses.size()), frames);

  ErrorVector sumsq{}, maxabs{}, bound_var{};
  double nees = 0.0;
  int ml = 0;
  for (MlRecord& r : poses) {
    ASSERT_EQ(r.status, PoseStatus::kOk);
    ASSERT_EQ(r.solver, SolverMethod::kMl);
    ++ml;
    const Rigid3 truth = source.trajectory().ground_from_body((r.t_ns - source.origin_ns()) * 1e-9);
    const ErrorVector e = pose_error(r.ground_from_body, truth);
    const Vec6 e6 = pose_error_vector(r.ground_from_body, truth);
    nees += e6.dot(r.covariance.ldlt().solve(e6));
    for (Observation& ob : r.observations)
      ob.wall = cfg.rig.cameras[static_cast<size_t>(ob.camera)].wall;
    const PoseCrlb b = pose_crlb(cfg.rig, world_from_body(cfg.rig, truth), r.observations);
    ASSERT_TRUE(b.ok);
    const ErrorVector v = error_variances(covariance_in_ground(cfg.rig, b.covariance), truth);
    for (int k = 0; k < kNumErrorKeys; ++k) {
      sumsq[k] += e[k] * e[k];
      maxabs[k] = std::max(maxabs[k], std::abs(e[k]));
      bound_var[k] += v[k];
    }
  }
  std::printf("[pipeline-ml] %d ML poses, NEES mean %.3f\n", ml, nees / ml);
  EXPECT_NEAR(nees / ml, 6.0, 0.6);
  std::printf("[pipeline-ml] %-10s %10s %10s %10s\n", "key", "rms", "crlb", "max");
  for (int k = 0; k < kNumErrorKeys; ++k) {
    const double rms = std::sqrt(sumsq[k] / ml), crlb = std::sqrt(bound_var[k] / ml);
    std::printf("[pipeline-ml] %-10s %10.5f %10.5f %10.5f\n", kErrorKeyNames[k], rms, crlb,
                maxabs[k]);
    EXPECT_NEAR(rms / crlb, 1.0, 0.25) << kErrorKeyNames[k];
  }
  for (int k : {kAlphaDeg, kBetaDeg, kGammaDeg}) EXPECT_LE(maxabs[k], 0.03) << kErrorKeyNames[k];
  EXPECT_LE(maxabs[kXmm], 1.0);
  EXPECT_LE(maxabs[kYmm], 1.0);
  EXPECT_LE(maxabs[kZmm], 2.5);
}

// Issue 17's rates on the paper-5.2 motion, whose rates are known analytically: the output
// stage's filter over the ML poses, against Trajectory::rates at each instant. Angular-rate RMS
// <= 0.1 deg/s and |mean| <= 0.02 deg/s per body axis, the angular rates' covariance honest
// (mean NEES within 20 % of 3), from the first pose with rates on (the filter's start and its
// adaptation from the default densities are part of what is judged).
TEST(PipelineMlPaper, RatesAreAccurateAndHonest) {
  const PaperRun& run = paper_run();
  const std::vector<MlRecord>& poses = run.poses;
  const RenderSource* source = run.source.get();
  ASSERT_EQ(poses.size(), 1000u);
  Vec3 sum = Vec3::Zero(), sumsq = Vec3::Zero(), vsumsq = Vec3::Zero();
  double nees = 0.0, vnees = 0.0;
  int n = 0;
  for (const MlRecord& r : poses) {
    ASSERT_EQ(r.status, PoseStatus::kOk);
    // Rates from the third pose on (three fix a constant acceleration).
    ASSERT_EQ(r.rates.valid, &r - poses.data() >= 2);
    if (!r.rates.valid) continue;
    const BodyRates truth = source->trajectory().rates((r.t_ns - source->origin_ns()) * 1e-9);
    const Vec3 e = r.rates.angular_velocity_in_body - truth.angular_velocity_in_body;
    const Vec3 ev = r.rates.velocity_in_ground - truth.velocity_in_ground;
    sum += e;
    sumsq += e.cwiseProduct(e);
    vsumsq += ev.cwiseProduct(ev);
    nees += e.dot(r.rates.covariance.topLeftCorner<3, 3>().ldlt().solve(e));
    vnees += ev.dot(r.rates.covariance.bottomRightCorner<3, 3>().ldlt().solve(ev));
    ++n;
  }
  const Vec3 rms = (sumsq / n).cwiseSqrt() * (180.0 / kPi), mean = sum / n * (180.0 / kPi);
  const Vec3 vrms = (vsumsq / n).cwiseSqrt();
  std::printf(
      "[rates] %d poses: angular RMS %.4f %.4f %.4f deg/s, mean %+.4f %+.4f %+.4f deg/s, "
      "NEES %.3f; linear RMS %.3f %.3f %.3f mm/s, NEES %.3f\n",
      n, rms[0], rms[1], rms[2], mean[0], mean[1], mean[2], nees / n, vrms[0], vrms[1], vrms[2],
      vnees / n);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LE(rms[k], 0.1) << "axis " << k;
    EXPECT_LE(std::abs(mean[k]), 0.02) << "axis " << k;
  }
  EXPECT_NEAR(nees / n, 3.0, 0.6);
  // paper-5.2 does not translate: the linear rates' covariance keeps the white-jerk model's
  // allowance for a motion that never comes, so it can only be pessimistic here (its honesty on
  // a translating motion: tests/rates/test_rates.cpp). Never optimistic.
  EXPECT_LE(vnees / n, 3.6);
}

// A pose of the run as pose_t carries it (what a consumer's PoseBuffer gets).
pose_t message_of(const MlRecord& r, int64_t seq) {
  pose_t m{};
  m.utime = r.t_ns / 1000;
  m.seq = seq;
  m.status = static_cast<int8_t>(r.status);
  const Quat q = r.ground_from_body.quaternion();
  m.orientation[0] = q.w(), m.orientation[1] = q.x(), m.orientation[2] = q.y(),
  m.orientation[3] = q.z();
  for (int i = 0; i < 3; ++i) m.position_mm[i] = r.ground_from_body.translation[i];
  for (int i = 0; i < 36; ++i) m.covariance[i] = r.covariance(i / 6, i % 6);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 3; ++i) {
    m.angular_velocity[i] = r.rates.valid ? r.rates.angular_velocity_in_body[i] : nan;
    m.velocity_mm_s[i] = r.rates.valid ? r.rates.velocity_in_ground[i] : nan;
  }
  for (int i = 0; i < 36; ++i) m.rates_covariance[i] = r.rates.covariance(i / 6, i % 6);
  return m;
}

double p99(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(std::ceil(0.99 * static_cast<double>(v.size()))) - 1];
}

// Issue 17's client number: the attitude 10 ms past the newest pose, as a consumer's PoseBuffer
// extrapolates it with the pose's rates, against the truth at that instant. Its error's p99 is
// at most twice the poses' own; holding the newest pose instead (the baseline) is far worse.
// Errors are rotation angles (deg), over the poses with rates.
TEST(PipelineMlPaper, TenMillisecondsPastTheNewestPoseTheAttitudeHoldsItsAccuracy) {
  const PaperRun& run = paper_run();
  const RenderSource& source = *run.source;
  client::PoseBuffer buffer;
  std::vector<double> pose_err, extrapolated_err, held_err;
  int ok = 0;
  const auto truth_at = [&](int64_t utime) {
    return source.trajectory().ground_from_body((utime * 1000 - source.origin_ns()) * 1e-9);
  };
  const auto angle_deg = [](const Mat3& a, const Mat3& b) {
    return rad_to_deg(log_so3(a * b.transpose()).norm());
  };
  for (size_t k = 0; k < run.poses.size(); ++k) {
    const MlRecord& r = run.poses[k];
    const pose_t m = message_of(r, static_cast<int64_t>(k));
    ASSERT_TRUE(buffer.add(m));
    if (!r.rates.valid) continue;
    const int64_t t = m.utime + 10'000;
    const client::Answer a = buffer.at(t);
    ok += a.status == client::Answer::OK;
    const Quat q(a.orientation[0], a.orientation[1], a.orientation[2], a.orientation[3]);
    pose_err.push_back(angle_deg(r.ground_from_body.rotation, truth_at(m.utime).rotation));
    extrapolated_err.push_back(angle_deg(q.toRotationMatrix(), truth_at(t).rotation));
    held_err.push_back(angle_deg(r.ground_from_body.rotation, truth_at(t).rotation));
  }
  const double pose = p99(pose_err), extrapolated = p99(extrapolated_err), held = p99(held_err);
  std::printf(
      "[client] %zu poses, attitude error p99: poses %.5f deg, 10 ms extrapolated %.5f "
      "deg (%.2f x), the newest pose held %.5f deg (%.1f x)\n",
      pose_err.size(), pose, extrapolated, extrapolated / pose, held, held / pose);
  EXPECT_EQ(ok, static_cast<int>(pose_err.size()));  // every answer OK (all poses are)
  EXPECT_LE(extrapolated, 2.0 * pose);
  EXPECT_GT(held, 2.0 * pose);  // what the rates buy
}

}  // namespace
}  // namespace planepose
