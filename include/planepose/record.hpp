// Recording and replay (issue 6, docs/formats.md "The recording"): LCM event logs holding how the
// file is checked (record_format_t, first event of every file), the effective configuration
// (record_config_t, next), the raw frames (frame_t), gaps
// (record_gap_t) and the outputs (pose_t, spots_t, health_t, truth_t on their channels), written
// by a bounded writer on its own thread that never blocks the pose path; and the sources that
// replay a recording, an image folder or a spots-only log through the same pipeline.
//
// Determinism: where the live pipeline's decisions depended on timing (which tracking windows a
// detection tried, which frames pairing put together or dropped as late), the recording keeps
// them with each frame and a replay hands them back (FrameInfo::replay_*), so that replaying a
// live recording gives the live poses exactly, at any speed.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "planepose/frame_t.hpp"
#include "planepose/imageio.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/record_config_t.hpp"
#include "planepose/record_format_t.hpp"
#include "planepose/record_gap_t.hpp"
#include "planepose/rig.hpp"

namespace planepose {

// Recording (`planepose run --record DIR`, record.hpp): the writer's budget and pace.
struct RecordOptions {
  int64_t max_bytes = 0;                   // all files of a recording together; 0: no limit
  int64_t min_free_bytes = 1'073'741'824;  // free space the recording leaves on the disk
  int64_t rotate_bytes = 1'073'741'824;    // a new file once the current one is this big
  int queue_frames = 32;                   // frame buffers per camera in the writer's queue
  int queue_messages = 1024;               // outputs (poses, spots, health) waiting
  double flush_period_s = 0.5;             // written data reaches the kernel this often
  // SCHED_RR priority of the writer thread (nice -10 where not permitted; 0: left alone): a
  // recording written at ~260 MB/s keeps up on a machine kept busy by ordinary processes,
  // below the stage threads (pipeline.thread_priority), whose poses come first.
  int thread_priority = 4;
  std::string check() const;
};

// The `record` section of the config (options.hpp).
const OptionSection<RecordOptions>& record_options_section();

// Channels of a recording besides LcmOptions' pose, spots, health and truth channels.
inline constexpr const char* kFrameChannel = "PLANEPOSE_FRAME";
inline constexpr const char* kRecordConfigChannel = "PLANEPOSE_RECORD_CONFIG";
inline constexpr const char* kRecordGapChannel = "PLANEPOSE_RECORD_GAP";
inline constexpr const char* kRecordFormatChannel = "PLANEPOSE_RECORD_FORMAT";
inline constexpr uint32_t kLogSyncWord = 0xEDA1DA01;
inline constexpr size_t kLogHeaderBytes = 28;
inline constexpr size_t kLogMaxChannel = 256;  // lcm-logger's limit on channel names

// How the `checksum` field of the recording's own messages (frame_t, record_*_t: their last 8
// bytes) hashes the encoded message before it; a file tells it in its record_format_t event.
enum class ChecksumKind : int8_t {
  kLegacy = record_format_t::CHECKSUM_LEGACY,  // files without a format event (written before)
  kXxh3 = record_format_t::CHECKSUM_XXH3_64,   // what the writer writes
};
uint64_t record_checksum(ChecksumKind kind, const uint8_t* data, size_t size);
// planepose's own 4-lane hash, kept to read the recordings written before XXH3-64.
uint64_t legacy_record_checksum(const uint8_t* data, size_t size);

// A recording, an image folder or a replay option that cannot be used at all (start-up).
class RecordError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Something a replay skipped: what() names the file and the byte offset (or the CSV line).
struct ReplayProblem {
  enum class Kind : int8_t {
    kTruncated,       // a file ends inside an event
    kCorrupted,       // no sync word where an event should start, a bad header or checksum
    kUnknownChannel,  // an event of a channel (or type) the replay does not know
    kBadFrame,        // a frame of the wrong camera, size or format
    kMissingFile,     // an image folder's image missing or unreadable
    kUnsupported,     // a file whose checksum kind this planepose does not know (rest skipped)
  };
  Kind kind = Kind::kCorrupted;
  std::string file;
  int64_t offset = -1;  // byte offset in `file`; -1 when `line` says where
  int line = 0;         // row of frames.csv
  std::string what;
  std::string message() const;  // "FILE: byte N: what" / "FILE:LINE: what"
};
const char* to_string(ReplayProblem::Kind k);
// One line per kind with its count ("2 corrupted events, 1 truncated file"), "" when none.
std::string problem_summary(const std::vector<ReplayProblem>& problems);

// --- the event log, read robustly ---

struct LogEventView {
  int64_t eventnum = 0;
  int64_t timestamp_us = 0;
  std::string channel;
  const uint8_t* data = nullptr;
  uint32_t size = 0;
  int64_t offset = 0;  // of the event's header in its file
};

// Reads the LCM event-log format (28-byte header: sync word, event number, timestamp, channel
// length, data length, big-endian; then channel and data) from memory or a file (mapped),
// resynchronising on the sync word after damage. lcm::LogFile cannot resynchronise; this can.
class EventLogReader {
 public:
  // Maps `path` read-only; throws RecordError when it cannot be opened.
  explicit EventLogReader(const std::string& path);
  // Reads from caller-owned memory (`name` stands for the file in problems): the fuzzer.
  EventLogReader(const uint8_t* data, size_t size, std::string name);
  ~EventLogReader();
  EventLogReader(const EventLogReader&) = delete;
  EventLogReader& operator=(const EventLogReader&) = delete;

  // The next event whose header is sound and whose data lies within the file; damage on the way
  // is skipped to the next plausible header and reported. False at the end.
  bool next(LogEventView* event, std::vector<ReplayProblem>* problems);
  // The event last returned turned out damaged (bad payload): looks for the next event from
  // its second byte on (its lengths may be what was damaged) instead of after its data.
  void reject_last();
  const std::string& name() const { return name_; }
  int64_t size() const { return static_cast<int64_t>(size_); }
  int64_t position() const { return static_cast<int64_t>(pos_); }

 private:
  bool header_at(size_t pos, LogEventView* ev) const;
  size_t find_sync(size_t from) const;
  std::string name_;
  const uint8_t* data_ = nullptr;
  size_t size_ = 0, pos_ = 0, last_ = 0;
  bool mapped_ = false;
};

// The events of a recording (one file, or a folder of rotated files in name order), decoded
// and checked: frames, configuration, gaps, and the other channels' events as they are.
class RecordingReader {
 public:
  enum class Item { kEnd, kFrame, kConfig, kGap, kMessage };
  // PATH: a file, or a folder of *.lcmlog files. Throws RecordError when there is nothing to
  // read there. `known_channels`: the channels of kMessage items (others are problems).
  RecordingReader(const std::string& path, std::vector<std::string> known_channels);
  // From memory (the fuzzer).
  RecordingReader(const uint8_t* data, size_t size, std::string name,
                  std::vector<std::string> known_channels);
  ~RecordingReader();

  Item next();
  const frame_t& frame() const { return frame_; }
  frame_t& frame() { return frame_; }  // its data may be swapped out
  const record_config_t& config() const { return config_; }
  const record_gap_t& gap() const { return gap_; }
  const LogEventView& event() const { return event_; }
  const std::vector<ReplayProblem>& problems() const { return problems_; }
  const std::vector<std::string>& files() const { return files_; }
  std::string file() const { return log_ ? log_->name() : std::string(); }  // of the last item
  // The kind the last item's file told in its format event; kLegacy where it told none.
  ChecksumKind checksum_kind() const;
  int64_t total_bytes() const { return total_bytes_; }
  int64_t bytes_done() const;  // of total_bytes, for progress
  // Channel -> events, over every file's headers (no checks, no decoding): what the log holds.
  static std::vector<std::pair<std::string, int64_t>> channel_counts(const std::string& path);

 private:
  bool open_next();
  bool checksum_ok(const uint8_t* data, uint32_t size, bool format_event) const;
  std::vector<std::string> files_;
  std::vector<std::string> known_;
  size_t file_ = 0;
  std::unique_ptr<EventLogReader> log_;
  const uint8_t* mem_ = nullptr;
  size_t mem_size_ = 0;
  int64_t total_bytes_ = 0, done_bytes_ = 0;
  LogEventView event_;
  int checksum_kind_ = -1;  // the file's, from its format event; -1: not told (yet)
  record_format_t format_;
  frame_t frame_;
  struct LegacyFrame;  // frame_t of older recordings (reader.cpp)
  std::unique_ptr<LegacyFrame> legacy_;
  record_config_t config_;
  record_gap_t gap_;
  std::vector<ReplayProblem> problems_;
};

// The files of a recording folder in order (rec-000000.lcmlog, ...); PATH itself when a file.
std::vector<std::string> recording_files(const std::string& path);
// The channels of a recording's message events under `lcm`: the poses, spots, health, truth and
// the rig (the known_channels a RecordingReader of a daemon's recording takes).
std::vector<std::string> recorded_channels(const LcmOptions& lcm);

// --- recording ---

// The pose as a pose CSV row (imageio.hpp): status, reason name, Euler angles, and the sigma
// columns from the covariance where the pose has one (study.hpp error_variances), else empty.
PoseRecord pose_record(const PoseOutput& pose);

// Writes a recording into DIR: rec-000000.lcmlog, rec-000001.lcmlog, ... (rotation by
// options.rotate_bytes), each starting with its format event and the configuration. A FrameRecorder
// for the pipeline (frames and their pairing) and a PoseSink for the outputs (chain it beside the
// LCM publisher); truth from another thread through on_truth(). Every buffer is allocated at
// construction: the producers copy into preallocated slots and never block; a frame that finds
// its camera's slots all taken is left out and counted. Disk full, a write error, max_bytes or
// min_free_bytes stop the recording (a log line, health `failed`), not the caller.
class RecordWriter final : public FrameRecorder, public PoseSink {
 public:
  using Log = std::function<void(int level, const std::string& line)>;  // syslog levels
  struct Stats {
    std::vector<int64_t> frames;   // written, per camera
    std::vector<int64_t> dropped;  // left out (queue full), per camera
    int64_t messages = 0;          // output events written
    int64_t messages_dropped = 0;  // outputs left out (their queue full)
    int64_t bytes = 0;
    int files = 0;
    bool failed = false;
  };

  // Throws RecordError at start-up when DIR cannot be created, already holds a recording, or
  // its first file cannot be written. Starts the writer thread. config_yaml: the effective
  // configuration; config_source: the file it was loaded from, as text (may be empty);
  // rig_description (rig_message), when given, is recorded at the start and before every
  // health event, and its version goes into every health_t.
  RecordWriter(const std::string& dir, const RecordOptions& options, const Rig& rig,
               const LcmOptions& lcm, const std::string& config_yaml, Log log,
               const std::string& config_source = "", const rig_t* rig_description = nullptr);
  ~RecordWriter() override;  // stop()
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;

  // Writes everything queued (call after the pipeline has stopped), flushes, closes.
  void stop();

  void on_frame(const FrameHandle& frame, int64_t windows_instant_ns) override;
  void on_paired(int camera, int64_t timestamp_ns, uint32_t instant_cameras) override;
  void health(RecordingHealth* out) const override;
  void on_pose(const PoseOutput& pose) override;
  void on_health(const HealthSnapshot& health) override;
  // An encoded truth_t (any one thread, e.g. an LCM subscriber's).
  void on_truth(const uint8_t* data, size_t size, int64_t utime);

  Stats stats() const;
  const std::string& dir() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// --- replay ---

// A --from / --to bound: a camera timestamp (ns) or seconds from the first frame.
struct ReplayBound {
  bool set = false;
  bool relative = false;  // seconds from the first frame's timestamp
  double seconds = 0;
  int64_t timestamp_ns = 0;
  // "1765000000123456789" (13 digits or more: a timestamp in ns) or "2.5" / "2.5s" (seconds
  // from the start); throws RecordError naming `option` otherwise.
  static ReplayBound parse(const std::string& text, const std::string& option);
};

struct ReplayOptions {
  double speed = 0;  // 0: as fast as the pipeline goes; 1: real time; else that factor
  ReplayBound from, to;
  int buffers = 8;  // frames lent out per camera
  std::string check() const;
};

// Replays PATH through the pipeline: a recording (file or folder), an image folder (frames.csv)
// or a log with only spots (spots_t, e.g. lcm-logger's): its detections go to the solve stage
// directly. Not real-time at any speed (pairing waits for its frames), so that the poses do not
// depend on the machine's load; frames of a recording carry the live run's decisions.
// Problems (damage, frames that do not fit the rig, missing images) are skipped, reported
// through `log` as they are found and kept for problems().
class ReplaySource final : public FrameSource {
 public:
  enum class Kind { kRecording, kImageFolder, kSpots };
  using Log = std::function<void(int level, const std::string& line)>;
  // Throws RecordError (or ImageIoError for a malformed frames.csv) at start-up.
  ReplaySource(const std::string& path, const Rig& rig, const LcmOptions& lcm,
               const ReplayOptions& options, Log log);
  ~ReplaySource() override;
  ReplaySource(const ReplaySource&) = delete;
  ReplaySource& operator=(const ReplaySource&) = delete;

  Kind kind() const;
  // The configuration of the recording's first config event, as its file was written (else
  // the effective YAML); empty when there is none.
  static std::string recorded_config(const std::string& path);
  // Called on the replay thread for every truth_t event (encoded), e.g. to republish it.
  void set_truth_handler(std::function<void(const uint8_t*, size_t, int64_t utime)> handler);

  int camera_count() const override;
  void start(FrameSink* sink) override;
  void stop() override;
  void health(std::vector<CameraHealth>* out) const override;
  bool finished() const override;
  // An image folder's frames go in timestamp order; a recording's in the order they were
  // recorded, which is not (its pairing record says which cameras an instant has instead).
  int64_t delivered_before_ns() const override;
  bool realtime() const override { return false; }

  struct Progress {
    int64_t frames = 0;     // delivered
    double fraction = 0;    // of the input read, 0..1
    double position_s = 0;  // camera time since the first frame
  };
  Progress progress() const;                    // any thread
  std::vector<ReplayProblem> problems() const;  // any thread

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace planepose
