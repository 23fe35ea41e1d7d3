// A folder of this test process' own for the files its tests write, removed when the process
// exits. ctest runs each test in a process of its own, several at once, and the three builds of
// scripts/test run one after another on a disk that may be small: a live recording alone is
// ~230 MB, and files left behind by every process had filled a CI machine's disk. Set
// PLANEPOSE_KEEP_TEST_FILES=1 to keep the folder (its path is printed at exit).
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

#include <gtest/gtest.h>

namespace planepose::testing {

inline const std::filesystem::path& scratch_dir() {
  struct Scratch {
    const pid_t owner = getpid();
    const std::filesystem::path path =
        std::filesystem::path(::testing::TempDir()) / ("planepose-test-" + std::to_string(owner));
    Scratch() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);  // a folder of an earlier process with this pid
      std::filesystem::create_directories(path);
    }
    ~Scratch() {
      if (getpid() != owner) return;  // a forked child exiting: the folder is its parent's
      const char* keep = std::getenv("PLANEPOSE_KEEP_TEST_FILES");
      if (keep != nullptr && *keep != '\0' && std::string(keep) != "0") {
        std::fprintf(stderr, "test files kept in %s\n", path.c_str());
        return;
      }
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Scratch scratch;
  return scratch.path;
}

// scratch_dir()/name, as a string (a file or folder the caller creates).
inline std::string scratch_path(const std::string& name) {
  return (scratch_dir() / name).string();
}

}  // namespace planepose::testing
