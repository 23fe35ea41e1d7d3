// planepose bench: stage benchmarks (Google Benchmark), each beside a baseline measured in the
// same run, reported as a table or as the JSON of DESIGN §4.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/config.hpp"
#include "planepose/render.hpp"
#include "planepose/solver.hpp"

namespace planepose::app {

namespace {

// Captures each benchmark's mean real time per iteration (ns) instead of printing it.
class Collector : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      // Names carry argument suffixes ("solve_pm/min_time:0.500"): key on the base name.
      const std::string name = r.benchmark_name().substr(0, r.benchmark_name().find('/'));
      if (r.error_occurred) {
        errors_[name] = r.error_message;
        continue;
      }
      if (r.run_type != Run::RT_Iteration || r.iterations == 0) continue;
      ns_per_iteration_[name] = r.real_accumulated_time * 1e9 / static_cast<double>(r.iterations);
    }
  }
  const std::map<std::string, double>& ns() const { return ns_per_iteration_; }
  const std::map<std::string, std::string>& errors() const { return errors_; }

 private:
  std::map<std::string, double> ns_per_iteration_;
  std::map<std::string, std::string> errors_;
};

// A named figure and its baseline, both from benchmarks of this run.
struct Figure {
  std::string name, unit, bench, baseline, baseline_bench;
  bool is_rate = false;  // per second (higher is better) rather than a time
  double scale = 1.0;    // ns per iteration -> unit (time), or iterations -> unit (rate)
};

// Frames of the default rig's spots with 2 mm in-wall noise, labelled: the solver's input.
std::vector<std::vector<WorldSpot>> pm_inputs(const Rig& rig, int frames) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 2.0);
  const Trajectory traj(TrajectoryKind::kPaper52);
  std::vector<std::vector<WorldSpot>> out(static_cast<size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    const Rigid3 w = world_from_body(rig, traj.ground_from_body(f * 0.01));
    for (const PredictedSpot& s : predict_spots(rig, w)) {
      const Mat3& r = rig.walls[static_cast<size_t>(s.wall)].world_from_wall.rotation;
      out[static_cast<size_t>(f)].push_back(
          {s.label, s.wall, s.point_in_world + noise(rng) * r.col(0) + noise(rng) * r.col(1)});
    }
  }
  return out;
}

// The render baseline: what a straightforward simulator does per frame: fresh Gaussian noise
// for every pixel and point-sampled spots, no noise bank, no pixel integration.
void naive_render(const Rig& rig, const RenderOptions& o, int camera, const Rigid3& world_from_body,
                  std::mt19937_64& rng, std::vector<uint8_t>& image) {
  const CameraModel& cam = rig.cameras[static_cast<size_t>(camera)].model;
  std::normal_distribution<double> read(0.0, o.read_noise_dn);
  std::vector<double> signal(static_cast<size_t>(cam.width) * cam.height, o.background_dn);
  const double s2 = 2 * o.spot_sigma_px * o.spot_sigma_px;
  const int r = static_cast<int>(std::ceil(4.5 * o.spot_sigma_px));
  for (const PredictedPixel& p : predict_pixels(rig, world_from_body)) {
    if (p.camera != camera) continue;
    const int u0 = static_cast<int>(std::lround(p.pixel.x())),
              v0 = static_cast<int>(std::lround(p.pixel.y()));
    for (int v = std::max(0, v0 - r); v <= std::min(cam.height - 1, v0 + r); ++v)
      for (int u = std::max(0, u0 - r); u <= std::min(cam.width - 1, u0 + r); ++u) {
        const double du = u - p.pixel.x(), dv = v - p.pixel.y();
        signal[static_cast<size_t>(v) * cam.width + u] +=
            o.spot_peak_dn * std::exp(-(du * du + dv * dv) / s2);
      }
  }
  image.resize(signal.size());
  for (size_t i = 0; i < signal.size(); ++i) {
    const double shot = std::sqrt(std::max(0.0, o.gain_dn_per_e * signal[i]));
    const double v = signal[i] + read(rng) + shot * read(rng) / std::max(o.read_noise_dn, 1e-9);
    image[i] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
  }
}

}  // namespace

int cmd_bench(int argc, char** argv) {
  ArgParser args("bench", "planepose bench [--config FILE] [--json] [--min-time S]",
                 "Benchmarks of the pipeline's stages on the default rig, each beside a baseline\n"
                 "run in the same process: solve_pm_us (the paper's method on 16 noisy spots)\n"
                 "against a solver built afresh per frame, and render_frames_per_s (one camera,\n"
                 "1280 x 1024, one core) against a simulator that draws fresh noise per pixel.");
  args.option("config", "FILE", "rig to benchmark on", "config/paper-rig.yaml");
  args.option("min-time", "S", "minimum measuring time per benchmark", "0.5");
  args.flag("json", "print one JSON object on stdout instead of the table");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  const Config config = load_config(args.get("config"));
  const Rig& rig = config.rig;
  const double min_time = args.get_double("min-time");
  if (!(min_time > 0)) throw UsageError("bench: --min-time expects a positive number of seconds");
  if (rig.cameras.empty()) throw UsageError("bench: " + args.get("config") + " has no camera");

  const auto inputs = pm_inputs(rig, 1000);
  PmSolver solver(rig.target, config.solver);
  benchmark::RegisterBenchmark("solve_pm", [&](benchmark::State& st) {
    size_t i = 0;
    for (auto _ : st) {
      benchmark::DoNotOptimize(solver.solve(inputs[i], &rig.world_from_ground));
      i = (i + 1) % inputs.size();
    }
  })->MinTime(min_time);
  benchmark::RegisterBenchmark("solve_pm_fresh", [&](benchmark::State& st) {
    size_t i = 0;
    for (auto _ : st) {
      PmSolver fresh(rig.target, config.solver);
      benchmark::DoNotOptimize(fresh.solve(inputs[i], &rig.world_from_ground));
      i = (i + 1) % inputs.size();
    }
  })->MinTime(min_time);

  const RenderOptions render_options = config.simulation.render_options();
  Renderer renderer(rig, render_options, 1);
  const Camera& cam = rig.cameras[0];
  std::vector<uint8_t> frame(static_cast<size_t>(cam.model.width) * cam.model.height *
                             bytes_per_pixel(cam.pixel_format));
  const ImageView view{
      frame.data(), cam.model.width, cam.model.height,
      static_cast<std::ptrdiff_t>(cam.model.width) * bytes_per_pixel(cam.pixel_format),
      cam.pixel_format};
  const Trajectory traj(TrajectoryKind::kPaper52);
  const int64_t origin = 1'700'000'000'000'000'000LL;
  benchmark::RegisterBenchmark("render_frame", [&](benchmark::State& st) {
    int64_t k = 0;
    for (auto _ : st) {
      benchmark::DoNotOptimize(render_frames(renderer, traj, 0, origin,
                                             origin + k * frame_period_ns(cam.rate_hz), 1, view));
      ++k;
    }
  })->MinTime(min_time);
  std::vector<uint8_t> naive;
  std::mt19937_64 rng(1);
  benchmark::RegisterBenchmark("render_frame_naive", [&](benchmark::State& st) {
    int64_t k = 0;
    for (auto _ : st) {
      naive_render(rig, render_options, 0, world_from_body(rig, traj.ground_from_body(k * 0.01)),
                   rng, naive);
      benchmark::DoNotOptimize(naive.data());
      ++k;
    }
  })->MinTime(min_time);

  Collector collector;
  int bargc = 1;
  char name[] = "planepose-bench";
  char* bargv[] = {name, nullptr};
  benchmark::Initialize(&bargc, bargv);
  benchmark::RunSpecifiedBenchmarks(&collector);
  benchmark::ClearRegisteredBenchmarks();
  for (const auto& [bench, message] : collector.errors())
    std::cerr << "bench: " << bench << " failed: " << message << "\n";

  const std::vector<Figure> figures = {
      {"solve_pm_us", "us", "solve_pm", "pm_solver_built_per_frame", "solve_pm_fresh", false, 1e-3},
      {"render_frames_per_s", "frames/s", "render_frame", "fresh_noise_point_sampled",
       "render_frame_naive", true, 1e9},
  };
  const auto value_of = [&](const std::string& bench, const Figure& f) {
    const auto it = collector.ns().find(bench);
    if (it == collector.ns().end()) return std::nan("");
    return f.is_rate ? f.scale / it->second : it->second * f.scale;
  };
  if (args.has("json")) {
    std::cout << "{\"results\":[";
    for (size_t i = 0; i < figures.size(); ++i) {
      const Figure& f = figures[i];
      const double v = value_of(f.bench, f), b = value_of(f.baseline_bench, f);
      // ratio > 1 means better than the baseline: baseline/value for times, value/baseline
      // for rates.
      const double ratio = f.is_rate ? v / b : b / v;
      // A benchmark that failed has no figure: null, never "nan", keeps the JSON valid.
      const auto number = [](double x) {
        char buf[32];
        if (!std::isfinite(x)) return std::string("null");
        std::snprintf(buf, sizeof buf, "%.6g", x);
        return std::string(buf);
      };
      std::cout << (i ? "," : "") << "{\"name\":\"" << f.name << "\",\"value\":" << number(v)
                << ",\"unit\":\"" << f.unit << "\",\"baseline\":\"" << f.baseline
                << "\",\"baseline_value\":" << number(b) << ",\"ratio\":" << number(ratio) << "}";
    }
    std::cout << "]}\n";
  } else {
    std::printf("%-22s %12s %-10s %-28s %12s %8s\n", "figure", "value", "unit", "baseline",
                "baseline", "ratio");
    for (const Figure& f : figures) {
      const double v = value_of(f.bench, f), b = value_of(f.baseline_bench, f);
      std::printf("%-22s %12.4g %-10s %-28s %12.4g %8.2f\n", f.name.c_str(), v, f.unit.c_str(),
                  f.baseline.c_str(), b, f.is_rate ? v / b : b / v);
    }
    std::printf("(ratio > 1: better than the baseline; one core, %s)\n",
                args.get("config").c_str());
  }
  return collector.errors().empty() ? kExitOk : kExitRuntime;
}

}  // namespace planepose::app
