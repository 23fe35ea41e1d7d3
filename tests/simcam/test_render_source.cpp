// RenderSource (simcam.hpp), the network-free frame source of the pipeline tests and of bench's
// live figures: pre-rendered frames are the frames it renders on the fly, instant k is stamped
// origin + k * period whenever the run starts, a real-time run never delivers an instant before
// its exposure has ended, and a second start() delivers the same frames again.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include "planepose/config.hpp"
#include "planepose/simcam.hpp"

namespace planepose {
namespace {

struct Delivered {
  FrameInfo info;
  uint64_t hash;
};

// Takes every frame; keeps its metadata and (`hash`) an FNV-1a hash of its pixels, which runs
// on the source's thread.
class HashSink final : public FrameSink {
 public:
  explicit HashSink(bool hash) : hash_(hash) {}
  bool on_frame(FrameHandle&& frame) override {
    if (!hash_) {
      frames.push_back({frame.info(), 0});
      return true;
    }
    const ImageView& v = frame.image();
    uint64_t h = 1469598103934665603ULL;
    for (int y = 0; y < v.height; ++y) {
      const uint8_t* row = v.data + y * v.stride;
      for (std::ptrdiff_t i = 0; i < v.width * bytes_per_pixel(v.format); ++i)
        h = (h ^ row[i]) * 1099511628211ULL;
    }
    frames.push_back({frame.info(), h});
    return true;
  }
  void on_camera_event(int, CameraEvent) override {}
  std::vector<Delivered> frames;  // the source's thread only, read after stop()

 private:
  bool hash_;
};

struct RigSetup {
  Config cfg = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  RenderOptions render() const {
    RenderOptions r = cfg.simulation.render_options();
    r.noise_bank_log2 = 20;
    return r;
  }
  static constexpr int64_t kPeriod = 10'000'000;
};

std::vector<Delivered> run(RenderSource& source, bool hash = true) {
  HashSink sink(hash);
  source.start(&sink);
  while (!source.finished()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  source.stop();
  return sink.frames;
}

TEST(RenderSource, PrerenderedFramesAreTheRenderedFramesOnTheGridOfEachStart) {
  RigSetup s;
  const int frames = 6;
  RenderSource live(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), frames,
                    RigSetup::kPeriod, 3);
  RenderSource kept(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), frames,
                    RigSetup::kPeriod, 3);
  kept.prerender();
  const std::vector<Delivered> a = run(live);
  const int64_t origin_a = live.origin_ns();
  const std::vector<Delivered> b = run(kept);
  const int64_t origin_b1 = kept.origin_ns();
  const std::vector<Delivered> c = run(kept);  // started over
  const int64_t origin_b2 = kept.origin_ns();
  const size_t n = static_cast<size_t>(frames) * s.cfg.rig.cameras.size();
  ASSERT_EQ(a.size(), n);
  ASSERT_EQ(b.size(), n);
  ASSERT_EQ(c.size(), n);
  EXPECT_GT(origin_b2, origin_b1);
  for (size_t i = 0; i < n; ++i) {
    const int k = static_cast<int>(i / s.cfg.rig.cameras.size());
    EXPECT_EQ(a[i].info.camera, static_cast<int>(i % s.cfg.rig.cameras.size()));
    EXPECT_EQ(a[i].info.frame_id, static_cast<uint64_t>(k));
    EXPECT_EQ(a[i].info.timestamp_ns - origin_a, k * RigSetup::kPeriod);
    EXPECT_EQ(b[i].info.timestamp_ns - origin_b1, k * RigSetup::kPeriod);
    EXPECT_EQ(c[i].info.timestamp_ns - origin_b2, k * RigSetup::kPeriod);
    EXPECT_EQ(b[i].info.camera, a[i].info.camera);
    EXPECT_EQ(b[i].hash, a[i].hash) << "frame " << i;
    EXPECT_EQ(c[i].hash, a[i].hash) << "frame " << i;
  }
  // Frames of one camera differ from instant to instant (the target moves, the noise changes).
  EXPECT_NE(a[0].hash, a[s.cfg.rig.cameras.size()].hash);
}

TEST(RenderSource, RealTimeNeverDeliversAnInstantBeforeItsExposureHasEnded) {
  RigSetup s;
  const int frames = 20;
  RenderSource source(s.cfg.rig, s.render(), Trajectory(TrajectoryKind::kPaper52), frames,
                      RigSetup::kPeriod, 4);
  source.set_realtime(true);
  source.prerender();
  EXPECT_TRUE(source.realtime());
  const std::vector<Delivered> d = run(source, false);
  ASSERT_EQ(d.size(), static_cast<size_t>(frames) * s.cfg.rig.cameras.size());
  for (const Delivered& f : d) {
    EXPECT_GT(f.info.exposure_ns, 0);
    EXPECT_EQ(f.info.timestamp_ns - source.origin_ns(),
              static_cast<int64_t>(f.info.frame_id) * RigSetup::kPeriod);
    EXPECT_GE(f.info.host_complete_ns, f.info.timestamp_ns + f.info.exposure_ns)
        << "frame " << f.info.frame_id;
  }
  std::vector<CameraHealth> health;
  source.health(&health);
  ASSERT_EQ(health.size(), s.cfg.rig.cameras.size());
  for (const CameraHealth& h : health) {
    EXPECT_TRUE(h.connected);
    EXPECT_EQ(h.frames, frames);
  }
  // Its thread sleeps between instants (and this sink does nothing): it used less CPU than the
  // run lasted.
  EXPECT_GT(source.thread_cpu_ns(), 0);
  EXPECT_LT(source.thread_cpu_ns(), d.back().info.host_complete_ns - d.front().info.timestamp_ns);
}

}  // namespace
}  // namespace planepose
