// The subcommands of the planepose binary. Each returns its exit code (DESIGN §4).
#pragma once

namespace planepose::app {

int cmd_run(int argc, char** argv);         // argv[0] = "run"
int cmd_montecarlo(int argc, char** argv);  // argv[0] = "montecarlo"

}  // namespace planepose::app
