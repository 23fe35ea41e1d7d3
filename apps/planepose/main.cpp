// planepose: one binary, subcommands (docs/cli.md).
#include <cstring>
#include <exception>
#include <iostream>
#include <string>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/config.hpp"
#include "version.hpp"

namespace {

struct Command {
  const char* name;
  int (*fn)(int, char**);
  const char* summary;
};

constexpr Command kCommands[] = {
    {"run", planepose::app::cmd_run,
     "the measurement daemon: cameras -> spots -> pose -> LCM; --check-config validates"},
    {"export", planepose::app::cmd_export,
     "a recording's frames as an image folder (PNG, frames.csv, truth.csv)"},
    {"montecarlo", planepose::app::cmd_montecarlo,
     "the paper's simulation study (Table 2): PM vs PM-LS vs ML vs TM, with the CRLB"},
    {"design", planepose::app::cmd_design,
     "predicted accuracy (CRLB) of a rig over its motion envelope; spots leaving the walls"},
    {"render", planepose::app::cmd_render,
     "renders the simulated rig's frames to an image folder with truth (PNG, CSV)"},
    {"sim", planepose::app::cmd_sim,
     "serves the rig's cameras as simulated GigE Vision cameras; ground truth on LCM"},
    {"spots", planepose::app::cmd_spots,
     "detects and centroids the spots of one camera image, with the rejected blobs"},
    {"listen", planepose::app::cmd_listen,
     "LCM subscriber: pose rate, gaps, latency; with --truth the error summary (Table 4)"},
    {"report", planepose::app::cmd_report,
     "a run's poses against truth: Table-4 summary and plots (paper Figs. 13-15), index.html"},
    {"calibrate", planepose::app::cmd_calibrate,
     "calibration: walls, camera to wall (+ intrinsics), zero pose, target; writes the rig YAML"},
    {"bench", planepose::app::cmd_bench,
     "stage benchmarks beside their baselines (detector, solver, renderer); --json: docs/cli.md"},
};

void print_help() {
  std::cout << "usage: planepose COMMAND [OPTIONS]   (planepose COMMAND --help for its options)\n\n"
               "Pose of a test vehicle from two laser disks' spots on two walls "
               "(intersected-planes method).\n\ncommands:\n";
  for (const Command& c : kCommands) {
    std::string name = c.name;
    name.resize(14, ' ');
    std::cout << "  " << name << c.summary << "\n";
  }
  std::cout << "\n  --version     this build's version and the commit it was built from\n"
               "\nexit codes: 0 success, 2 bad usage or bad config/input, 3 runtime failure\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
      std::strcmp(argv[1], "help") == 0) {
    print_help();
    return argc < 2 ? planepose::app::kExitUsage : planepose::app::kExitOk;
  }
  if (std::strcmp(argv[1], "--version") == 0) {
    std::cout << "planepose " << planepose::app::version_text() << "\n";
    return planepose::app::kExitOk;
  }
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) != 0) continue;
    try {
      return c.fn(argc - 1, argv + 1);
    } catch (const planepose::app::UsageError& e) {
      std::cerr << "planepose " << e.what() << "\n";
      return planepose::app::kExitUsage;
    } catch (const planepose::ConfigError& e) {
      std::cerr << "planepose: config error: " << e.what() << "\n";
      return planepose::app::kExitUsage;
    } catch (const std::exception& e) {
      std::cerr << "planepose " << argv[1] << ": " << e.what() << "\n";
      return planepose::app::kExitRuntime;
    }
  }
  std::cerr << "planepose: unknown command '" << argv[1] << "' (see planepose --help)\n";
  return planepose::app::kExitUsage;
}
