// Child processes of the live tests (the simulator, the daemon, listeners, example clients):
// started with their stdout and stderr in scratch files named after the test, waited for with
// a deadline, killed when past it.
#pragma once

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "support/run_binary.hpp"
#include "support/scratch.hpp"

namespace planepose::testing {

struct Child {
  pid_t pid = -1;
  std::string out, err;  // the files of its stdout and stderr
  int status = -1;
  bool exited() {
    if (status >= 0) return true;
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) status = st;
    return status >= 0;
  }
  // Its exit code (128 + N for signal N); -1, after a SIGKILL, when it outlived the timeout.
  int wait_exit(double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!exited() && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!exited()) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
};

// Starts `program` with `args`; `env` (NAME=VALUE) is added to this process's environment.
inline Child spawn_program(const std::string& program, const std::string& tag,
                           const std::vector<std::string>& args,
                           const std::vector<std::string>& env = {}) {
  Child c;
  const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  const std::string base = scratch_path(test + "-" + tag);
  c.out = base + ".out";
  c.err = base + ".err";
  c.pid = fork();
  if (c.pid == 0) {
    if (!freopen(c.out.c_str(), "w", stdout) || !freopen(c.err.c_str(), "w", stderr)) _exit(127);
    for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(program.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(program.c_str(), argv.data());
    _exit(127);
  }
  return c;
}

#ifdef PLANEPOSE_BINARY
// The planepose binary of this build.
inline Child spawn(const std::string& tag, const std::vector<std::string>& args) {
  return spawn_program(PLANEPOSE_BINARY, tag, args);
}
#endif

// The simulator's time origin T0 from its first output line ("sim origin_ns=..."); -1 when it
// has not printed it within the timeout.
inline int64_t sim_origin(const Child& sim, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    const std::string e = slurp(sim.out) + slurp(sim.err);
    if (const size_t at = e.find("origin_ns="); at != std::string::npos)
      return std::atoll(e.c_str() + at + 10);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return -1;
}

// What sim's closing line says of the frames its cameras sent a period or more after their
// instant, or never ("cam1 N frames (F frozen, R restarts, L late by up to T ms, S skipped)"):
// instants at which the machine did not run a simulated camera (a hypervisor that stopped its
// vCPU), which the daemon may rightly have solved without that camera's frame. Summed over the
// cameras; -1 when the line is not there.
inline int64_t sim_late_or_skipped(const std::string& sim_log) {
  const size_t line = sim_log.rfind("planepose sim: stopped by");
  if (line == std::string::npos) return -1;
  int64_t total = 0;
  for (size_t at = sim_log.find(" restarts, ", line); at != std::string::npos;
       at = sim_log.find(" restarts, ", at + 1)) {
    long long late = 0, skipped = 0;
    double max_ms = 0.0;
    if (std::sscanf(sim_log.c_str() + at, " restarts, %lld late by up to %lf ms, %lld skipped",
                    &late, &max_ms, &skipped) != 3)
      return -1;
    total += late + skipped;
  }
  return total;
}

}  // namespace planepose::testing
