// libFuzzer target: the image-folder reader's text side (imageio.hpp): frames.csv and truth.csv
// from arbitrary bytes (split at the first NUL). Malformed input must end in an ImageIoError
// naming the file and line, never in a crash or another exception.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "planepose/imageio.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  const size_t nul = all.find('\0');
  const std::string frames = all.substr(0, nul);
  const std::string truth = nul == std::string::npos ? std::string() : all.substr(nul + 1);
  try {
    for (const planepose::FrameRecord& f : planepose::parse_frames_csv(frames, "frames.csv"))
      if (f.file.empty() || f.camera.empty() || f.line < 2) std::abort();
  } catch (const planepose::ImageIoError& e) {
    if (e.file() != "frames.csv") std::abort();
  }
  try {
    planepose::parse_truth_csv(truth, "truth.csv");
  } catch (const planepose::ImageIoError& e) {
    if (e.file() != "truth.csv") std::abort();
  }
  return 0;
}
