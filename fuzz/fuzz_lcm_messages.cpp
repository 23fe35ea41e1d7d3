// libFuzzer target: what `planepose listen` and the client library take from the network.
// Each input is a sequence of datagrams as they would reach the listener: one byte (which of
// pose_t, truth_t, health_t, rig_t the channel carries, low two bits), two bytes of length,
// then that many bytes of message. Each is decoded as the listener decodes it (decode_lcm; a
// message that does not decode is counted, as on the listener's channels) and given to ListenStats,
// from_lcm, ground_from_body and pose_error, as the listener's thread does. Any message must be
// taken: never a crash, hang, out-of-bounds read or undefined behaviour (AddressSanitizer, UBSan),
// and the summary's counts must add up.
#include <cstdint>
#include <cstdlib>

#include "planepose/health_t.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/pose_t.hpp"
#include "planepose/rig_t.hpp"
#include "planepose/truth_t.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace planepose;
  ListenOptions options;
  ListenStats stats(options);
  pose_t last_pose{};
  bool have_pose = false;
  int64_t poses = 0, decode_errors = 0;
  size_t at = 0;
  while (at + 3 <= size) {
    const int kind = data[at] & 3;
    const size_t n = std::min<size_t>(size - at - 3, (size_t{data[at + 1]} << 8) | data[at + 2]);
    const uint8_t* msg = data + at + 3;
    at += 3 + n;
    const int len = static_cast<int>(n);
    // Decodes one message of type Msg, counting a failure as the listener does; true when it
    // decoded.
    auto decoded = [&](auto* m) {
      if (decode_lcm(m, msg, len) >= 0) return true;
      stats.add_decode_error();
      ++decode_errors;
      return false;
    };
    switch (kind) {
      case 0: {
        pose_t p;
        if (!decoded(&p)) break;
        stats.add_pose(p);
        ++poses;
        PoseOutput out;
        from_lcm(p, &out);
        last_pose = p;
        have_pose = true;
        break;
      }
      case 1: {
        truth_t t;
        if (!decoded(&t)) break;
        stats.add_truth(t);
        (void)ground_from_body(t);
        if (have_pose) (void)pose_error(last_pose, t);
        break;
      }
      case 2: {
        health_t h;
        if (decoded(&h)) stats.add_health(h);
        break;
      }
      default: {
        rig_t r;
        if (decoded(&r)) stats.add_rig(r);
        break;
      }
    }
    if ((at & 7) == 0) (void)stats.take_interval();
  }
  const ListenSummary s = stats.summary();
  if (s.poses != poses || s.decode_errors != decode_errors) std::abort();
  if (s.ok + s.degraded + s.invalid != s.poses) std::abort();
  if (s.ok < 0 || s.degraded < 0 || s.invalid < 0 || s.missing < 0 || s.gaps < 0) std::abort();
  return 0;
}
