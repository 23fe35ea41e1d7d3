// Runs the planepose binary as a user does (tests of the command line): exit code, stdout and
// stderr.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include "support/scratch.hpp"

namespace planepose::testing {

struct Outcome {
  int code = -1;  // exit status; -1 when killed by a signal
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

// `env` (e.g. "PATH=/nowhere") goes before the binary on the shell's command line.
inline Outcome run_planepose(const std::string& args, const std::string& env = "") {
  // ctest runs each test in a process of its own, several at once: a folder per process.
  const std::filesystem::path dir = scratch_dir() / "run";
  std::filesystem::create_directories(dir);
  const std::string out = (dir / "stdout").string(), err = (dir / "stderr").string();
  const std::string command = (env.empty() ? "" : env + " ") + std::string(PLANEPOSE_BINARY) + " " +
                              args + " > " + out + " 2> " + err;
  const int status = std::system(command.c_str());
  Outcome r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

}  // namespace planepose::testing
