// RecordWriter: frames and outputs into LCM event logs on the writer's own thread.
//   detection thread per camera --(ring of preallocated frame slots)--> writer
//   solve thread: each slot's pairing decision (written into the slot; the writer waits for it)
//   output thread --(ring of encoded messages)--> writer;  truth thread --(ring)--> writer
// The producers never wait: a full ring leaves the item out and counts it. The writer writes
// the frames in timestamp order across cameras (a replay feeds them in file order), flushes
// every flush period, rotates files by size and stops the recording on a budget or I/O error.
#include <stdio_ext.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <mutex>
#include <thread>

#include "planepose/lcmio.hpp"
#include "planepose/record.hpp"
#include "planepose/ring.hpp"
#include "planepose/study.hpp"

namespace planepose {

namespace {

void put_be64(uint8_t* p, uint64_t v) {
  for (int i = 7; i >= 0; --i, v >>= 8) p[i] = static_cast<uint8_t>(v);
}

// Encodes one of the recording's own messages with its checksum in the last 8 bytes: XXH3-64,
// the kind every file's format event tells (and the format event's own, always).
template <class Msg>
int encode_checked(const Msg& m, std::vector<uint8_t>* buf) {
  const int n = m.getEncodedSize();
  if (n < 8) return -1;
  if (buf->size() < static_cast<size_t>(n)) buf->resize(static_cast<size_t>(n));
  if (m.encode(buf->data(), 0, n) != n) return -1;
  put_be64(buf->data() + n - 8,
           record_checksum(ChecksumKind::kXxh3, buf->data(), static_cast<size_t>(n) - 8));
  return n;
}

// The options, once they are known to be sound (the rings are sized from them).
const RecordOptions& checked(const RecordOptions& o) {
  if (const std::string e = o.check(); !e.empty()) throw RecordError(e);
  return o;
}

constexpr int32_t kPending = INT32_MIN;  // a frame slot's decision before the pairing's

struct FrameSlot {
  frame_t msg;
  std::atomic<int32_t> decision{kPending};
};

struct MessageSlot {
  int channel = 0;  // index into the writer's channel names
  int64_t utime = 0;
  std::vector<uint8_t> bytes;
  size_t size = 0;
};

}  // namespace

const OptionSection<RecordOptions>& record_options_section() {
  using O = RecordOptions;
  static const OptionSection<O> section{
      "record",
      {
          option<O>("max_bytes", &O::max_bytes, at_least(0, "0: no limit"),
                    "the recording's files together stop growing here (0: no limit)",
                    "integer >= 0"),
          option<O>("min_free_bytes", &O::min_free_bytes, at_least(0),
                    "free space (statvfs, for unprivileged users) the recording leaves on its "
                    "file system"),
          option<O>("rotate_bytes", &O::rotate_bytes, at_least(1 << 20, "1 MiB"),
                    "a file that reaches this size is closed and the next one started "
                    "(`rec-000001.lcmlog`, ...); every file begins with the format and "
                    "configuration events",
                    "integer >= 1048576"),
          option<O>("queue_frames", &O::queue_frames, in_range(2, 4096),
                    "frame buffers per camera, allocated at start (a 1280 x 1024 Mono8 frame is "
                    "1.3 MB); rounded up to a power of two"),
          option<O>("queue_messages", &O::queue_messages, in_range(16, 1 << 20),
                    "encoded outputs (poses, spots, health, truth) waiting for the writer; "
                    "rounded up to a power of two"),
          option<O>("flush_period_s", &O::flush_period_s,
                    in_range(0, 0.5, "(]", nullptr, "crash safety"),
                    "how often written data is handed to the kernel: after a SIGKILL everything "
                    "up to the last flush replays",
                    "number in (0, 0.5]"),
          option<O>("thread_priority", &O::thread_priority, in_range(0, 98),
                    "SCHED_RR priority of the writer thread, below `pipeline.thread_priority` "
                    "(nice -10 where not permitted; 0 leaves it alone): the recording keeps up on "
                    "a busy machine"),
      }};
  return section;
}

std::string RecordOptions::check() const {
  return check_options(record_options_section(), *this);
}

PoseRecord pose_record(const PoseOutput& pose) {
  PoseRecord r{.seq = pose.seq,
               .timestamp_ns = pose.t_ns,
               .ground_from_body = pose.ground_from_body,
               .rms_px = pose.rms_px,
               .spots_used = pose.spots_used,
               .status = pose.status,
               .reason = std::string(to_string(pose.reason))};
  bool any = false;
  for (const double c : pose.covariance) any = any || c != 0.0;
  if (any && pose.status != PoseStatus::kInvalid) {
    const Mat6 cov =
        Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(pose.covariance.data());
    const ErrorVector var = error_variances(cov, pose.ground_from_body);
    for (size_t i = 0; i < var.size(); ++i)
      r.sigma[i] = std::isfinite(var[i]) && var[i] >= 0 ? std::sqrt(var[i]) : kNoSigma;
  }
  return r;
}

struct RecordWriter::Impl {
  enum Channel { kPose, kSpots, kHealth, kTruth, kFrame, kConfig, kGap, kFormat, kRig, kChannels };

  std::string dir;
  RecordOptions opt;
  Rig rig;
  std::string yaml, source_text;
  Log log;
  std::string channels[kChannels];

  struct Camera {
    explicit Camera(size_t queue_frames) : ring(queue_frames) {}
    SpscRing<FrameSlot> ring;
    size_t decide = 0;  // solve thread: next slot awaiting its pairing decision
    std::atomic<int64_t> written{0}, dropped{0};
    size_t max_bytes = 0;
  };
  explicit Impl(const RecordOptions& o)
      : opt(o), outputs(static_cast<size_t>(o.queue_messages)), truths(64) {}

  std::vector<std::unique_ptr<Camera>> cams;
  SpscRing<MessageSlot> outputs, truths;
  std::atomic<int64_t> messages{0}, messages_dropped{0};

  // Output thread's message encoders.
  pose_t pose_msg{};
  spots_t spots_msg{};
  health_t health_msg{};
  bool has_rig = false;
  rig_t rig_msg{};

  // Writer thread state.
  std::thread thread;
  std::unique_ptr<lcm::LogFile> file;
  // Where the file's latest events end (more than a stdio buffer holds): cut_to_whole_events.
  std::array<int64_t, 256> event_ends{};
  size_t next_event_end = 0;
  int file_index = -1;
  std::atomic<int> files{0};  // file_index + 1, for stats() on other threads
  int64_t file_bytes = 0;
  std::atomic<int64_t> bytes{0};
  std::atomic<bool> active{false}, failed{false}, stopping{false};
  mutable std::mutex message_mutex;  // `failure` (read by health())
  std::string failure;
  std::vector<uint8_t> encode_buf;  // frames
  std::vector<uint8_t> meta_buf;    // configuration and gaps (written while a frame waits)
  int64_t next_flush_ns = 0, next_space_check_ns = 0, last_gap_ns = 0;
  int64_t gap_reported = 0;
  record_gap_t gap_msg{};

  std::string file_path(int index) const {
    char name[32];
    std::snprintf(name, sizeof name, "rec-%06d.lcmlog", index);
    return (std::filesystem::path(dir) / name).string();
  }

  // A write that failed (a full disk) leaves part of an event at the file's end, and part of
  // the stdio buffer unwritten: the file is cut back to the end of the last event that is
  // whole on the disk, and what is still buffered is discarded, so that the recording ends
  // cleanly and replays without a truncated event.
  void cut_to_whole_events() {
    FILE* f = file->getFilePtr();
    struct stat st {};
    if (fstat(fileno(f), &st) != 0) return;
    const int64_t on_disk = static_cast<int64_t>(st.st_size);
    int64_t whole = 0;
    for (size_t i = 0; i < event_ends.size(); ++i)
      if (event_ends[i] <= on_disk) whole = std::max(whole, event_ends[i]);
    if (whole < on_disk && ftruncate(fileno(f), static_cast<off_t>(whole)) != 0) return;
    __fpurge(f);
    bytes.fetch_sub(file_bytes - whole, std::memory_order_relaxed);
    file_bytes = whole;
  }

  void fail(const std::string& why) {
    if (failed.exchange(true)) return;
    active.store(false, std::memory_order_release);
    {
      std::lock_guard<std::mutex> lock(message_mutex);
      failure = why;
    }
    if (file) {
      std::fflush(file->getFilePtr());
      cut_to_whole_events();
    }
    log(3, "record: recording stopped: " + why + " (" + std::to_string(bytes.load()) +
               " bytes in " + std::to_string(files.load()) +
               " files up to here replay; measuring goes on)");
  }

  // Opens file `index` and writes the format event first (how the file is checked), then the
  // configuration.
  bool open_file(int index) {
    if (file) {
      std::fflush(file->getFilePtr());
      file.reset();
    }
    const std::string path = file_path(index);
    file = std::make_unique<lcm::LogFile>(path, "w");
    if (!file->good()) {
      file.reset();
      fail("cannot create " + path + ": " + std::strerror(errno));
      return false;
    }
    file_index = index;
    files.store(index + 1, std::memory_order_relaxed);
    file_bytes = 0;
    event_ends.fill(0);
    const int64_t utime = realtime_ns() / 1000;
    record_format_t format{};
    format.utime = utime;
    format.checksum_kind = record_format_t::CHECKSUM_XXH3_64;
    int n = encode_checked(format, &meta_buf);
    if (n <= 0 || !raw_write(kFormat, meta_buf.data(), static_cast<size_t>(n), utime)) return false;
    record_config_t c{};
    c.utime = utime;
    c.file_index = index;
    c.yaml = yaml;
    c.source_text = source_text;
    n = encode_checked(c, &meta_buf);
    return n > 0 && raw_write(kConfig, meta_buf.data(), static_cast<size_t>(n), c.utime);
  }

  bool raw_write(int channel, const uint8_t* data, size_t size, int64_t utime) {
    const int64_t event = static_cast<int64_t>(kLogHeaderBytes + channels[channel].size() + size);
    if (opt.max_bytes > 0 && bytes.load(std::memory_order_relaxed) + event > opt.max_bytes) {
      fail("record.max_bytes (" + std::to_string(opt.max_bytes) + " bytes) reached");
      return false;
    }
    lcm::LogEvent ev;
    ev.eventnum = 0;  // LogFile numbers the events
    ev.timestamp = utime;
    ev.channel = channels[channel];
    ev.datalen = static_cast<int32_t>(size);
    ev.data = const_cast<uint8_t*>(data);
    errno = 0;
    if (file->writeEvent(&ev) != 0 || std::ferror(file->getFilePtr())) {
      fail(std::string("writing ") + file_path(file_index) +
           " failed: " + (errno ? std::strerror(errno) : "I/O error") +
           (errno == ENOSPC ? " (the disk is full)" : ""));
      return false;
    }
    file_bytes += event;
    event_ends[next_event_end++ % event_ends.size()] = file_bytes;
    bytes.fetch_add(event, std::memory_order_relaxed);
    return true;
  }

  bool write(int channel, const uint8_t* data, size_t size, int64_t utime) {
    if (!active.load(std::memory_order_acquire)) return false;
    const int64_t event = static_cast<int64_t>(kLogHeaderBytes + channels[channel].size() + size);
    if (file_bytes > 0 && file_bytes + event > opt.rotate_bytes && !open_file(file_index + 1))
      return false;
    const int64_t now = realtime_ns();
    if (now >= next_space_check_ns) {
      // The free space an unprivileged writer may use, a few times a second.
      struct statvfs fs {};
      if (statvfs(dir.c_str(), &fs) == 0) {
        const int64_t free_bytes =
            static_cast<int64_t>(fs.f_bavail) * static_cast<int64_t>(fs.f_frsize);
        // The event not fitting at all is the same end as a write's ENOSPC, found a write
        // earlier; which of the two sees it first depends on when this check last ran.
        if (free_bytes < event) {
          fail("the disk is full: " + std::to_string(free_bytes) + " bytes left on the disk of " +
               dir + " for an event of " + std::to_string(event));
          return false;
        }
        if (free_bytes - event < opt.min_free_bytes) {
          fail("less than record.min_free_bytes (" + std::to_string(opt.min_free_bytes) +
               " bytes) free on the disk of " + dir + " (" + std::to_string(free_bytes) + " left)");
          return false;
        }
      }
      next_space_check_ns = now + 100'000'000;
    }
    return raw_write(channel, data, size, utime);
  }

  void flush() {
    if (!file) return;
    if (std::fflush(file->getFilePtr()) != 0)
      fail(std::string("flushing ") + file_path(file_index) + " failed: " + std::strerror(errno) +
           (errno == ENOSPC ? " (the disk is full)" : ""));
  }

  // The frame to write next: the oldest head over the cameras, by camera timestamp (a replay
  // feeds the frames in file order); null when there is none.
  FrameSlot* oldest_frame(Camera** from) {
    FrameSlot* best = nullptr;
    for (auto& cam : cams)
      if (FrameSlot* s = cam->ring.front();
          s && (!best || s->msg.timestamp_ns < best->msg.timestamp_ns)) {
        best = s;
        *from = cam.get();
      }
    return best;
  }

  void write_gap(int64_t now) {
    int64_t total = 0;
    for (size_t c = 0; c < cams.size(); ++c) {
      gap_msg.dropped[c] = cams[c]->dropped.load(std::memory_order_relaxed);
      total += gap_msg.dropped[c];
    }
    if (total == gap_reported) return;
    gap_msg.utime = now / 1000;
    const int n = encode_checked(gap_msg, &meta_buf);
    if (n > 0 && write(kGap, meta_buf.data(), static_cast<size_t>(n), gap_msg.utime)) {
      gap_reported = total;
      log(4, "record: " + std::to_string(total) +
                 " frames left out of the recording so far (the writer could not keep up)");
    }
    last_gap_ns = now;
  }

  void run() {
    if (opt.thread_priority > 0) {
      bool raised = false;
      const std::string priority = raise_thread_priority(opt.thread_priority, &raised);
      if (log) log(raised ? 6 : 4, "record: writer thread at " + priority);
    }
    const auto period = static_cast<int64_t>(opt.flush_period_s * 1e9);
    next_flush_ns = realtime_ns() + period;
    for (;;) {
      const bool final = stopping.load(std::memory_order_acquire);
      bool did = false;
      // The events in the order of their timestamps, as LCM's tools (lcm-logplayer) expect of
      // a log: the oldest of the frame heads and the two message rings' heads first. A frame
      // still waiting for its pairing decision holds back the messages after it, unless their
      // ring is half full (a decision long in coming must not cost outputs; they then go first,
      // out of order). The outputs come after their frames (a pose is timed when the recorder
      // received it): without this the frames, written as fast as they come, would keep the
      // outputs waiting behind them, by the whole pipeline's latency on a loaded machine.
      for (;;) {
        Camera* cam = nullptr;
        FrameSlot* f = oldest_frame(&cam);
        const bool undecided =
            f != nullptr && !final && f->decision.load(std::memory_order_acquire) == kPending;
        SpscRing<MessageSlot>* ring = nullptr;
        MessageSlot* m = nullptr;
        for (SpscRing<MessageSlot>* r : {&outputs, &truths})
          if (MessageSlot* h = r->front(); h && (!m || h->utime < m->utime)) {
            m = h;
            ring = r;
          }
        if (m != nullptr && (f == nullptr || m->utime < f->msg.utime ||
                             (undecided && ring->size() * 2 >= ring->capacity()))) {
          if (write(m->channel, m->bytes.data(), m->size, m->utime))
            messages.fetch_add(1, std::memory_order_relaxed);
          ring->release();
          did = true;
          continue;
        }
        if (f == nullptr || undecided) break;
        const int32_t d = f->decision.load(std::memory_order_acquire);
        f->msg.instant_cameras = d == kPending ? frame_t::UNDECIDED : d;
        const int n = encode_checked(f->msg, &encode_buf);
        if (n > 0 && write(kFrame, encode_buf.data(), static_cast<size_t>(n), f->msg.utime))
          cam->written.fetch_add(1, std::memory_order_relaxed);
        cam->ring.release();
        did = true;
      }
      const int64_t now = realtime_ns();
      if (now >= next_flush_ns) {
        if (active.load(std::memory_order_acquire)) {
          write_gap(now);
          flush();
        }
        next_flush_ns = now + period;
      }
      if (final && !did) break;
      if (!did) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (active.load(std::memory_order_acquire)) write_gap(realtime_ns());
    if (file) {
      flush();
      file.reset();
    }
    active.store(false, std::memory_order_release);
  }

  template <class Msg>
  void queue_output(SpscRing<MessageSlot>& ring, int channel, const Msg& m, int64_t utime) {
    MessageSlot* s = ring.claim();
    if (!s) {
      messages_dropped.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const int n = m.getEncodedSize();
    if (n <= 0 || static_cast<size_t>(n) > s->bytes.size() ||
        m.encode(s->bytes.data(), 0, n) != n) {
      messages_dropped.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    s->channel = channel;
    s->utime = utime;
    s->size = static_cast<size_t>(n);
    ring.publish();
  }
};

RecordWriter::RecordWriter(const std::string& dir, const RecordOptions& options, const Rig& rig,
                           const LcmOptions& lcm, const std::string& config_yaml, Log log,
                           const std::string& config_source, const rig_t* rig_description)
    : impl_(std::make_unique<Impl>(checked(options))) {
  Impl& m = *impl_;
  m.dir = dir;
  m.rig = rig;
  m.yaml = config_yaml;
  m.source_text = config_source;
  m.log = log ? std::move(log) : [](int, const std::string&) {};
  // Set once: to_lcm leaves source_id as it is.
  m.pose_msg.source_id = lcm.source_id;
  m.health_msg.source_id = lcm.source_id;
  m.channels[Impl::kPose] = lcm.pose_channel;
  m.channels[Impl::kSpots] = lcm.spots_channel;
  m.channels[Impl::kHealth] = lcm.health_channel;
  m.channels[Impl::kTruth] = lcm.truth_channel;
  m.channels[Impl::kFrame] = kFrameChannel;
  m.channels[Impl::kConfig] = kRecordConfigChannel;
  m.channels[Impl::kGap] = kRecordGapChannel;
  m.channels[Impl::kFormat] = kRecordFormatChannel;
  m.channels[Impl::kRig] = lcm.rig_channel;
  if (rig_description) {
    m.has_rig = true;
    m.rig_msg = *rig_description;
    m.rig_msg.source_id = lcm.source_id;
    m.health_msg.version = rig_description->version;
  }

  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw RecordError(dir + ": cannot create the recording folder" +
                      (ec ? ": " + ec.message() : std::string()));
  if (!recording_files(dir).empty())
    throw RecordError(dir + ": holds a recording already (rec-*.lcmlog); record into a new folder");

  // Every buffer at its final size now: the producers only copy.
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    auto cam = std::make_unique<Impl::Camera>(static_cast<size_t>(options.queue_frames));
    const Camera& rc = rig.cameras[c];
    cam->max_bytes = static_cast<size_t>(rc.model.width) * static_cast<size_t>(rc.model.height) *
                     static_cast<size_t>(bytes_per_pixel(rc.pixel_format));
    for (size_t i = 0; i < cam->ring.capacity(); ++i) {
      frame_t& f = cam->ring.at(i)->msg;
      f.camera_id.reserve(kLcmMaxIdLength);
      f.data.reserve(cam->max_bytes);
    }
    m.cams.push_back(std::move(cam));
  }
  pose_t pose_longest{};
  pose_longest.source_id.assign(kLcmMaxSourceIdLength, 'x');
  spots_t spots_longest{};
  spots_longest.camera_id.assign(kLcmMaxIdLength, 'x');
  health_t health_longest{};
  for (int i = 0; i < health_t::MAX_CAMERAS; ++i)
    health_longest.camera_id[i].assign(kLcmMaxIdLength, 'x');
  for (int i = 0; i < health_t::MAX_STAGES; ++i)
    health_longest.stage_name[i].assign(kLcmMaxIdLength, 'x');
  health_longest.message.assign(kLcmMaxMessageLength, 'x');
  health_longest.source_id.assign(kLcmMaxSourceIdLength, 'x');
  health_longest.version.assign(kLcmMaxIdLength, 'x');
  const size_t longest =
      static_cast<size_t>(std::max({pose_longest.getEncodedSize(), spots_longest.getEncodedSize(),
                                    health_longest.getEncodedSize(), truth_t{}.getEncodedSize(),
                                    m.has_rig ? m.rig_msg.getEncodedSize() : 0}));
  for (SpscRing<MessageSlot>* ring : {&m.outputs, &m.truths})
    for (size_t i = 0; i < ring->capacity(); ++i) ring->at(i)->bytes.resize(longest);
  m.spots_msg.camera_id.reserve(kLcmMaxIdLength);
  m.health_msg.message.reserve(kLcmMaxMessageLength);
  m.gap_msg.num_cameras = static_cast<int8_t>(std::min<size_t>(rig.cameras.size(), 127));
  for (int c = 0; c < m.gap_msg.num_cameras; ++c) {
    m.gap_msg.camera_id.push_back(rig.cameras[c].id);
    m.gap_msg.dropped.push_back(0);
  }

  m.active.store(true);
  if (!m.open_file(0)) {
    std::string why;
    {
      std::lock_guard<std::mutex> lock(m.message_mutex);
      why = m.failure;
    }
    throw RecordError(dir + ": cannot record: " + why);
  }
  // The rig at the start (this thread is the outputs' only producer until the pipeline starts).
  if (m.has_rig) {
    m.rig_msg.utime = realtime_ns() / 1000;
    m.queue_output(m.outputs, Impl::kRig, m.rig_msg, m.rig_msg.utime);
  }
  m.thread = std::thread([&m] { m.run(); });
}

RecordWriter::~RecordWriter() {
  stop();
}

void RecordWriter::stop() {
  Impl& m = *impl_;
  m.stopping.store(true, std::memory_order_release);
  if (m.thread.joinable()) m.thread.join();
}

void RecordWriter::on_frame(const FrameHandle& frame, int64_t windows_instant_ns) {
  Impl& m = *impl_;
  const FrameInfo& info = frame.info();
  if (info.camera < 0 || info.camera >= static_cast<int>(m.cams.size())) return;
  if (!m.active.load(std::memory_order_acquire)) return;
  Impl::Camera& cam = *m.cams[info.camera];
  const ImageView& im = frame.image();
  const size_t row =
      static_cast<size_t>(im.width) * static_cast<size_t>(bytes_per_pixel(im.format));
  const size_t size = row * static_cast<size_t>(im.height);
  FrameSlot* s = cam.ring.claim();
  if (!s || size > cam.max_bytes || !im.valid()) {
    cam.dropped.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  frame_t& f = s->msg;
  f.utime = info.host_complete_ns / 1000;
  f.camera = info.camera;
  f.camera_id = m.rig.cameras[info.camera].id;  // within the reserved capacity
  f.timestamp_ns = info.timestamp_ns;
  f.exposure_ns = info.exposure_ns;
  f.host_complete_ns = info.host_complete_ns;
  f.frame_id = static_cast<int64_t>(info.frame_id);
  f.buffer_status = frame_t::STATUS_SUCCESS;
  f.pixel_format = im.format == PixelFormat::kMono16 ? frame_t::MONO16 : frame_t::MONO8;
  f.width = im.width;
  f.height = im.height;
  f.stride = static_cast<int32_t>(row);
  f.windows_instant_ns = windows_instant_ns;
  f.instant_cameras = frame_t::UNDECIDED;
  f.time_source = static_cast<int8_t>(info.time);
  f.time_sigma_us = static_cast<float>(info.time_sigma_ns * 1e-3);
  f.data_size = static_cast<int32_t>(size);
  f.data.resize(size);  // within capacity: no allocation
  for (int y = 0; y < im.height; ++y) std::memcpy(f.data.data() + row * y, im.row(y), row);
  f.checksum = 0;
  s->decision.store(kPending, std::memory_order_relaxed);
  cam.ring.publish();
}

void RecordWriter::on_paired(int camera, int64_t timestamp_ns, uint32_t instant_cameras) {
  Impl& m = *impl_;
  if (camera < 0 || camera >= static_cast<int>(m.cams.size())) return;
  Impl::Camera& cam = *m.cams[camera];
  // The slots after `decide` are this camera's recorded frames in order; one left out of the
  // recording has no slot, and the writer takes no slot before its decision.
  while (cam.decide < cam.ring.head()) {
    FrameSlot* s = cam.ring.at(cam.decide);
    if (s->msg.timestamp_ns > timestamp_ns) return;
    ++cam.decide;
    if (s->msg.timestamp_ns == timestamp_ns) {
      s->decision.store(static_cast<int32_t>(instant_cameras), std::memory_order_release);
      return;
    }
    s->decision.store(frame_t::UNDECIDED, std::memory_order_release);
  }
}

void RecordWriter::health(RecordingHealth* out) const {
  const Impl& m = *impl_;
  out->active = m.active.load(std::memory_order_acquire);
  out->failed = m.failed.load(std::memory_order_acquire);
  out->bytes = m.bytes.load(std::memory_order_relaxed);
  out->dropped_frames = 0;
  for (const auto& cam : m.cams)
    out->dropped_frames += cam->dropped.load(std::memory_order_relaxed);
  std::lock_guard<std::mutex> lock(m.message_mutex);
  out->message = m.failure;
}

void RecordWriter::on_pose(const PoseOutput& pose) {
  Impl& m = *impl_;
  if (!m.active.load(std::memory_order_acquire)) return;
  const int64_t now = realtime_ns();
  to_lcm(pose, m.rig, now, &m.pose_msg);
  m.queue_output(m.outputs, Impl::kPose, m.pose_msg, now / 1000);
  for (size_t c = 0; c < pose.cameras.size() && c < m.rig.cameras.size(); ++c) {
    if (!pose.cameras[c].present) continue;
    to_lcm(pose.cameras[c], pose.seq, pose.t_ns, m.rig.cameras[c].id, &m.spots_msg);
    m.queue_output(m.outputs, Impl::kSpots, m.spots_msg, now / 1000);
  }
}

void RecordWriter::on_health(const HealthSnapshot& health) {
  Impl& m = *impl_;
  if (!m.active.load(std::memory_order_acquire)) return;
  if (m.has_rig) {
    m.rig_msg.utime = health.t_ns / 1000;
    m.queue_output(m.outputs, Impl::kRig, m.rig_msg, m.rig_msg.utime);
  }
  to_lcm(health, &m.health_msg);
  m.queue_output(m.outputs, Impl::kHealth, m.health_msg, health.t_ns / 1000);
}

void RecordWriter::on_truth(const uint8_t* data, size_t size, int64_t utime) {
  Impl& m = *impl_;
  if (!m.active.load(std::memory_order_acquire)) return;
  MessageSlot* s = m.truths.claim();
  if (!s || size > s->bytes.size()) {
    m.messages_dropped.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  std::memcpy(s->bytes.data(), data, size);
  s->channel = Impl::kTruth;
  s->utime = utime;
  s->size = size;
  m.truths.publish();
}

RecordWriter::Stats RecordWriter::stats() const {
  const Impl& m = *impl_;
  Stats s;
  for (const auto& cam : m.cams) {
    s.frames.push_back(cam->written.load(std::memory_order_relaxed));
    s.dropped.push_back(cam->dropped.load(std::memory_order_relaxed));
  }
  s.messages = m.messages.load(std::memory_order_relaxed);
  s.messages_dropped = m.messages_dropped.load(std::memory_order_relaxed);
  s.bytes = m.bytes.load(std::memory_order_relaxed);
  s.files = m.files.load(std::memory_order_relaxed);
  s.failed = m.failed.load(std::memory_order_acquire);
  return s;
}

const std::string& RecordWriter::dir() const {
  return impl_->dir;
}

}  // namespace planepose
