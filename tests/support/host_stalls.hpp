// Watches the machine itself while a live test runs: one thread per CPU, pinned to it, at the
// highest real-time priority the process may take, wakes every millisecond and records each
// wake-up that came more than a threshold late, a time that CPU ran nothing of anyone's (on a
// virtual machine the hypervisor stops a vCPU, or all of them, for 20-100 ms now and then).
// A test that runs the simulated cameras on the machine it measures can then tell such a stall,
// which held a simulated camera as no real one is ever held, from a failure of the code under
// test. Nothing here excuses anything by itself: the test says which consequence a stall of
// what length may have, and checks that.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace planepose::testing {

class HostStallMonitor {
 public:
  struct Stall {
    int cpu = -1;
    int64_t from_ns = 0, to_ns = 0;  // CLOCK_REALTIME: when it should have woken, when it did
  };
  explicit HostStallMonitor(int64_t threshold_ns = 5'000'000);
  ~HostStallMonitor();  // joins the threads
  HostStallMonitor(const HostStallMonitor&) = delete;
  HostStallMonitor& operator=(const HostStallMonitor&) = delete;

  std::vector<Stall> stalls() const;
  // The longest stall that overlaps [from_ns, to_ns]; 0 if none.
  int64_t longest_ns(int64_t from_ns, int64_t to_ns) const;

 private:
  void watch(int cpu);
  const int64_t threshold_ns_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::vector<Stall> stalls_;
  std::vector<std::thread> threads_;
};

}  // namespace planepose::testing
