// The subcommands of the planepose binary. Each returns its exit code (docs/cli.md).
#pragma once

namespace planepose::app {

int cmd_run(int argc, char** argv);         // argv[0] = "run"
int cmd_export(int argc, char** argv);      // argv[0] = "export"
int cmd_montecarlo(int argc, char** argv);  // argv[0] = "montecarlo"
int cmd_design(int argc, char** argv);      // argv[0] = "design"
int cmd_render(int argc, char** argv);      // argv[0] = "render"
int cmd_sim(int argc, char** argv);         // argv[0] = "sim"
int cmd_bench(int argc, char** argv);       // argv[0] = "bench"
int cmd_calibrate(int argc, char** argv);   // argv[0] = "calibrate", argv[1] = the tool
int cmd_spots(int argc, char** argv);       // argv[0] = "spots"
int cmd_listen(int argc, char** argv);      // argv[0] = "listen"
int cmd_report(int argc, char** argv);      // argv[0] = "report"

}  // namespace planepose::app
