// The pipeline's stages one at a time, on the test's own thread (src/pipeline/stages.hpp): a
// stage given its rings runs until its stop flag is set and its input is empty, so each of its
// branches is driven without threads: the detect stage's windows, full frames, frames of an
// instant already solved and a replay's late drops; the solve stage's pairing into poses and
// the next instant's windows; the output stage's delivery, counts and final health.
#include <gtest/gtest.h>

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "planepose/config.hpp"
#include "planepose/render.hpp"
#include "stages.hpp"

namespace planepose {
namespace {

using stages::CameraChannel;
using stages::DetectedFrame;
using stages::DetectStage;
using stages::OutputStage;
using stages::RunState;
using stages::SolveStage;

constexpr int64_t kPeriod = 10'000'000;
constexpr int64_t kT0 = 2'000'000'000;

// The paper rig with the vehicle at rest, its frames rendered into buffers the test keeps.
struct StageRig {
  Config cfg = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  PipelineOptions opt = options();
  Renderer renderer{cfg.rig, cfg.simulation.render_options(), 1};
  std::deque<std::vector<uint8_t>> buffers;

  PipelineOptions options() const {
    PipelineOptions o;
    o.frame_period_ns = kPeriod;
    o.tolerance_us = cfg.pipeline.tolerance_us;
    return o;
  }
  Rigid3 world_from_body() const { return cfg.rig.world_from_ground; }
  FrameHandle frame(int c, int64_t trigger_ns) {
    const Camera& cam = cfg.rig.cameras[static_cast<size_t>(c)];
    ImageView v;
    v.width = cam.model.width;
    v.height = cam.model.height;
    v.format = cam.pixel_format;
    v.stride = static_cast<std::ptrdiff_t>(v.width) * bytes_per_pixel(v.format);
    buffers.emplace_back(static_cast<size_t>(v.stride) * static_cast<size_t>(v.height));
    v.data = buffers.back().data();
    const Rigid3 pose = world_from_body();
    EXPECT_EQ(renderer.render(
                  c, trigger_ns, [&](int64_t) { return pose; }, v),
              RenderStatus::kOk);
    FrameInfo info;
    info.camera = c;
    info.timestamp_ns = trigger_ns;
    info.exposure_ns = static_cast<int64_t>(cam.exposure_us * 1000);
    info.host_complete_ns = trigger_ns + 5'000'000;
    return FrameHandle(v, info, nullptr, nullptr, nullptr);
  }
  // The spots the rig's geometry puts in camera c's image at rest.
  std::vector<PredictedPixel> expected(int c) const {
    std::vector<PredictedPixel> out;
    for (const PredictedPixel& p : predict_pixels(cfg.rig, world_from_body()))
      if (p.camera == c) out.push_back(p);
    return out;
  }
};

void push(CameraChannel& ch, FrameHandle&& f) {
  FrameHandle* slot = ch.frames.claim();
  ASSERT_NE(slot, nullptr);
  *slot = std::move(f);
  ch.frames.publish();
}

// Windows around the true spots of camera c, for `instant_ns`, as the solve stage publishes.
void predict(CameraChannel& ch, const std::vector<PredictedPixel>& spots, int64_t solved_ns,
             int64_t instant_ns, const Vec2& offset = Vec2::Zero()) {
  stages::Prediction& p = ch.prediction.back();
  p.solved_ns = solved_ns;
  p.instant_ns = instant_ns;
  p.count = 0;
  for (const PredictedPixel& s : spots) p.windows[p.count++] = {s.pixel + offset, 0};
  ch.prediction.publish();
}

// Runs the detect stage over what is queued, as its thread would until stop.
void drain(DetectStage& stage, RunState& run, const Pairer& pairer) {
  run.stop_detection.store(true);
  stage.run(run, pairer);
}

class DetectStageTest : public ::testing::Test {
 protected:
  StageRig rig;
  CameraChannel ch{8};
  RunState run;
  Pairer pairer{{2, 500'000, 25'000'000, true}};
  DetectStage stage{ch, rig.cfg.detector, /*tracking=*/true, rig.cfg.association.gate_px};
};

TEST_F(DetectStageTest, AFrameWithoutPredictionIsDetectedInFull) {
  push(ch, rig.frame(0, kT0));
  drain(stage, run, pairer);
  const DetectedFrame* d = ch.detected.front();
  ASSERT_NE(d, nullptr);
  EXPECT_TRUE(d->full_frame);
  EXPECT_EQ(d->info.timestamp_ns, kT0);
  EXPECT_EQ(d->detections.spots.size(), rig.expected(0).size());
  EXPECT_EQ(ch.full_frames.load(), 1);
  EXPECT_EQ(ch.tracked_frames.load(), 0);
  EXPECT_EQ(ch.detecting_ns.load(), stages::kIdle);
}

TEST_F(DetectStageTest, WindowsOfTheFramesInstantThatHoldTrackIt) {
  predict(ch, rig.expected(0), kT0 - kPeriod, kT0);
  push(ch, rig.frame(0, kT0));
  drain(stage, run, pairer);
  const DetectedFrame* d = ch.detected.front();
  ASSERT_NE(d, nullptr);
  EXPECT_FALSE(d->full_frame);
  EXPECT_EQ(d->detections.spots.size(), rig.expected(0).size());
  for (const Spot& s : d->detections.spots) EXPECT_GE(s.window, 0);
  EXPECT_EQ(ch.tracked_frames.load(), 1);
}

TEST_F(DetectStageTest, WindowsOffTheSpotsOrForAnotherInstantGiveTheFullFrame) {
  // Windows 40 px off: no spot near a window's centre, the full frame decides.
  predict(ch, rig.expected(0), kT0 - kPeriod, kT0, Vec2(40, 40));
  push(ch, rig.frame(0, kT0));
  drain(stage, run, pairer);
  ASSERT_NE(ch.detected.front(), nullptr);
  EXPECT_TRUE(ch.detected.front()->full_frame);
  ch.detected.release();
  // Right windows, but for the instant after this frame's.
  predict(ch, rig.expected(0), kT0, kT0 + 2 * kPeriod);
  push(ch, rig.frame(0, kT0 + kPeriod));
  drain(stage, run, pairer);
  ASSERT_NE(ch.detected.front(), nullptr);
  EXPECT_TRUE(ch.detected.front()->full_frame);
  EXPECT_EQ(ch.full_frames.load(), 2);
  EXPECT_EQ(ch.detected.front()->detections.spots.size(), rig.expected(0).size());
}

TEST_F(DetectStageTest, AFrameOfAnInstantSolvedWithoutItIsPassedOnUndetected) {
  predict(ch, rig.expected(0), kT0, kT0 + kPeriod);  // kT0 has been solved already
  push(ch, rig.frame(0, kT0));
  drain(stage, run, pairer);
  const DetectedFrame* d = ch.detected.front();
  ASSERT_NE(d, nullptr);  // the solve stage drops it as late and counts it
  EXPECT_TRUE(d->detections.spots.empty());
  EXPECT_FALSE(d->full_frame);
  EXPECT_EQ(ch.full_frames.load() + ch.tracked_frames.load(), 0);
}

TEST_F(DetectStageTest, AReplayDropsTheFramesTheLiveRunHadLeftOutAndKeepsTheRest) {
  run.realtime = false;
  FrameHandle left_out = rig.frame(0, kT0);
  FrameInfo info = left_out.info();
  info.replay_instant_cameras = 0;  // the live run solved kT0 without this frame
  push(ch, FrameHandle(left_out.image(), info, nullptr, nullptr, nullptr));
  FrameHandle kept = rig.frame(0, kT0 + kPeriod);
  info = kept.info();
  info.replay_instant_cameras = 3;
  push(ch, FrameHandle(kept.image(), info, nullptr, nullptr, nullptr));
  drain(stage, run, pairer);
  EXPECT_EQ(ch.late_drops.load(), 1);
  ASSERT_EQ(ch.detected.size(), 1u);
  EXPECT_EQ(ch.detected.front()->info.timestamp_ns, kT0 + kPeriod);
  EXPECT_TRUE(ch.detected.front()->full_frame);  // no recorded windows
}

TEST_F(DetectStageTest, ALiveFrameFindingTheSolveRingFullIsDroppedAndCounted) {
  CameraChannel small{2};
  DetectStage s{small, rig.cfg.detector, true, rig.cfg.association.gate_px};
  for (int k = 0; k < 2; ++k) push(small, rig.frame(0, kT0 + k * kPeriod));
  drain(s, run, pairer);
  ASSERT_EQ(small.detected.size(), 2u);
  push(small, rig.frame(0, kT0 + 2 * kPeriod));
  s.run(run, pairer);
  EXPECT_EQ(small.detect_drops.load(), 1);
  EXPECT_EQ(small.detected.size(), 2u);
  EXPECT_EQ(small.frames.size(), 0u);
}

class CollectSink final : public PoseSink {
 public:
  void on_pose(const PoseOutput& p) override { poses.push_back(p); }
  void on_health(const HealthSnapshot& h) override { health.push_back(h); }
  std::vector<PoseOutput> poses;
  std::vector<HealthSnapshot> health;
};

// The rest of a health report, as the pipeline would add it.
class NoParts final : public OutputStage::HealthParts {
 public:
  void fill_health(HealthSnapshot* h) override {
    ++calls;
    h->state = HealthState::kOk;
    h->message.clear();
  }
  int calls = 0;
};

TEST(SolveStage, PairsBothCamerasIntoAVerifiedPoseAndPredictsTheNextInstant) {
  StageRig rig;
  CameraChannel ch0{8}, ch1{8};
  SpscRing<PoseOutput> poses{8};
  RunState run;
  SolveStage solve(rig.cfg.rig, rig.cfg.solver, rig.cfg.association, rig.opt, {&ch0, &ch1}, poses);
  solve.reset(true);
  // Both streaming since kT0; their frames long complete (kT0 is in 1970), so no partner is
  // waited for beyond what the rings hold.
  for (CameraChannel* ch : {&ch0, &ch1}) ch->first_timestamp_ns = kT0;
  DetectStage d0{ch0, rig.cfg.detector, true, rig.cfg.association.gate_px};
  DetectStage d1{ch1, rig.cfg.detector, true, rig.cfg.association.gate_px};
  for (int k = 0; k < 3; ++k) {
    push(ch0, rig.frame(0, kT0 + k * kPeriod));
    if (k != 1) push(ch1, rig.frame(1, kT0 + k * kPeriod));  // camera 1 misses instant 1
  }
  drain(d0, run, solve.pairer());
  d1.run(run, solve.pairer());
  run.stop_solve = true;
  solve.run(run);
  ASSERT_EQ(poses.size(), 3u);
  const double tol_mm = 1.0;
  for (int k = 0; k < 3; ++k) {
    const PoseOutput& p = *poses.front();
    EXPECT_EQ(p.seq, k);
    EXPECT_EQ(p.cameras[1].present, k != 1);
    if (k == 1) {
      EXPECT_EQ(p.reason, PoseReason::kCameraMissing);
    } else {
      EXPECT_EQ(p.status, PoseStatus::kOk) << to_string(p.reason);
      EXPECT_LT(p.ground_from_body.translation.norm(), tol_mm);
    }
    poses.release();
  }
  // The windows of the instant after the last, for both cameras' detect stages.
  ch0.prediction.update();
  EXPECT_EQ(ch0.prediction.front().solved_ns, kT0 + 2 * kPeriod);
  EXPECT_EQ(ch0.prediction.front().instant_ns, kT0 + 3 * kPeriod);
  EXPECT_EQ(ch0.prediction.front().count, static_cast<int>(rig.expected(0).size()));
  EXPECT_EQ(run.instants_without_frames.load(), 0);
}

TEST(OutputStage, DeliversThePosesInOrderCountsThemAndEndsWithTheFinalReport) {
  StageRig rig;
  SpscRing<PoseOutput> poses{4};
  CollectSink sink;
  RunState run;
  OutputStage out(rig.opt, &sink, poses);
  out.reset();
  const PoseStatus statuses[] = {PoseStatus::kOk, PoseStatus::kDegraded, PoseStatus::kInvalid};
  for (int k = 0; k < 3; ++k) {
    PoseOutput* p = poses.claim();
    ASSERT_NE(p, nullptr);
    p->seq = k;
    p->status = statuses[k];
    p->host_received_ns = realtime_ns();
    poses.publish();
  }
  NoParts parts;
  run.stop_output = true;
  out.run(run, parts);
  ASSERT_EQ(sink.poses.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(sink.poses[static_cast<size_t>(k)].seq, k);
  ASSERT_FALSE(sink.health.empty());
  const HealthSnapshot& h = sink.health.back();
  EXPECT_TRUE(h.final);
  EXPECT_EQ(h.poses, 3);
  EXPECT_EQ(h.ok, 1);
  EXPECT_EQ(h.degraded, 1);
  EXPECT_EQ(h.invalid, 1);
  EXPECT_EQ(h.state, HealthState::kDegraded);
  EXPECT_NE(h.message.find("2 poses not OK since the last report"), std::string::npos) << h.message;
  EXPECT_NE(h.message.find("final report: stopping"), std::string::npos) << h.message;
  EXPECT_EQ(parts.calls, static_cast<int>(sink.health.size()));
  EXPECT_EQ(out.last_health().poses, 3);
  EXPECT_EQ(poses.size(), 0u);
}

}  // namespace
}  // namespace planepose
