// The pipeline end to end on rendered frames of the default rig (paper-5.2 motion): every
// instant gives one verified pose close to the truth; a camera's missing frames give poses
// flagged CAMERA_MISSING, never a pose paired across instants; a camera loss reports DEGRADED
// health at once; stop() drains and ends with a final health snapshot.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <mutex>
#include <thread>

#include "planepose/config.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/simcam.hpp"

namespace planepose {
namespace {

struct Record {
  int64_t seq, t_ns;
  PoseStatus status;
  PoseReason reason;
  Rigid3 ground_from_body;
  int spots_used;
  int present;
  int labelled;
  double latency_ms;
  FrameTime time;
  double time_sigma_ns;
};

class CollectSink final : public PoseSink {
 public:
  void on_pose(const PoseOutput& p) override {
    Record r{p.seq,
             p.t_ns,
             p.status,
             p.reason,
             p.ground_from_body,
             p.spots_used,
             0,
             0,
             (RenderSource::clock_ns() - p.host_received_ns) * 1e-6,
             p.time,
             p.time_sigma_ns};
    for (const CameraSpots& c : p.cameras) {
      r.present += c.present;
      for (const SpotLabel& l : c.labels) r.labelled += l.disk >= 0;
    }
    std::lock_guard<std::mutex> lock(mutex);
    poses.push_back(r);
  }
  void on_health(const HealthSnapshot& h) override {
    std::lock_guard<std::mutex> lock(mutex);
    health.push_back(h);
    health_at.push_back(RenderSource::clock_ns());
  }
  std::mutex mutex;
  std::vector<Record> poses;
  std::vector<HealthSnapshot> health;
  std::vector<int64_t> health_at;
};

struct RigSetup {
  Config cfg = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  PipelineOptions options() const {
    PipelineOptions o;
    o.frame_period_ns = 10'000'000;
    o.tolerance_us = cfg.pipeline.tolerance_us;
    o.health_period_s = 0.2;
    return o;
  }
  RenderOptions render() const {
    RenderOptions r = cfg.simulation.render_options();
    r.noise_bank_log2 = 20;
    return r;
  }
  // Runs `source` through a pipeline of this rig to its end: every frame in, every pose out.
  void run_to_end(FrameSource* source, PoseSink* sink) const {
    run_to_end(source, sink, options());
  }
  void run_to_end(FrameSource* source, PoseSink* sink, const PipelineOptions& o) const;
};

// A guard only (the wait ends as soon as everything is out): the sanitized builds render and
// detect many times slower than the release build.
constexpr double kDrainTimeoutS = 600;

void wait_drained(const Pipeline& p, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!p.drained() && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

void RigSetup::run_to_end(FrameSource* source, PoseSink* sink, const PipelineOptions& o) const {
  Pipeline pipeline(cfg.rig, cfg.detector, cfg.solver, cfg.association, o, sink);
  pipeline.start(source);
  wait_drained(pipeline, kDrainTimeoutS);
  pipeline.stop();
}

TEST(Pipeline, EveryInstantGivesAVerifiedPoseNearTheTruth) {
  RigSetup s;
  CollectSink sink;
  const int frames = 300;
  RenderSource source(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), frames,
                      10'000'000, 7);
  s.run_to_end(&source, &sink);
  ASSERT_EQ(static_cast<int>(sink.poses.size()), frames);
  double max_att = 0, max_x = 0, max_y = 0, max_z = 0;
  int ok = 0;
  for (size_t i = 0; i < sink.poses.size(); ++i) {
    const Record& r = sink.poses[i];
    EXPECT_EQ(r.seq, static_cast<int64_t>(i));
    EXPECT_EQ(r.present, 2) << "seq " << r.seq;
    if (r.status != PoseStatus::kOk) continue;
    ++ok;
    EXPECT_EQ(r.labelled, r.spots_used);
    const Rigid3 truth = source.trajectory().ground_from_body((r.t_ns - source.origin_ns()) * 1e-9);
    const Mat3 dR = truth.rotation.transpose() * r.ground_from_body.rotation;
    max_att = std::max(max_att, rad_to_deg(log_so3(dR).norm()));
    const Vec3 e = r.ground_from_body.translation - truth.translation;
    max_x = std::max(max_x, std::abs(e.x()));
    max_y = std::max(max_y, std::abs(e.y()));
    max_z = std::max(max_z, std::abs(e.z()));
  }
  std::printf(
      "[pipeline] %d instants, %d OK; max attitude error %.4f deg, x %.3f y %.3f z %.3f mm\n",
      frames, ok, max_att, max_x, max_y, max_z);
  EXPECT_EQ(ok, frames);
  EXPECT_LE(max_att, 0.05);
  EXPECT_LE(max_x, 1.5);
  EXPECT_LE(max_y, 1.5);
  EXPECT_LE(max_z, 4.0);
  ASSERT_FALSE(sink.health.empty());
  EXPECT_TRUE(sink.health.back().final);
  EXPECT_EQ(sink.health.back().poses, frames);
  EXPECT_EQ(sink.health.back().instants_without_frames, 0);
  for (const StageHealth& st : sink.health.back().stages) EXPECT_EQ(st.drops, 0) << st.name;
  for (const CameraHealth& c : sink.health.back().cameras) EXPECT_EQ(c.drops(), 0) << c.id;
}

TEST(Pipeline, MissingFramesAreFlaggedAndNeverPairedAcrossInstants) {
  RigSetup s;
  CollectSink sink;
  const int frames = 120;
  RenderSource source(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), frames,
                      10'000'000, 8);
  source.skip(1, 40, 50);  // camera 2 misses ten triggers
  source.skip(0, 80, 81);  // camera 1 one
  s.run_to_end(&source, &sink);
  ASSERT_EQ(static_cast<int>(sink.poses.size()), frames);
  int after_ok = 0;
  for (const Record& r : sink.poses) {
    const bool missing = (r.seq >= 40 && r.seq < 50) || r.seq == 80;
    EXPECT_EQ(r.present, missing ? 1 : 2) << r.seq;
    if (missing) {
      EXPECT_NE(r.status, PoseStatus::kOk) << r.seq;
      EXPECT_EQ(r.reason, PoseReason::kCameraMissing) << r.seq;
    } else if (r.seq >= 50 && r.seq < 80) {
      after_ok += r.status == PoseStatus::kOk;
    }
  }
  // Tracking resumes at once when the camera is back.
  EXPECT_GE(after_ok, 29);
}

// Instants that no camera delivered have no pose; health counts them, so that the poses, the
// output stage's drops and these account for every instant of the grid.
TEST(Pipeline, InstantsWithoutAnyFrameAreCountedInHealth) {
  RigSetup s;
  CollectSink sink;
  const int frames = 100;
  RenderSource source(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), frames,
                      10'000'000, 9);
  source.skip(0, 60, 64);  // both cameras miss four triggers
  source.skip(1, 60, 64);
  source.skip(1, 30, 35);  // and camera 2 five more on its own: those instants have poses
  s.run_to_end(&source, &sink);
  ASSERT_EQ(static_cast<int>(sink.poses.size()), frames - 4);
  for (const Record& r : sink.poses) EXPECT_TRUE(r.seq < 60 || r.seq >= 64) << r.seq;
  ASSERT_FALSE(sink.health.empty());
  const HealthSnapshot& last = sink.health.back();
  EXPECT_TRUE(last.final);
  EXPECT_EQ(last.instants_without_frames, 4);
  int64_t output_drops = 0;
  for (const StageHealth& st : last.stages)
    if (st.name == "output") output_drops = st.drops;
  EXPECT_EQ(last.poses + output_drops + last.instants_without_frames, frames);
}

// A pose is as well timed as its worst frame: an instant whose frames state a time less certain
// than pairing.max_time_uncertainty_us (a camera's clock mapping in doubt) gives a DEGRADED pose
// that says so, with that uncertainty; one within the limit stays OK and carries its own.
TEST(Pipeline, AnInstantTimedWorseThanTheLimitGivesADegradedPoseThatSaysWhy) {
  RigSetup s;
  CollectSink sink;
  const int frames = 60;
  RenderSource source(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), frames,
                      10'000'000, 10);
  ASSERT_EQ(s.options().max_time_uncertainty_us, 100.0);  // the default
  source.state_time_sigma(1, 20, 30, 250e3);              // camera 2: 250 us
  source.state_time_sigma(0, 40, 45, 80e3);               // camera 1: 80 us, within
  source.state_time_sigma(1, 42, 43, 30e3);               // both: the worse counts
  s.run_to_end(&source, &sink);
  ASSERT_EQ(static_cast<int>(sink.poses.size()), frames);
  int degraded = 0;
  for (const Record& r : sink.poses) {
    EXPECT_EQ(r.time, FrameTime::kSimulated) << r.seq;
    const bool doubt = r.seq >= 20 && r.seq < 30, stated = r.seq >= 40 && r.seq < 45;
    EXPECT_DOUBLE_EQ(r.time_sigma_ns, doubt ? 250e3 : stated ? 80e3 : 0.0) << r.seq;
    if (r.seq < 5) continue;  // the start may re-acquire
    if (doubt) {
      degraded += r.status == PoseStatus::kDegraded;
      EXPECT_EQ(r.reason, PoseReason::kClockInDoubt) << r.seq;
    } else {
      EXPECT_EQ(r.status, PoseStatus::kOk) << r.seq;
    }
  }
  EXPECT_EQ(degraded, 10);

  // The limit switched off: every pose OK, its uncertainty still stated.
  CollectSink unlimited;
  RenderSource again(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), 30, 10'000'000,
                     10);
  again.state_time_sigma(1, 10, 20, 250e3);
  PipelineOptions o = s.options();
  o.max_time_uncertainty_us = 0;
  s.run_to_end(&again, &unlimited, o);
  ASSERT_EQ(unlimited.poses.size(), 30u);
  for (const Record& r : unlimited.poses) {
    EXPECT_EQ(r.status, PoseStatus::kOk) << r.seq;
    EXPECT_DOUBLE_EQ(r.time_sigma_ns, r.seq >= 10 && r.seq < 20 ? 250e3 : 0.0) << r.seq;
  }
}

TEST(Pipeline, CameraLossReportsDegradedHealthAtOnce) {
  RigSetup s;
  CollectSink sink;
  RenderSource source(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), 100, 10'000'000,
                      9);
  source.set_realtime(true);
  PipelineOptions o = s.options();
  o.health_period_s = 5.0;  // only the event can make a snapshot in time
  Pipeline pipeline(s.cfg.rig, s.cfg.detector, s.cfg.solver, s.cfg.association, o, &sink);
  pipeline.start(&source);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  source.set_disconnected(1, true);
  const int64_t lost_at = RenderSource::clock_ns();
  source.sink()->on_camera_event(1, CameraEvent::kLost);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  pipeline.stop();
  int64_t degraded_at = -1;
  {
    std::lock_guard<std::mutex> lock(sink.mutex);
    for (size_t i = 0; i < sink.health.size(); ++i)
      if (sink.health[i].state == HealthState::kDegraded && sink.health_at[i] >= lost_at) {
        degraded_at = sink.health_at[i];
        break;
      }
  }
  ASSERT_GE(degraded_at, 0);
  std::printf("[pipeline] DEGRADED health %.2f ms after the loss event\n",
              (degraded_at - lost_at) * 1e-6);
  EXPECT_LT(degraded_at - lost_at, 50'000'000);
  EXPECT_TRUE(sink.health.back().final);
}

TEST(PipelineOptions, CheckNamesTheKey) {
  PipelineOptions o;
  EXPECT_EQ(o.check(), "");
  o.tolerance_us = 6000;
  EXPECT_NE(o.check().find("pairing.tolerance_us"), std::string::npos) << o.check();
}

}  // namespace
}  // namespace planepose
