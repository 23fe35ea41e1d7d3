// The host clock of the recording's times (CLOCK_REALTIME, as FrameInfo::host_complete_ns).
#pragma once

#include <time.h>

#include <cstdint>

namespace planepose::record_detail {

inline int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace planepose::record_detail
