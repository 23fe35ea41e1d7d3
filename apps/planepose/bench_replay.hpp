// planepose bench's recording figures (bench_replay.cpp): the whole pipeline replaying a
// recording at --speed max, and the recording writer's sustained rate, each beside a baseline
// measured in the same run.
#pragma once

#include <string>
#include <vector>

#include "bench_live.hpp"
#include "planepose/config.hpp"

namespace planepose::app {

// replay_pairs_per_s, record_write_mb_per_s.
const std::vector<std::string>& replay_figure_names();
// The instants rendered for the replay's recording, recorded once per run.
constexpr int kReplayInstantsPerRun = 200;

// Measures the selected figures (none: runs nothing); `dir` holds the temporary recordings
// (removed afterwards); `note` gets the footnote (stage split, drops).
std::vector<BenchRow> run_replay_figures(const Config& config,
                                         const std::vector<std::string>& names,
                                         const std::string& dir, int replay_runs,
                                         std::string* note);

}  // namespace planepose::app
