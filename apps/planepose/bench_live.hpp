// planepose bench's live figures: the whole pipeline in process, on the rig's frames delivered
// on the clock (bench_live.cpp), each beside a baseline measured in the same run.
#pragma once

#include <string>
#include <vector>

#include "planepose/config.hpp"

namespace planepose::app {

// One line of bench's table / one object of its JSON (docs/cli.md).
struct BenchRow {
  std::string name, unit, baseline;
  double value = 0, baseline_value = 0;
  bool is_rate = false;  // higher is better; else a cost (time, CPU), lower is better
  // Above 1 means better than the baseline: baseline/value for costs, value/baseline for rates.
  double ratio() const { return is_rate ? value / baseline_value : baseline_value / value; }
};

// live_latency_p50_ms, live_latency_p99_ms, live_cpu_percent.
const std::vector<std::string>& live_figure_names();

// Measures the selected live figures (names from live_figure_names(); none: returns nothing,
// runs nothing): `seconds` of measurement per configuration after a warm-up. `note` gets the
// table's footnote (what ran, poses, drops).
std::vector<BenchRow> run_live_figures(const Config& config, const std::vector<std::string>& names,
                                       double seconds, std::string* note);

}  // namespace planepose::app
