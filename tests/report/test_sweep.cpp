// The error-study sweep (paper Figs. 9-11) on config/paper-sim.yaml: a tiny sweep's CSV numbers
// grow with the swept error and follow the first-order prediction; the PNGs are written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "planepose/config.hpp"
#include "planepose/report.hpp"
#include "planepose/sweep.hpp"
#include "support/run_binary.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kSim = std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-sim.yaml";

// The CSV as columns by name; empty cells are NaN.
std::map<std::string, std::vector<double>> read_columns(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream h(line);
  for (std::string c; std::getline(h, c, ',');) names.push_back(c);
  std::map<std::string, std::vector<double>> cols;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    size_t start = 0;
    while (true) {
      const size_t comma = line.find(',', start);
      cells.push_back(line.substr(start, comma == std::string::npos ? comma : comma - start));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    EXPECT_EQ(cells.size(), names.size()) << line;
    for (size_t i = 0; i < names.size() && i < cells.size(); ++i)
      cols[names[i]].push_back(cells[i].empty() ? NAN : std::stod(cells[i]));
  }
  return cols;
}

MonteCarloOptions tiny_study() {
  MonteCarloOptions o;
  o.trials = 2;
  o.rate_hz = 20.0;  // 200 poses over the whole 10 s of the paper's 5.1 motion
  o.noise_3d_mm = 0.0;
  return o;
}

TEST(Sweep, NoisePxCurvesGrowAndFollowThePrediction) {
  const Config config = load_config(kSim);
  SweepOptions sw;
  sw.kind = SweepKind::kNoisePx;
  sw.values = {0.25, 0.5, 1.0};
  const SweepResult r = run_sweep(config.rig, config.solver, tiny_study(), sw);
  ASSERT_EQ(r.points.size(), 3u);

  const fs::path dir = testing::scratch_dir() / "sweep";
  fs::remove_all(dir);
  const std::vector<std::string> files = write_sweep(r, dir.string());
  ASSERT_EQ(files.front(), (dir / "sweep_noise_px.csv").string());
  const auto cols = read_columns(testing::slurp(files.front()));
  EXPECT_EQ(cols.at("noise_px"), (std::vector<double>{0.25, 0.5, 1.0}));
  EXPECT_EQ(cols.at("trials"), (std::vector<double>{2, 2, 2}));

  for (const char* method : {"PM", "PM-LS", "TM"}) {
    for (const char* key : kErrorKeyNames) {
      const std::string name = std::string(method) + "_rms_" + key;
      const std::vector<double>& rms = cols.at(name);
      const std::vector<double>& pred = cols.at(std::string(method) + "_pred_" + key);
      for (size_t i = 0; i < rms.size(); ++i) {
        EXPECT_GT(rms[i], 0.0) << name;
        if (i > 0) {
          EXPECT_GT(rms[i], rms[i - 1]) << name << " at " << cols.at("noise_px")[i];
        }
        // The same 400 draws per value scaled (common random numbers): the RMS estimate has
        // about 4% sampling error per key; the linear prediction holds within 15% up to 1 px,
        // except for PM's position: its 1/d-weighted centre is not linear in the spot noise
        // (as in the Table-2 study's test).
        const bool pm_position =
            std::string(method) == "PM" && std::string(key).find("_mm") != std::string::npos;
        if (!pm_position) {
          EXPECT_NEAR(rms[i] / pred[i], 1.0, 0.15) << name << " at " << cols.at("noise_px")[i];
        }
      }
    }
  }
  // Linear in the noise: doubling it doubles the RMS (within the nonlinearity, 5%).
  for (const char* key : kErrorKeyNames) {
    const std::vector<double>& rms = cols.at(std::string("PM-LS_rms_") + key);
    EXPECT_NEAR(rms[2] / rms[1], 2.0, 0.1) << key;
  }
  // ML and the bound come with the study where it has them.
  if (cols.count("crlb_alpha_deg")) {
    for (const char* key : kErrorKeyNames) {
      const std::vector<double>& b = cols.at(std::string("crlb_") + key);
      EXPECT_GT(b[2], b[0]) << key;
    }
  }

  for (const char* png : {"sweep_noise_px_attitude.png", "sweep_noise_px_position.png"})
    EXPECT_EQ(png_size((dir / png).string()), std::make_pair(1500, 560)) << png;
  EXPECT_EQ(files.size(), 4u);  // CSV, script, two PNGs
}

TEST(Sweep, StraightnessAndExtrinsicGrowWithTheirError) {
  const Config config = load_config(kSim);
  for (SweepKind kind : {SweepKind::kStraightness, SweepKind::kExtrinsic}) {
    SweepOptions sw;
    sw.kind = kind;
    sw.values = {0.02, 0.05, 0.1};
    MonteCarloOptions o = tiny_study();
    o.trials = 4;
    const SweepResult r = run_sweep(config.rig, config.solver, o, sw);
    if (kind == SweepKind::kExtrinsic) {
      EXPECT_DOUBLE_EQ(r.points[2].result.options.extrinsic_deg, 0.1);
      EXPECT_DOUBLE_EQ(r.points[2].result.options.extrinsic_mm, 10.0);
    }
    const auto cols = read_columns(sweep_csv(r));
    for (const char* method : {"PM", "PM-LS"})
      for (const char* key : kErrorKeyNames) {
        const std::vector<double>& rms = cols.at(std::string(method) + "_rms_" + key);
        for (size_t i = 1; i < rms.size(); ++i)
          EXPECT_GT(rms[i], rms[i - 1]) << to_string(kind) << " " << method << " " << key;
      }
  }
}

TEST(SweepCli, WritesTheCsvAndThePngs) {
  const fs::path dir = testing::scratch_dir() / "sweep_cli";
  fs::remove_all(dir);
  const std::string study = "montecarlo --config " + kSim + " --trials 1 --rate 10";
  auto o = testing::run_planepose(study + " --sweep straightness --sweep-values 0.05,0.1 --out " +
                                  dir.string());
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_THAT(o.out, HasSubstr((dir / "sweep_straightness.csv").string()));
  const auto cols = read_columns(testing::slurp(dir / "sweep_straightness.csv"));
  EXPECT_EQ(cols.at("straightness_deg"), (std::vector<double>{0.05, 0.1}));
  for (const char* png : {"sweep_straightness_attitude.png", "sweep_straightness_position.png"})
    EXPECT_EQ(png_size((dir / png).string()), std::make_pair(1500, 560)) << png;

  o = testing::run_planepose(study + " --sweep noise --out " + dir.string());
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr("--sweep expects noise-px, extrinsic or straightness"));
  o = testing::run_planepose(study + " --sweep noise-px");
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr("--sweep needs --out DIR"));
  o = testing::run_planepose(study + " --sweep noise-px --sweep-values 1,0.5 --out " +
                             dir.string());
  EXPECT_EQ(o.code, 2);
  EXPECT_THAT(o.err, HasSubstr("increasing"));
}

TEST(Sweep, OptionsAreChecked) {
  SweepOptions sw;
  sw.values = {0.5, 0.2};
  EXPECT_THAT(sw.check(), HasSubstr("increasing"));
  sw.values = {-1};
  EXPECT_THAT(sw.check(), HasSubstr(">= 0"));
  sw.values = {};
  EXPECT_EQ(sw.check(), "");
  EXPECT_EQ(default_sweep_values(SweepKind::kNoisePx).back(), 1.0);
  EXPECT_EQ(default_sweep_values(SweepKind::kExtrinsic).back(), 0.1);
  EXPECT_EQ(parse_sweep_kind("straightness"), SweepKind::kStraightness);
  EXPECT_FALSE(parse_sweep_kind("noise"));
}

}  // namespace
}  // namespace planepose
