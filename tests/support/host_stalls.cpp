#include "support/host_stalls.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>

namespace planepose::testing {

namespace {

int64_t now_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

HostStallMonitor::HostStallMonitor(int64_t threshold_ns) : threshold_ns_(threshold_ns) {
  const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
  for (int c = 0; c < std::max(1L, cpus); ++c) threads_.emplace_back([this, c] { watch(c); });
}

HostStallMonitor::~HostStallMonitor() {
  stop_.store(true);
  for (std::thread& t : threads_) t.join();
}

void HostStallMonitor::watch(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  // Above every thread of the chain, so that only a CPU that runs nothing delays it; where the
  // process may not (no CAP_SYS_NICE) it watches at its own priority, and sees more.
  sched_param p{};
  p.sched_priority = sched_get_priority_max(SCHED_FIFO);
  pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
  constexpr int64_t kStepNs = 1'000'000;
  int64_t due = now_ns(CLOCK_MONOTONIC);
  while (!stop_.load(std::memory_order_relaxed)) {
    due += kStepNs;
    const timespec at{static_cast<time_t>(due / 1'000'000'000),
                      static_cast<long>(due % 1'000'000'000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, nullptr);
    const int64_t woke = now_ns(CLOCK_MONOTONIC);
    if (woke - due > threshold_ns_) {
      const int64_t real = now_ns(CLOCK_REALTIME);
      std::lock_guard<std::mutex> lock(mu_);
      stalls_.push_back({cpu, real - (woke - due), real});
    }
    due = std::max(due, woke);  // after a stall, on from now
  }
}

std::vector<HostStallMonitor::Stall> HostStallMonitor::stalls() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stalls_;
}

int64_t HostStallMonitor::longest_ns(int64_t from_ns, int64_t to_ns) const {
  std::lock_guard<std::mutex> lock(mu_);
  int64_t longest = 0;
  for (const Stall& s : stalls_)
    if (s.to_ns >= from_ns && s.from_ns <= to_ns) longest = std::max(longest, s.to_ns - s.from_ns);
  return longest;
}

}  // namespace planepose::testing
