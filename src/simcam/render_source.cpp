// RenderSource: the rig's rendered frames handed to the pipeline without a network (simcam.hpp).
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "planepose/simcam.hpp"

namespace planepose {

namespace {

int64_t thread_cpu_now_ns() {
  return clock_ns(CLOCK_THREAD_CPUTIME_ID);
}

// Sleeps until `t_ns` on CLOCK_REALTIME or until `stop` is set, checking it at least every
// 20 ms (an absolute sleep costs no CPU while it waits, unlike polling).
void sleep_until(int64_t t_ns, const std::atomic<bool>& stop) {
  constexpr int64_t kSlice = 20'000'000;
  for (int64_t now = realtime_ns(); now < t_ns && !stop.load(); now = realtime_ns()) {
    const int64_t until = std::min(t_ns, now + kSlice);
    const timespec at{static_cast<time_t>(until / 1'000'000'000),
                      static_cast<long>(until % 1'000'000'000)};
    clock_nanosleep(CLOCK_REALTIME, TIMER_ABSTIME, &at, nullptr);
  }
}

}  // namespace

struct RenderSource::Impl {
  // A camera's buffers: the pool of a rendering run (the pipeline gives them back by
  // releasing its handles), or one per frame after prerender().
  struct Pool {
    std::vector<std::vector<uint8_t>> buffers;
    std::mutex mutex;
    std::vector<int> free;  // guarded by mutex
  };

  Rig rig;
  Renderer renderer;
  Trajectory trajectory;
  int frames;
  int64_t period_ns;
  int64_t exposure_ns;
  int64_t wire_ns = 0;  // the slowest camera's frame on its link
  int buffers;
  bool realtime = false;
  bool prerendered = false;
  std::vector<std::unique_ptr<Pool>> pools;
  std::set<std::pair<int, int>> skipped;
  std::map<std::pair<int, int>, double> time_sigma_ns;  // (camera, frame) -> stated sigma
  FrameSink* sink = nullptr;
  int64_t origin = 0;
  std::thread thread;
  std::atomic<bool> stop{false}, finished{false};
  std::unique_ptr<std::atomic<int64_t>[]> delivered;
  std::unique_ptr<std::atomic<bool>[]> disconnected;
  std::atomic<int64_t> cpu_ns{0};

  Impl(const Rig& r, const RenderOptions& render, Trajectory traj, int n, int64_t period,
       uint64_t seed, int pool_size)
      : rig(r),
        renderer(r, render, seed),
        trajectory(std::move(traj)),
        frames(n),
        period_ns(period),
        exposure_ns(r.cameras.empty() ? 0 : std::llround(r.cameras[0].exposure_us * 1e3)),
        buffers(pool_size),
        delivered(new std::atomic<int64_t>[r.cameras.size()]()),
        disconnected(new std::atomic<bool>[r.cameras.size()]()) {
    if (frames < 0 || period_ns <= 0 || buffers < 1)
      throw std::invalid_argument("RenderSource: frames >= 0, period_ns > 0 and buffers >= 1");
    for (const Camera& cam : rig.cameras) wire_ns = std::max(wire_ns, cam.frame_wire_ns());
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      auto pool = std::make_unique<Pool>();
      for (int b = 0; b < buffers; ++b) {
        pool->buffers.emplace_back(image_bytes(static_cast<int>(c)));
        pool->free.push_back(b);
      }
      pools.push_back(std::move(pool));
    }
  }

  size_t image_bytes(int c) const {
    const Camera& cam = rig.cameras[static_cast<size_t>(c)];
    return static_cast<size_t>(cam.model.width) * static_cast<size_t>(cam.model.height) *
           static_cast<size_t>(bytes_per_pixel(cam.pixel_format));
  }
  ImageView view_of(int c, std::vector<uint8_t>& buffer) const {
    const Camera& cam = rig.cameras[static_cast<size_t>(c)];
    return {buffer.data(), cam.model.width, cam.model.height,
            static_cast<std::ptrdiff_t>(cam.model.width) * bytes_per_pixel(cam.pixel_format),
            cam.pixel_format};
  }
  // Trajectory time 0 is instant 0's trigger, rendered at t = 0 whatever the origin.
  void render(int c, int k, std::vector<uint8_t>& buffer) {
    const PoseFunction pose = [this](int64_t t) {
      return world_from_body(rig, trajectory.ground_from_body(static_cast<double>(t) * 1e-9));
    };
    renderer.render(c, static_cast<int64_t>(k) * period_ns, pose, view_of(c, buffer));
  }

  static void give_back(void* ctx, void* token) {
    auto* pool = static_cast<Pool*>(ctx);
    std::lock_guard<std::mutex> lock(pool->mutex);
    pool->free.push_back(static_cast<int>(reinterpret_cast<intptr_t>(token)));
  }

  // The pool's next free buffer, waiting for one; -1 when stopped.
  int take_buffer(Pool& pool) {
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(pool.mutex);
        if (!pool.free.empty()) {
          const int b = pool.free.back();
          pool.free.pop_back();
          return b;
        }
      }
      if (stop.load()) return -1;
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  }

  void run() {
    const int64_t cpu_start = thread_cpu_now_ns();
    const int n = static_cast<int>(rig.cameras.size());
    for (int k = 0; k < frames && !stop.load(); ++k) {
      const int64_t trigger = origin + static_cast<int64_t>(k) * period_ns;
      // A camera's frame is complete on the host once its exposure has ended and its last
      // packet has crossed the link.
      if (realtime) sleep_until(trigger + exposure_ns + wire_ns, stop);
      for (int c = 0; c < n && !stop.load(); ++c) {
        if (skipped.count({c, k})) continue;
        Pool& pool = *pools[static_cast<size_t>(c)];
        FrameHandle frame;
        FrameInfo info{c, trigger, exposure_ns, 0, static_cast<uint64_t>(k)};
        info.time = FrameTime::kSimulated;  // the renderer's own instants: exact
        if (const auto it = time_sigma_ns.find({c, k}); it != time_sigma_ns.end())
          info.time_sigma_ns = it->second;
        if (prerendered) {
          // Every frame has its own buffer: nothing to give back.
          info.host_complete_ns = realtime_ns();
          frame = FrameHandle(view_of(c, pool.buffers[static_cast<size_t>(k)]), info, nullptr,
                              nullptr, nullptr);
        } else {
          const int b = take_buffer(pool);
          if (b < 0) break;
          render(c, k, pool.buffers[static_cast<size_t>(b)]);
          info.host_complete_ns = realtime_ns();
          frame = FrameHandle(view_of(c, pool.buffers[static_cast<size_t>(b)]), info, &give_back,
                              &pool, reinterpret_cast<void*>(static_cast<intptr_t>(b)));
        }
        // Real-time: a full queue drops the frame, as a camera's would; else offer it again.
        bool taken = sink->on_frame(std::move(frame));
        while (!taken && !realtime && !stop.load()) {
          std::this_thread::sleep_for(std::chrono::microseconds(100));
          taken = sink->on_frame(std::move(frame));
        }
        if (taken) delivered[c].fetch_add(1, std::memory_order_relaxed);
      }
      cpu_ns.store(thread_cpu_now_ns() - cpu_start, std::memory_order_relaxed);
    }
    finished.store(true);
  }
};

RenderSource::RenderSource(const Rig& rig, const RenderOptions& render, Trajectory trajectory,
                           int frames, int64_t period_ns, uint64_t seed, int buffers)
    : impl_(std::make_unique<Impl>(rig, render, std::move(trajectory), frames, period_ns, seed,
                                   buffers)) {}

RenderSource::~RenderSource() {
  stop();
}

void RenderSource::state_time_sigma(int camera, int first, int last, double sigma_ns) {
  for (int k = first; k < last; ++k) impl_->time_sigma_ns[{camera, k}] = sigma_ns;
}

void RenderSource::skip(int camera, int first, int last) {
  for (int k = first; k < last; ++k) impl_->skipped.insert({camera, k});
}
void RenderSource::set_realtime(bool on) {
  impl_->realtime = on;
}

void RenderSource::prerender() {
  Impl& m = *impl_;
  if (m.prerendered) return;
  std::vector<std::thread> threads;
  for (size_t c = 0; c < m.pools.size(); ++c)
    threads.emplace_back([&m, c] {
      Impl::Pool& pool = *m.pools[c];
      pool.buffers.resize(static_cast<size_t>(std::max(m.frames, m.buffers)));
      for (int k = 0; k < m.frames; ++k) {
        std::vector<uint8_t>& b = pool.buffers[static_cast<size_t>(k)];
        b.resize(m.image_bytes(static_cast<int>(c)));
        m.render(static_cast<int>(c), k, b);
      }
    });
  for (std::thread& t : threads) t.join();
  m.prerendered = true;
}

void RenderSource::set_disconnected(int camera, bool disconnected) {
  impl_->disconnected[camera].store(disconnected);
}
int64_t RenderSource::origin_ns() const {
  return impl_->origin;
}
const Trajectory& RenderSource::trajectory() const {
  return impl_->trajectory;
}
FrameSink* RenderSource::sink() const {
  return impl_->sink;
}
int64_t RenderSource::thread_cpu_ns() const {
  return impl_->cpu_ns.load(std::memory_order_relaxed);
}
int64_t RenderSource::clock_ns() {
  return realtime_ns();
}
int RenderSource::camera_count() const {
  return static_cast<int>(impl_->rig.cameras.size());
}

void RenderSource::start(FrameSink* sink) {
  Impl& m = *impl_;
  stop();
  m.stop.store(false);
  m.finished.store(false);
  m.cpu_ns.store(0);
  for (size_t c = 0; c < m.rig.cameras.size(); ++c) m.delivered[c].store(0);
  m.sink = sink;
  m.origin = (realtime_ns() / m.period_ns + 1) * m.period_ns;
  m.thread = std::thread([&m] { m.run(); });
}

void RenderSource::stop() {
  impl_->stop.store(true);
  if (impl_->thread.joinable()) impl_->thread.join();
}

void RenderSource::health(std::vector<CameraHealth>* out) const {
  const Impl& m = *impl_;
  out->resize(m.rig.cameras.size());
  for (size_t c = 0; c < m.rig.cameras.size(); ++c) {
    (*out)[c].id = m.rig.cameras[c].id;
    (*out)[c].connected = !m.disconnected[c].load();
    (*out)[c].clock = ClockState::kExact;
    (*out)[c].frames = m.delivered[c].load();
  }
}
bool RenderSource::finished() const {
  return impl_->finished.load();
}
bool RenderSource::realtime() const {
  return impl_->realtime;
}

}  // namespace planepose
