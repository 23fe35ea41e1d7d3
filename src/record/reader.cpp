// Reading recordings: the event-log format by hand (lcm::LogFile stops at the first damage and
// cannot resynchronise), the recording's own messages decoded and checked by their checksum.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>

#include "planepose/frame_v1_t.hpp"
#include "planepose/record.hpp"

namespace planepose {

namespace {

uint32_t be32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) << 24 | static_cast<uint32_t>(p[1]) << 16 |
         static_cast<uint32_t>(p[2]) << 8 | static_cast<uint32_t>(p[3]);
}
uint64_t be64(const uint8_t* p) {
  return static_cast<uint64_t>(be32(p)) << 32 | be32(p + 4);
}

// Channel names as LCM and lcm-logger write them: printable ASCII.
bool plausible_channel(const uint8_t* p, size_t n) {
  if (n == 0 || n > kLogMaxChannel) return false;
  for (size_t i = 0; i < n; ++i)
    if (p[i] < 0x21 || p[i] > 0x7e) return false;
  return true;
}

// One of the recording's own messages whose checksum was found right (checksum_ok): decodes
// exactly `size` bytes. The checksum comes first: lcm-gen's decoders size their arrays from the
// (maybe damaged) length fields before they check them against the buffer (a negative or huge
// count would throw or allocate gigabytes).
template <class Msg>
bool decode_checked(bool checksum_ok, const uint8_t* data, uint32_t size, Msg* msg) {
  if (!checksum_ok) return false;
  try {
    return msg->decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
  } catch (const std::exception&) {
    return false;  // a forged checksum over absurd lengths
  }
}

}  // namespace

uint64_t record_checksum(ChecksumKind kind, const uint8_t* data, size_t size) {
  return kind == ChecksumKind::kXxh3 ? XXH3_64bits(data, size) : legacy_record_checksum(data, size);
}

uint64_t legacy_record_checksum(const uint8_t* data, size_t size) {
  // Word-wise multiply-xorshift in four independent lanes (the multiplies overlap: ~5 GB/s on
  // one core, beside a frame's 1.3 MB at 100 Hz); the lanes, the tail bytes and the length
  // are mixed in last.
  constexpr uint64_t k = 0x9E3779B97F4A7C15ull;
  uint64_t h[4] = {0x243F6A8885A308D3ull ^ size, 0x13198A2E03707344ull, 0xA4093822299F31D0ull,
                   0x082EFA98EC4E6C89ull};
  size_t i = 0;
  for (; i + 32 <= size; i += 32)
    for (int l = 0; l < 4; ++l) {
      uint64_t w;
      std::memcpy(&w, data + i + 8 * l, 8);
      h[l] = (h[l] ^ w) * k;
      h[l] ^= h[l] >> 29;
    }
  for (; i + 8 <= size; i += 8) {
    uint64_t w;
    std::memcpy(&w, data + i, 8);
    h[0] = (h[0] ^ w) * k;
    h[0] ^= h[0] >> 29;
  }
  uint64_t tail = 0;
  for (size_t j = 0; i + j < size; ++j) tail |= static_cast<uint64_t>(data[i + j]) << (8 * j);
  uint64_t out = h[0];
  for (int l = 1; l < 4; ++l) {
    out = (out ^ h[l]) * k;
    out ^= out >> 29;
  }
  out = (out ^ tail) * k;
  out ^= out >> 32;
  return out;
}

const char* to_string(ReplayProblem::Kind k) {
  switch (k) {
    case ReplayProblem::Kind::kTruncated:
      return "truncated";
    case ReplayProblem::Kind::kCorrupted:
      return "corrupted";
    case ReplayProblem::Kind::kUnknownChannel:
      return "unknown channel";
    case ReplayProblem::Kind::kBadFrame:
      return "bad frame";
    case ReplayProblem::Kind::kMissingFile:
      return "missing or unreadable image";
    case ReplayProblem::Kind::kUnsupported:
      return "unsupported file";
  }
  return "?";
}

std::string ReplayProblem::message() const {
  std::ostringstream s;
  s << file;
  if (offset >= 0)
    s << ": byte " << offset;
  else if (line > 0)
    s << ":" << line;
  s << ": " << what;
  return s.str();
}

std::string problem_summary(const std::vector<ReplayProblem>& problems) {
  std::map<ReplayProblem::Kind, int64_t> n;
  for (const ReplayProblem& p : problems) ++n[p.kind];
  std::string out;
  for (const auto& [kind, count] : n)
    out += (out.empty() ? "" : ", ") + std::to_string(count) + " " + to_string(kind);
  return out;
}

// --- EventLogReader ---

EventLogReader::EventLogReader(const std::string& path) : name_(path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw RecordError(path + ": cannot open the recording: " + std::strerror(errno));
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw RecordError(path + ": cannot read the recording: not a regular file");
  }
  size_ = static_cast<size_t>(st.st_size);
  if (size_ > 0) {
    void* p = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      const int e = errno;
      ::close(fd);
      throw RecordError(path + ": cannot map the recording: " + std::strerror(e));
    }
    madvise(p, size_, MADV_SEQUENTIAL);
    data_ = static_cast<const uint8_t*>(p);
    mapped_ = true;
  }
  ::close(fd);
}

EventLogReader::EventLogReader(const uint8_t* data, size_t size, std::string name)
    : name_(std::move(name)), data_(data), size_(size) {}

EventLogReader::~EventLogReader() {
  if (mapped_) munmap(const_cast<uint8_t*>(data_), size_);
}

bool EventLogReader::header_at(size_t pos, LogEventView* ev) const {
  if (size_ - pos < kLogHeaderBytes) return false;
  const uint8_t* h = data_ + pos;
  if (be32(h) != kLogSyncWord) return false;
  const uint32_t clen = be32(h + 20), dlen = be32(h + 24);
  if (clen == 0 || clen > kLogMaxChannel) return false;
  ev->eventnum = static_cast<int64_t>(be64(h + 4));
  ev->timestamp_us = static_cast<int64_t>(be64(h + 12));
  ev->size = dlen;
  ev->offset = static_cast<int64_t>(pos);
  return true;
}

size_t EventLogReader::find_sync(size_t from) const {
  static const uint8_t sync[4] = {0xED, 0xA1, 0xDA, 0x01};
  for (size_t p = from; p + 4 <= size_;) {
    const void* hit = std::memchr(data_ + p, sync[0], size_ - p - 3);
    if (!hit) break;
    p = static_cast<size_t>(static_cast<const uint8_t*>(hit) - data_);
    if (std::memcmp(data_ + p, sync, 4) == 0) {
      // A plausible header: a channel name of printable characters and data within the file.
      LogEventView ev;
      if (header_at(p, &ev) && size_ - p - kLogHeaderBytes >= be32(data_ + p + 20) &&
          plausible_channel(data_ + p + kLogHeaderBytes, be32(data_ + p + 20)))
        return p;
    }
    ++p;
  }
  return size_;
}

bool EventLogReader::next(LogEventView* ev, std::vector<ReplayProblem>* problems) {
  while (pos_ < size_) {
    const size_t at = pos_;
    auto report = [&](ReplayProblem::Kind kind, const std::string& what) {
      if (problems) problems->push_back({kind, name_, static_cast<int64_t>(at), 0, what});
    };
    if (size_ - at < kLogHeaderBytes) {
      report(ReplayProblem::Kind::kTruncated, "the file ends inside an event header (" +
                                                  std::to_string(size_ - at) + " of 28 bytes)");
      pos_ = size_;
      return false;
    }
    if (!header_at(at, ev)) {
      const size_t next = find_sync(at + 1);
      report(ReplayProblem::Kind::kCorrupted,
             (be32(data_ + at) != kLogSyncWord ? std::string("no sync word 0xEDA1DA01")
                                               : std::string("a damaged event header")) +
                 "; skipped " + std::to_string(next - at) + " bytes to " +
                 (next < size_ ? "the next event at byte " + std::to_string(next)
                               : std::string("the end of the file")));
      pos_ = next;
      continue;
    }
    const uint32_t clen = be32(data_ + at + 20);
    const size_t need = kLogHeaderBytes + clen + static_cast<size_t>(ev->size);
    if (need > size_ - at) {
      // Truncated, or a damaged length: whatever follows is looked for.
      const size_t next = find_sync(at + 1);
      report(next < size_ ? ReplayProblem::Kind::kCorrupted : ReplayProblem::Kind::kTruncated,
             "an event of " + std::to_string(need) + " bytes, but the file ends after " +
                 std::to_string(size_ - at) +
                 (next < size_ ? "; resynchronised at byte " + std::to_string(next) : ""));
      pos_ = next;
      continue;
    }
    const uint8_t* ch = data_ + at + kLogHeaderBytes;
    if (!plausible_channel(ch, clen)) {
      const size_t next = find_sync(at + 1);
      report(ReplayProblem::Kind::kCorrupted,
             "a channel name that is not printable text; skipped to " +
                 (next < size_ ? "byte " + std::to_string(next) : std::string("the end")));
      pos_ = next;
      continue;
    }
    ev->channel.assign(reinterpret_cast<const char*>(ch), clen);
    ev->data = ch + clen;
    last_ = at;
    pos_ = at + need;
    return true;
  }
  return false;
}

void EventLogReader::reject_last() {
  pos_ = find_sync(last_ + 1);
}

// --- RecordingReader ---

std::vector<std::string> recorded_channels(const LcmOptions& lcm) {
  return {lcm.pose_channel, lcm.spots_channel, lcm.health_channel, lcm.truth_channel,
          lcm.rig_channel};
}

std::vector<std::string> recording_files(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return {path};
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(path, ec))
    if (e.is_regular_file(ec) && e.path().extension() == ".lcmlog")
      files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

RecordingReader::RecordingReader(const std::string& path, std::vector<std::string> known_channels)
    : known_(std::move(known_channels)) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw RecordError(path + ": no such recording (file or folder)");
  files_ = recording_files(path);
  if (files_.empty())
    throw RecordError(path + ": a folder without recording files (*.lcmlog) or frames.csv");
  for (const std::string& f : files_) total_bytes_ += static_cast<int64_t>(fs::file_size(f, ec));
}

RecordingReader::RecordingReader(const uint8_t* data, size_t size, std::string name,
                                 std::vector<std::string> known_channels)
    : files_{std::move(name)},
      known_(std::move(known_channels)),
      mem_(data),
      mem_size_(size),
      total_bytes_(static_cast<int64_t>(size)) {}

struct RecordingReader::LegacyFrame {
  frame_v1_t msg;
};

RecordingReader::~RecordingReader() = default;

namespace {

// A frame of a recording made before frames carried their time's quality, as frame_t (its data
// swapped over, both keep their capacity): the quality unknown.
void from_legacy(frame_v1_t& old, frame_t* f) {
  f->utime = old.utime;
  f->camera = old.camera;
  f->camera_id.swap(old.camera_id);
  f->timestamp_ns = old.timestamp_ns;
  f->exposure_ns = old.exposure_ns;
  f->host_complete_ns = old.host_complete_ns;
  f->frame_id = old.frame_id;
  f->buffer_status = old.buffer_status;
  f->pixel_format = old.pixel_format;
  f->width = old.width;
  f->height = old.height;
  f->stride = old.stride;
  f->windows_instant_ns = old.windows_instant_ns;
  f->instant_cameras = old.instant_cameras;
  f->time_source = 0;  // pose_t::TIME_UNKNOWN
  f->time_sigma_us = 0.0f;
  f->data_size = old.data_size;
  f->data.swap(old.data);
  f->checksum = old.checksum;
}

}  // namespace

bool RecordingReader::open_next() {
  if (log_) {
    done_bytes_ += log_->size();
    log_.reset();
  }
  if (file_ >= files_.size()) return false;
  const std::string& f = files_[file_++];
  checksum_kind_ = -1;
  if (mem_)
    log_ = std::make_unique<EventLogReader>(mem_, mem_size_, f);
  else
    log_ = std::make_unique<EventLogReader>(f);
  return true;
}

ChecksumKind RecordingReader::checksum_kind() const {
  return checksum_kind_ < 0 ? ChecksumKind::kLegacy : static_cast<ChecksumKind>(checksum_kind_);
}

// The checksum in the last 8 bytes: XXH3-64 for the format event itself; for the others the
// kind the file's format event told. A file that told none was written before (legacy), or its
// format event was lost to damage: either kind is then taken, so that damage there costs only
// that event (one chance in 2^63 instead of 2^64 that a damaged event passes).
bool RecordingReader::checksum_ok(const uint8_t* data, uint32_t size, bool format_event) const {
  if (size < 16) return false;
  const uint64_t sum = be64(data + size - 8);
  const size_t n = size - 8;
  if (format_event) return record_checksum(ChecksumKind::kXxh3, data, n) == sum;
  if (checksum_kind_ >= 0)
    return record_checksum(static_cast<ChecksumKind>(checksum_kind_), data, n) == sum;
  return legacy_record_checksum(data, n) == sum ||
         record_checksum(ChecksumKind::kXxh3, data, n) == sum;
}

int64_t RecordingReader::bytes_done() const {
  return done_bytes_ + (log_ ? log_->position() : 0);
}

RecordingReader::Item RecordingReader::next() {
  for (;;) {
    if (!log_ && !open_next()) return Item::kEnd;
    if (!log_->next(&event_, &problems_)) {
      if (!open_next()) return Item::kEnd;
      continue;
    }
    auto bad = [&](ReplayProblem::Kind kind, const std::string& what) {
      problems_.push_back({kind, log_->name(), event_.offset, 0, what});
    };
    const auto ok = [&](bool format_event) {
      return checksum_ok(event_.data, event_.size, format_event);
    };
    if (event_.channel == kRecordFormatChannel) {
      if (!decode_checked(ok(true), event_.data, event_.size, &format_)) {
        bad(ReplayProblem::Kind::kCorrupted,
            "a damaged format event; skipped (the file's events are taken in either known "
            "checksum kind)");
        log_->reject_last();
        continue;
      }
      const int kind = format_.checksum_kind;
      if (kind != record_format_t::CHECKSUM_LEGACY && kind != record_format_t::CHECKSUM_XXH3_64) {
        bad(ReplayProblem::Kind::kUnsupported,
            "the file's events carry checksum kind " + std::to_string(kind) +
                ", which this planepose does not know (0: its own legacy hash, 1: XXH3-64; a "
                "newer planepose wrote the file?); skipped the rest of the file");
        if (!open_next()) return Item::kEnd;
        continue;
      }
      checksum_kind_ = kind;
      continue;
    }
    if (event_.channel == kFrameChannel) {
      const bool sum_ok = ok(false);
      if (decode_checked(sum_ok, event_.data, event_.size, &frame_)) return Item::kFrame;
      if (!legacy_) legacy_ = std::make_unique<LegacyFrame>();
      if (decode_checked(sum_ok, event_.data, event_.size, &legacy_->msg)) {
        from_legacy(legacy_->msg, &frame_);
        return Item::kFrame;
      }
      bad(ReplayProblem::Kind::kCorrupted,
          "a frame event (" + std::to_string(event_.size) +
              " bytes) that does not decode as frame_t or fails its checksum; skipped");
      log_->reject_last();
      continue;
    }
    if (event_.channel == kRecordConfigChannel) {
      if (decode_checked(ok(false), event_.data, event_.size, &config_)) return Item::kConfig;
      bad(ReplayProblem::Kind::kCorrupted, "a damaged configuration event; skipped");
      log_->reject_last();
      continue;
    }
    if (event_.channel == kRecordGapChannel) {
      if (decode_checked(ok(false), event_.data, event_.size, &gap_)) return Item::kGap;
      bad(ReplayProblem::Kind::kCorrupted, "a damaged gap event; skipped");
      log_->reject_last();
      continue;
    }
    if (std::find(known_.begin(), known_.end(), event_.channel) != known_.end())
      return Item::kMessage;
    bad(ReplayProblem::Kind::kUnknownChannel, "an event of the unknown channel '" + event_.channel +
                                                  "' (" + std::to_string(event_.size) +
                                                  " bytes); skipped");
  }
}

std::vector<std::pair<std::string, int64_t>> RecordingReader::channel_counts(
    const std::string& path) {
  std::map<std::string, int64_t> n;
  for (const std::string& f : recording_files(path)) {
    EventLogReader log(f);
    LogEventView ev;
    while (log.next(&ev, nullptr)) ++n[ev.channel];
  }
  return {n.begin(), n.end()};
}

}  // namespace planepose
