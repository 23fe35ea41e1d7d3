// A plain Aravis client for the simulated-camera tests: connects to a camera by address, grabs
// until told to stop, and records each complete frame's timestamp and a 128-bit digest of its
// bytes (plus full copies of a few), so that the test can compare every frame with a re-render.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace planepose::testing {

struct Digest {
  uint64_t a = 0, b = 0;
  bool operator==(const Digest&) const = default;
};
// Two independent 64-bit lanes over the bytes; equal digests of two frames mean equal bytes for
// every purpose of these tests (the data are not adversarial).
Digest digest(const uint8_t* data, size_t size);

struct GrabbedFrame {
  int64_t timestamp_ns = 0;
  uint64_t frame_id = 0;
  Digest digest;
  std::vector<uint8_t> bytes;  // full copy for the first GrabOptions::keep frames only
};

struct GrabOptions {
  std::string address;
  bool packet_socket = false;  // false: ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED
  int packet_size = 8000;
  int buffers = 64;
  int keep = 0;         // full copies of the first `keep` frames
  bool digests = true;  // false: count frames only (the CPU measurement's client)
  // While grabbing, another thread latches the camera's clock at these CLOCK_REALTIME instants
  // (as the daemon's time_source latch does; one that comes while the previous latch is still
  // going on is sent right after it) and records each latch (GrabResult::latches).
  std::vector<int64_t> latch_at_ns;
  // GenICam settings, in order: NAME=VALUE sets a feature from its string (an enumeration
  // entry, a number), NAME alone executes the command. `before` before AcquisitionStart; each
  // of `steps` once CLOCK_REALTIME passes its time (between two frames of the grab loop).
  struct Step {
    int64_t at_ns = 0;
    std::string name, value;
  };
  std::vector<Step> before, steps;
};

// One latch of the camera's timestamp counter: the host time around the write of the latch bit
// (sent; the write's acknowledgement came back at acked), when the bit was seen cleared (0 when
// not within 1 s of the acknowledgement) and the latched value in ns of the camera's clock.
struct GrabLatch {
  int64_t sent_ns = 0, acked_ns = 0, answered_ns = 0;
  int64_t camera_ns = 0;
  std::string error;  // the write or a read failed
};

struct GrabResult {
  std::string error;                 // empty when the camera could be opened and streamed
  std::vector<GrabbedFrame> frames;  // ARV_BUFFER_STATUS_SUCCESS only, in arrival order
  int64_t started_ns = 0;            // CLOCK_REALTIME after AcquisitionStart
  uint64_t completed = 0, failures = 0, underruns = 0;  // arv_stream_get_statistics
  uint64_t resent = 0, missing_packets = 0;             // arv_gv_stream_get_statistics
  std::vector<GrabLatch> latches;                       // GrabOptions::latch_at_ns
  std::vector<int64_t> steps_done_ns;                   // when each step was applied
  // AF_PACKET sockets of this netns while streaming, beyond those open before the grab
  int packet_sockets_seen = -1;
};

// Opens the camera, sets `started` when acquisition runs, grabs until CLOCK_REALTIME passes
// `stop_at_ns` (read while grabbing, so the caller may set it later), then closes everything.
GrabResult grab(const GrabOptions& options, std::atomic<bool>* started,
                const std::atomic<int64_t>* stop_at_ns);

// True when a camera answers at the address (opens and closes it through Aravis; Aravis
// retries for ~2.5 s before it gives up).
bool camera_answers(const std::string& address, std::string* error);

// True when a GVCP READREG command to address:3956 is acknowledged within timeout_ms: the
// quick probe of "does anything answer there".
bool gvcp_answers(const std::string& address, int timeout_ms);

int64_t realtime_ns();

}  // namespace planepose::testing
