// A FrameSource for the pipeline tests: renders the rig's frames with the project's renderer on
// its own thread, from a pool of buffers per camera that the pipeline gives back by releasing
// its handles. It waits for a free buffer instead of dropping (a replay does the same), and can
// leave out chosen frames of a camera (a camera that missed triggers).
#pragma once

#include <atomic>
#include <cstring>
#include <ctime>
#include <memory>
#include <mutex>
#include <set>
#include <thread>
#include <utility>
#include <vector>

#include "planepose/pipeline.hpp"
#include "planepose/render.hpp"
#include "planepose/trajectory.hpp"

namespace planepose::testing {

inline int64_t now_realtime_ns() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

class RenderSource final : public FrameSource {
 public:
  RenderSource(const Rig& rig, const RenderOptions& render, Trajectory traj, int frames,
               int64_t period_ns, uint64_t seed, int buffers = 6)
      : rig_(rig),
        renderer_(rig, render, seed),
        traj_(std::move(traj)),
        frames_(frames),
        period_ns_(period_ns) {
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      auto pool = std::make_unique<Pool>();
      const Camera& cam = rig.cameras[c];
      for (int b = 0; b < buffers; ++b) {
        pool->buffers.emplace_back(static_cast<size_t>(cam.model.width) * cam.model.height *
                                   bytes_per_pixel(cam.pixel_format));
        pool->free.push_back(b);
      }
      pools_.push_back(std::move(pool));
    }
  }
  ~RenderSource() override { stop(); }

  // Frames k of camera c in [first, last) are not delivered.
  void skip(int camera, int first, int last) {
    for (int k = first; k < last; ++k) skipped_.insert({camera, k});
  }
  // Real-time pacing (one instant per period) instead of as fast as the pipeline takes them.
  void set_realtime(bool on) { realtime_ = on; }
  int64_t origin_ns() const { return origin_; }
  const Trajectory& trajectory() const { return traj_; }

  int camera_count() const override { return static_cast<int>(rig_.cameras.size()); }
  void start(FrameSink* sink) override {
    sink_ = sink;
    origin_ = (now_realtime_ns() / period_ns_ + 1) * period_ns_;
    thread_ = std::thread([this] { run(); });
  }
  void stop() override {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  void health(std::vector<CameraHealth>* out) const override {
    out->resize(rig_.cameras.size());
    for (size_t c = 0; c < rig_.cameras.size(); ++c) {
      (*out)[c].id = rig_.cameras[c].id;
      (*out)[c].connected = !disconnected_[c].load();
      (*out)[c].frames = delivered_[c].load();
    }
  }
  bool finished() const override { return finished_.load(); }
  bool realtime() const override { return realtime_; }
  void set_disconnected(int c, bool d) { disconnected_[c].store(d); }
  FrameSink* sink() const { return sink_; }

 private:
  struct Pool {
    std::vector<std::vector<uint8_t>> buffers;
    std::mutex mutex;
    std::vector<int> free;
  };
  struct Token {
    Pool* pool;
    int index;
  };

  static void give_back(void* ctx, void* token) {
    auto* pool = static_cast<Pool*>(ctx);
    std::lock_guard<std::mutex> lock(pool->mutex);
    pool->free.push_back(static_cast<int>(reinterpret_cast<intptr_t>(token)));
  }

  void run() {
    const int64_t exposure = static_cast<int64_t>(rig_.cameras[0].exposure_us * 1e3);
    const PoseFunction pose = [this](int64_t t) {
      return world_from_body(rig_, traj_.ground_from_body(static_cast<double>(t - origin_) * 1e-9));
    };
    for (int k = 0; k < frames_ && !stop_.load(); ++k) {
      const int64_t trigger = origin_ + k * period_ns_;
      if (realtime_)
        while (now_realtime_ns() < trigger + exposure && !stop_.load())
          std::this_thread::sleep_for(std::chrono::microseconds(200));
      for (int c = 0; c < camera_count(); ++c) {
        if (skipped_.count({c, k})) continue;
        Pool& pool = *pools_[c];
        int b = -1;
        while (b < 0 && !stop_.load()) {
          {
            std::lock_guard<std::mutex> lock(pool.mutex);
            if (!pool.free.empty()) {
              b = pool.free.back();
              pool.free.pop_back();
            }
          }
          if (b < 0) std::this_thread::sleep_for(std::chrono::microseconds(100));
        }
        if (b < 0) return;
        const Camera& cam = rig_.cameras[c];
        const ImageView view{
            pool.buffers[b].data(), cam.model.width, cam.model.height,
            static_cast<std::ptrdiff_t>(cam.model.width) * bytes_per_pixel(cam.pixel_format),
            cam.pixel_format};
        renderer_.render(c, trigger, pose, view);
        FrameInfo info{c, trigger, exposure, now_realtime_ns(), static_cast<uint64_t>(k)};
        FrameHandle frame(view, info, &give_back, &pool,
                          reinterpret_cast<void*>(static_cast<intptr_t>(b)));
        // Real-time: a full queue drops the frame, as a camera's would; else offer it again.
        bool taken = sink_->on_frame(std::move(frame));
        while (!taken && !realtime_ && !stop_.load()) {
          std::this_thread::sleep_for(std::chrono::microseconds(100));
          taken = sink_->on_frame(std::move(frame));
        }
        if (taken) delivered_[c].fetch_add(1);
      }
    }
    finished_.store(true);
  }

  Rig rig_;
  Renderer renderer_;
  Trajectory traj_;
  int frames_;
  int64_t period_ns_;
  int64_t origin_ = 0;
  bool realtime_ = false;
  std::vector<std::unique_ptr<Pool>> pools_;
  std::set<std::pair<int, int>> skipped_;
  FrameSink* sink_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false}, finished_{false};
  std::atomic<int64_t> delivered_[8] = {};
  std::atomic<bool> disconnected_[8] = {};
};

}  // namespace planepose::testing
