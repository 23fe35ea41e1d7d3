// Shared by the simulated cameras and the render source: the host clock of every frame time.
#pragma once

#include <time.h>

#include <cstdint>

namespace planepose::simcam_internal {

inline int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace planepose::simcam_internal
