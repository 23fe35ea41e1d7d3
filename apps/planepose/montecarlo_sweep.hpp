// `planepose montecarlo --sweep`: the paper's error study (Figs. 9-11), hooked into
// cmd_montecarlo.cpp (its options are added to the montecarlo command's parser).
#pragma once

#include "cli.hpp"
#include "planepose/config.hpp"
#include "planepose/study.hpp"

namespace planepose::app {

// --sweep KIND, --sweep-values LIST, --out DIR, --no-plots.
void add_sweep_options(ArgParser& args);

// Runs the sweep asked for by --sweep with `base` (the study's options from the command line;
// the spot 3D noise is 0 unless --noise-3d-mm is given, so that each curve shows its one error
// source as in the paper) and writes the CSV and the PNGs into --out. Returns the exit code.
int run_montecarlo_sweep(const ArgParser& args, const Config& config, MonteCarloOptions base);

}  // namespace planepose::app
