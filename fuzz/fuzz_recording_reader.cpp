// libFuzzer target: the recording reader (record.hpp) over arbitrary bytes. Every event it
// returns must lie within the input, every frame it decodes must carry a valid checksum and
// consistent sizes; it must never crash, hang or read out of bounds (AddressSanitizer).
#include <cstdint>
#include <cstdlib>

#include "planepose/record.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using planepose::RecordingReader;
  RecordingReader r(data, size, "fuzz.lcmlog", {"PLANEPOSE_POSE", "PLANEPOSE_SPOTS"});
  int64_t bytes = 0;
  for (RecordingReader::Item item; (item = r.next()) != RecordingReader::Item::kEnd;) {
    const planepose::LogEventView& ev = r.event();
    if (ev.data < data || ev.data + ev.size > data + size) std::abort();
    if (item == RecordingReader::Item::kFrame &&
        r.frame().data.size() != static_cast<size_t>(r.frame().data_size))
      std::abort();
    bytes += ev.size;
  }
  for (const planepose::ReplayProblem& p : r.problems())
    if (p.offset < 0 || p.offset > static_cast<int64_t>(size)) std::abort();
  return bytes < 0;
}
