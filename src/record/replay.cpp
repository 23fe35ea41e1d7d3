// ReplaySource: a recording, an image folder or a spots-only log fed to the pipeline in time
// order from one thread, through a small pool of frame buffers per camera (a frame waits for a
// free buffer and for the pipeline to take it: nothing is dropped for speed).
#include <time.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <thread>

#include "planepose/lcmio.hpp"
#include "planepose/record.hpp"

namespace planepose {

namespace {

bool is_image_folder(const std::string& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(std::filesystem::path(path) / "frames.csv", ec);
}

}  // namespace

ReplayBound ReplayBound::parse(const std::string& text, const std::string& option) {
  ReplayBound b;
  b.set = true;
  std::string t = text;
  const bool suffix = !t.empty() && t.back() == 's';
  if (suffix) t.pop_back();
  const bool digits =
      !t.empty() && std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!suffix && digits && t.size() >= 13) {
    const auto r = std::from_chars(t.data(), t.data() + t.size(), b.timestamp_ns);
    if (r.ec == std::errc() && r.ptr == t.data() + t.size()) return b;
  }
  double v = 0;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  if (t.empty() || r.ec != std::errc() || r.ptr != t.data() + t.size() || !(v >= 0) ||
      !std::isfinite(v))
    throw RecordError(option + ": expected seconds from the start (e.g. 2.5 or 2.5s) or a camera " +
                      "timestamp in ns (13 digits or more), found '" + text + "'");
  b.relative = true;
  b.seconds = v;
  return b;
}

std::string ReplayOptions::check() const {
  if (!(speed >= 0) || !std::isfinite(speed))
    return "--speed: expected realtime, max or a factor > 0, found " + std::to_string(speed);
  if (buffers < 2) return "replay buffers: expected at least 2, found " + std::to_string(buffers);
  if (from.set && to.set && from.relative == to.relative &&
      (from.relative ? from.seconds >= to.seconds : from.timestamp_ns >= to.timestamp_ns))
    return "--from/--to: expected --from before --to";
  return "";
}

struct ReplaySource::Impl {
  struct Buffer {
    std::vector<uint8_t> pixels;
    std::atomic<bool> lent{false};
  };
  struct Cam {
    std::vector<std::unique_ptr<Buffer>> pool;
    std::atomic<int64_t> frames{0};
  };

  std::string path;
  Rig rig;
  LcmOptions lcm;
  ReplayOptions opt;
  Log log;
  Kind kind = Kind::kRecording;
  std::vector<Cam> cams;
  std::function<void(const uint8_t*, size_t, int64_t)> truth_handler;
  FrameSink* sink = nullptr;
  std::thread thread;
  std::atomic<bool> stop_flag{false}, done{false};
  std::atomic<int64_t> delivered_before_ns{INT64_MIN};  // an image folder (in timestamp order)
  std::atomic<int64_t> delivered{0};
  std::atomic<double> fraction{0}, position_s{0};
  mutable std::mutex problems_mutex;
  std::vector<ReplayProblem> problems;
  // Time origin and pacing.
  bool have_first = false;
  int64_t first_ts = 0, wall0 = 0;
  int64_t from_ns = INT64_MIN, to_ns = INT64_MAX;

  explicit Impl(size_t n) : cams(n) {}

  static void give_back(void* /*context*/, void* token) {
    static_cast<Buffer*>(token)->lent.store(false, std::memory_order_release);
  }

  void problem(const ReplayProblem& p) {
    log(4, "replay: " + p.message());
    std::lock_guard<std::mutex> lock(problems_mutex);
    problems.push_back(p);
  }

  int camera_index(const std::string& id) const {
    for (size_t c = 0; c < rig.cameras.size(); ++c)
      if (rig.cameras[c].id == id) return static_cast<int>(c);
    return -1;
  }

  // Resolves the bounds at the first frame; false when the frame lies outside them.
  bool in_range(int64_t ts) {
    if (!have_first) {
      have_first = true;
      first_ts = ts;
      wall0 = realtime_ns();
      if (opt.from.set)
        from_ns = opt.from.relative
                      ? ts + static_cast<int64_t>(std::llround(opt.from.seconds * 1e9))
                      : opt.from.timestamp_ns;
      if (opt.to.set)
        to_ns = opt.to.relative ? ts + static_cast<int64_t>(std::llround(opt.to.seconds * 1e9))
                                : opt.to.timestamp_ns;
    }
    position_s.store((ts - first_ts) * 1e-9, std::memory_order_relaxed);
    return ts >= from_ns && ts <= to_ns;
  }

  void pace(int64_t ts) {
    if (!(opt.speed > 0)) return;
    const int64_t due =
        wall0 + static_cast<int64_t>(static_cast<double>(ts - first_ts) / opt.speed);
    for (int64_t now = realtime_ns(); now < due && !stop_flag.load(); now = realtime_ns())
      std::this_thread::sleep_for(
          std::chrono::nanoseconds(std::min<int64_t>(due - now, 2'000'000)));
  }

  Buffer* free_buffer(int camera) {
    for (;;) {
      for (auto& b : cams[camera].pool)
        if (!b->lent.load(std::memory_order_acquire)) return b.get();
      if (stop_flag.load()) return nullptr;
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  }

  // Lends the buffer (pixels already in it) to the pipeline, offering it until taken.
  void deliver(Buffer* b, const ImageView& view, const FrameInfo& info) {
    b->lent.store(true, std::memory_order_release);
    FrameHandle h(view, info, &Impl::give_back, this, b);
    while (!sink->on_frame(std::move(h))) {
      if (stop_flag.load()) return;  // h gives the buffer back
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    cams[info.camera].frames.fetch_add(1, std::memory_order_relaxed);
    delivered.fetch_add(1, std::memory_order_relaxed);
  }

  // --- a recording ---

  void run_recording() {
    RecordingReader reader(path, recorded_channels(lcm));
    size_t reported = 0;
    auto take_problems = [&] {
      for (; reported < reader.problems().size(); ++reported) problem(reader.problems()[reported]);
    };
    // A cut start (or a gap) breaks the chain of the live run's tracking decisions: the replay
    // then decides by itself (full frames), which is deterministic too.
    const bool keep_decisions = !opt.from.set;
    truth_t truth{};
    for (RecordingReader::Item item;
         !stop_flag.load() && (item = reader.next()) != RecordingReader::Item::kEnd;) {
      take_problems();
      fraction.store(reader.total_bytes() > 0 ? static_cast<double>(reader.bytes_done()) /
                                                    static_cast<double>(reader.total_bytes())
                                              : 1.0,
                     std::memory_order_relaxed);
      if (item == RecordingReader::Item::kMessage) {
        const LogEventView& ev = reader.event();
        if (ev.channel == lcm.truth_channel && truth_handler) {
          if (truth.decode(ev.data, 0, static_cast<int>(ev.size)) == static_cast<int>(ev.size))
            truth_handler(ev.data, ev.size, ev.timestamp_us);
          else
            problem({ReplayProblem::Kind::kCorrupted, reader.file(), ev.offset, 0,
                     "a truth event that does not decode as truth_t; skipped"});
        }
        continue;
      }
      if (item == RecordingReader::Item::kGap) {
        int64_t total = 0;
        for (const int64_t d : reader.gap().dropped) total += d;
        log(4, "replay: the recording says " + std::to_string(total) +
                   " frames were left out of it during the live run: from there on the replay "
                   "can differ from the live poses");
        continue;
      }
      if (item != RecordingReader::Item::kFrame) continue;
      frame_t& f = reader.frame();
      const int c = camera_index(f.camera_id);
      const std::string where = reader.file();
      auto bad = [&](const std::string& what) {
        problem({ReplayProblem::Kind::kBadFrame, where, reader.event().offset, 0, what});
      };
      if (c < 0) {
        bad("a frame of camera '" + f.camera_id + "', which the configuration does not have");
        continue;
      }
      const Camera& rc = rig.cameras[c];
      const PixelFormat fmt =
          f.pixel_format == frame_t::MONO16 ? PixelFormat::kMono16 : PixelFormat::kMono8;
      const int64_t row = static_cast<int64_t>(f.width) * bytes_per_pixel(fmt);
      if ((f.pixel_format != frame_t::MONO8 && f.pixel_format != frame_t::MONO16) ||
          fmt != rc.pixel_format || f.width != rc.model.width || f.height != rc.model.height ||
          f.stride < row ||
          static_cast<int64_t>(f.data_size) != static_cast<int64_t>(f.stride) * f.height) {
        bad("a frame of camera '" + f.camera_id + "' of " + std::to_string(f.width) + " x " +
            std::to_string(f.height) + " " +
            (f.pixel_format == frame_t::MONO16  ? "Mono16"
             : f.pixel_format == frame_t::MONO8 ? "Mono8"
                                                : "unknown format") +
            " (stride " + std::to_string(f.stride) + ", " + std::to_string(f.data_size) +
            " bytes), expected " + std::to_string(rc.model.width) + " x " +
            std::to_string(rc.model.height) + " " + to_string(rc.pixel_format));
        continue;
      }
      if (!in_range(f.timestamp_ns)) {
        if (f.timestamp_ns > to_ns) break;
        continue;
      }
      pace(f.timestamp_ns);
      Buffer* b = free_buffer(c);
      if (!b) break;
      std::swap(b->pixels, f.data);  // both keep their capacity
      FrameInfo info;
      info.camera = c;
      info.timestamp_ns = f.timestamp_ns;
      info.exposure_ns = f.exposure_ns;
      info.host_complete_ns = realtime_ns();  // latency figures of the replay itself
      info.frame_id = static_cast<uint64_t>(f.frame_id);
      // The time's quality as the live source stated it (unknown in older recordings).
      info.time = frame_time_from_lcm(f.time_source);
      info.time_sigma_ns = std::isfinite(f.time_sigma_us) && f.time_sigma_us > 0.0f
                               ? static_cast<double>(f.time_sigma_us) * 1e3
                               : 0.0;
      if (keep_decisions && f.instant_cameras != frame_t::UNDECIDED) {
        info.replay_windows_instant_ns = f.windows_instant_ns;
        info.replay_instant_cameras = f.instant_cameras;
      }
      ImageView view;
      view.data = b->pixels.data();
      view.width = f.width;
      view.height = f.height;
      view.stride = f.stride;
      view.format = fmt;
      deliver(b, view, info);
    }
    take_problems();
  }

  // --- an image folder ---

  void run_folder() {
    const ImageFolder folder = ImageFolder::open(path);
    std::vector<const FrameRecord*> order;
    for (const FrameRecord& f : folder.frames) order.push_back(&f);
    std::stable_sort(order.begin(), order.end(), [](const FrameRecord* a, const FrameRecord* b) {
      return a->timestamp_ns < b->timestamp_ns;
    });
    const std::string csv = (std::filesystem::path(path) / "frames.csv").string();
    size_t n = 0;
    for (const FrameRecord* f : order) {
      if (stop_flag.load()) break;
      fraction.store(static_cast<double>(++n) / static_cast<double>(order.size()),
                     std::memory_order_relaxed);
      const int c = camera_index(f->camera);
      if (c < 0) {
        problem({ReplayProblem::Kind::kBadFrame, csv, -1, f->line,
                 "camera '" + f->camera + "' is not in the configuration; frame skipped"});
        continue;
      }
      if (!in_range(f->timestamp_ns)) {
        if (f->timestamp_ns > to_ns) break;
        continue;
      }
      Image im;
      try {
        im = folder.load(*f);
      } catch (const ImageIoError& e) {
        problem({ReplayProblem::Kind::kMissingFile, csv, -1, f->line,
                 std::string(e.what()) + "; frame skipped"});
        continue;
      }
      const Camera& rc = rig.cameras[c];
      if (im.width != rc.model.width || im.height != rc.model.height ||
          im.format != rc.pixel_format) {
        problem({ReplayProblem::Kind::kBadFrame, csv, -1, f->line,
                 folder.path_of(*f) + ": " + std::to_string(im.width) + " x " +
                     std::to_string(im.height) + " " + to_string(im.format) + ", expected " +
                     std::to_string(rc.model.width) + " x " + std::to_string(rc.model.height) +
                     " " + to_string(rc.pixel_format) + " for camera '" + rc.id +
                     "'; frame skipped"});
        continue;
      }
      // Every frame before this one has been taken (or skipped): the pairing need not wait for
      // a camera that has nothing queued for an earlier instant.
      delivered_before_ns.store(f->timestamp_ns, std::memory_order_release);
      pace(f->timestamp_ns);
      Buffer* b = free_buffer(c);
      if (!b) break;
      b->pixels = std::move(im.data);
      FrameInfo info;
      info.camera = c;
      info.timestamp_ns = f->timestamp_ns;
      info.exposure_ns = static_cast<int64_t>(std::llround(rc.exposure_us * 1e3));
      info.host_complete_ns = realtime_ns();
      info.frame_id = static_cast<uint64_t>(f->seq);
      ImageView view;
      view.data = b->pixels.data();
      view.width = im.width;
      view.height = im.height;
      view.stride = im.stride();
      view.format = im.format;
      deliver(b, view, info);
    }
  }

  // --- a spots-only log: the detections of each instant (spots_t share its seq) ---

  void run_spots() {
    RecordingReader reader(path, recorded_channels(lcm));
    size_t reported = 0;
    struct Pending {
      FrameInfo info;
      std::vector<Spot> spots;
    };
    std::vector<Pending> group;
    int64_t group_seq = INT64_MIN;
    auto flush_group = [&] {
      uint32_t mask = 0;
      for (const Pending& p : group) mask |= 1u << p.info.camera;
      for (Pending& p : group) {
        p.info.replay_instant_cameras = static_cast<int32_t>(mask);
        p.info.host_complete_ns = realtime_ns();
        while (!sink->on_spots(p.info, p.spots, true) && !stop_flag.load())
          std::this_thread::sleep_for(std::chrono::microseconds(100));
        cams[p.info.camera].frames.fetch_add(1, std::memory_order_relaxed);
        delivered.fetch_add(1, std::memory_order_relaxed);
      }
      group.clear();
    };
    spots_t msg{};
    for (RecordingReader::Item item;
         !stop_flag.load() && (item = reader.next()) != RecordingReader::Item::kEnd;) {
      for (; reported < reader.problems().size(); ++reported) problem(reader.problems()[reported]);
      fraction.store(reader.total_bytes() > 0 ? static_cast<double>(reader.bytes_done()) /
                                                    static_cast<double>(reader.total_bytes())
                                              : 1.0,
                     std::memory_order_relaxed);
      if (item != RecordingReader::Item::kMessage) continue;
      const LogEventView& ev = reader.event();
      if (ev.channel != lcm.spots_channel) continue;
      if (msg.decode(ev.data, 0, static_cast<int>(ev.size)) != static_cast<int>(ev.size) ||
          msg.num_spots < 0 || msg.num_spots > spots_t::MAX_SPOTS) {
        problem({ReplayProblem::Kind::kCorrupted, reader.file(), ev.offset, 0,
                 "a spots event that does not decode as spots_t; skipped"});
        continue;
      }
      const int c = camera_index(msg.camera_id);
      if (c < 0) {
        problem({ReplayProblem::Kind::kBadFrame, reader.file(), ev.offset, 0,
                 "spots of camera '" + msg.camera_id + "', which the configuration does not have"});
        continue;
      }
      if (msg.seq != group_seq) {
        flush_group();
        group_seq = msg.seq;
      }
      if (!in_range(msg.frame_timestamp_ns)) {
        if (msg.frame_timestamp_ns > to_ns) break;
        continue;
      }
      pace(msg.frame_timestamp_ns);
      Pending p;
      p.info.camera = c;
      p.info.timestamp_ns = msg.frame_timestamp_ns;
      p.info.exposure_ns = static_cast<int64_t>(std::llround(rig.cameras[c].exposure_us * 1e3));
      for (int i = 0; i < msg.num_spots; ++i) {
        Spot s;
        s.pixel = Vec2(msg.u[i], msg.v[i]);
        s.sigma_u_px = msg.sigma_u[i];
        s.sigma_v_px = msg.sigma_v[i];
        s.flux_dn = msg.flux[i];
        s.peak_dn = msg.peak[i];
        s.cov_uv_px2 = msg.cov_uv[i];
        s.snr = msg.snr[i];
        s.saturated = msg.saturated[i];
        p.spots.push_back(s);
      }
      group.push_back(std::move(p));
    }
    if (!stop_flag.load()) flush_group();
    for (; reported < reader.problems().size(); ++reported) problem(reader.problems()[reported]);
  }

  void run() {
    try {
      if (kind == Kind::kImageFolder)
        run_folder();
      else if (kind == Kind::kSpots)
        run_spots();
      else
        run_recording();
    } catch (const std::exception& e) {
      problem({ReplayProblem::Kind::kCorrupted, path, -1, 0, e.what()});
    }
    fraction.store(1.0);
    done.store(true, std::memory_order_release);
  }
};

ReplaySource::ReplaySource(const std::string& path, const Rig& rig, const LcmOptions& lcm,
                           const ReplayOptions& options, Log log)
    : impl_(std::make_unique<Impl>(rig.cameras.size())) {
  if (const std::string e = options.check(); !e.empty()) throw RecordError(e);
  Impl& m = *impl_;
  m.path = path;
  m.rig = rig;
  m.lcm = lcm;
  m.opt = options;
  m.log = log ? std::move(log) : [](int, const std::string&) {};
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw RecordError(path + ": no such recording or image folder");
  if (is_image_folder(path)) {
    m.kind = Kind::kImageFolder;
    (void)ImageFolder::open(path);  // a malformed frames.csv is a start-up error (its line)
  } else {
    // Throws when there is nothing to read; which channels it holds decides the kind.
    RecordingReader probe(path, {});
    int64_t frames = 0, spots = 0;
    for (const auto& [channel, n] : RecordingReader::channel_counts(path)) {
      if (channel == kFrameChannel) frames += n;
      if (channel == lcm.spots_channel) spots += n;
    }
    if (frames == 0 && spots == 0)
      throw RecordError(path + ": neither frames (" + kFrameChannel + ") nor spots (" +
                        lcm.spots_channel + ") in this log");
    m.kind = frames > 0 ? Kind::kRecording : Kind::kSpots;
  }
  for (size_t c = 0; c < rig.cameras.size(); ++c)
    for (int i = 0; i < options.buffers; ++i) {
      m.cams[c].pool.push_back(std::make_unique<Impl::Buffer>());
      const Camera& rc = rig.cameras[c];
      m.cams[c].pool.back()->pixels.reserve(static_cast<size_t>(rc.model.width) * rc.model.height *
                                            bytes_per_pixel(rc.pixel_format));
    }
}

ReplaySource::~ReplaySource() {
  stop();
}

ReplaySource::Kind ReplaySource::kind() const {
  return impl_->kind;
}

std::string ReplaySource::recorded_config(const std::string& path) {
  if (is_image_folder(path)) return "";
  RecordingReader reader(path, {});
  for (RecordingReader::Item item; (item = reader.next()) != RecordingReader::Item::kEnd;)
    if (item == RecordingReader::Item::kConfig)
      return reader.config().source_text.empty() ? reader.config().yaml
                                                 : reader.config().source_text;
  return "";
}

void ReplaySource::set_truth_handler(std::function<void(const uint8_t*, size_t, int64_t)> handler) {
  impl_->truth_handler = std::move(handler);
}

int ReplaySource::camera_count() const {
  return static_cast<int>(impl_->rig.cameras.size());
}

void ReplaySource::start(FrameSink* sink) {
  Impl& m = *impl_;
  m.sink = sink;
  m.thread = std::thread([&m] { m.run(); });
}

void ReplaySource::stop() {
  Impl& m = *impl_;
  m.stop_flag.store(true);
  if (m.thread.joinable()) m.thread.join();
}

void ReplaySource::health(std::vector<CameraHealth>* out) const {
  const Impl& m = *impl_;
  out->resize(m.rig.cameras.size());
  for (size_t c = 0; c < m.rig.cameras.size(); ++c) {
    CameraHealth& h = (*out)[c];
    h.id = m.rig.cameras[c].id;
    h.connected = true;
    h.clock = ClockState::kRecorded;
    h.frames = m.cams[c].frames.load(std::memory_order_relaxed);
  }
}

bool ReplaySource::finished() const {
  return impl_->done.load(std::memory_order_acquire);
}

int64_t ReplaySource::delivered_before_ns() const {
  return impl_->delivered_before_ns.load(std::memory_order_acquire);
}

ReplaySource::Progress ReplaySource::progress() const {
  Progress p;
  p.frames = impl_->delivered.load(std::memory_order_relaxed);
  p.fraction = impl_->fraction.load(std::memory_order_relaxed);
  p.position_s = impl_->position_s.load(std::memory_order_relaxed);
  return p;
}

std::vector<ReplayProblem> ReplaySource::problems() const {
  std::lock_guard<std::mutex> lock(impl_->problems_mutex);
  return impl_->problems;
}

}  // namespace planepose
