#include <iostream>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/config.hpp"

namespace planepose::app {

int cmd_run(int argc, char** argv) {
  ArgParser args("run", "planepose run --config FILE --check-config [--print-config]",
                 "Loads and validates a rig configuration: every key, unit and cross-check\n"
                 "(orthonormal rotations, coplanar beams, intersecting disk planes, cameras on\n"
                 "existing walls, link bandwidth). Exits 0 when valid, 2 with the file, line and\n"
                 "key otherwise. The live daemon and replay run through this command later.");
  args.option("config", "FILE", "rig configuration (YAML)");
  args.flag("check-config", "validate the configuration and exit");
  args.flag("print-config", "print the effective configuration (defaults filled in)");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  if (!args.has("config")) throw UsageError("run: --config FILE is required");
  const Config config = load_config(args.get("config"));
  if (args.has("print-config")) std::cout << effective_config_yaml(config);
  if (!args.has("check-config"))
    throw UsageError(
        "run: this build validates configurations only; pass --check-config (the live daemon "
        "and --replay arrive with the acquisition pipeline)");
  std::cerr << args.get("config") << ": valid (" << config.rig.walls.size() << " walls, "
            << config.rig.cameras.size() << " cameras, " << config.rig.target.disks.size()
            << " disks, " << config.rig.spots_expected() << " spots expected)\n";
  return kExitOk;
}

}  // namespace planepose::app
