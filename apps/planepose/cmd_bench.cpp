// planepose bench: stage benchmarks (Google Benchmark), each beside a baseline measured in the
// same run, reported as a table or as the JSON of docs/cli.md.
#include <benchmark/benchmark.h>
#include <regex.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "bench_live.hpp"
#include "bench_replay.hpp"
#include "cli.hpp"
#include "commands.hpp"
#include "planepose/config.hpp"
#include "planepose/image.hpp"
#include "planepose/imageio.hpp"
#include "planepose/rates.hpp"
#include "planepose/render.hpp"
#include "planepose/report.hpp"
#include "planepose/solver.hpp"
#include "planepose/study.hpp"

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

// The same noisy spots as the ML solver receives them live: centroids in the image (the wall
// noise carried into the image at the camera's scale) with their covariance, and PM's pose of
// them as the start (solved here, so that solve_ml times the refinement alone).
struct MlInput {
  std::vector<Observation> observations;
  Rigid3 start;
};
std::vector<MlInput> ml_inputs(const Rig& rig, const SolverOptions& solver,
                               const std::vector<std::vector<WorldSpot>>& spots) {
  PmSolver pm(rig.target, solver);
  const double sigma_px = 2.0 / mean_mm_per_px(rig);  // pm_inputs' 2 mm
  std::vector<MlInput> out;
  for (const std::vector<WorldSpot>& frame : spots) {
    MlInput in;
    in.start = pm.solve(frame, &rig.world_from_ground).world_from_body;
    for (const WorldSpot& s : frame)
      for (size_t c = 0; c < rig.cameras.size(); ++c) {
        const Camera& cam = rig.cameras[c];
        if (cam.wall != s.wall) continue;
        const Rigid3& wall = rig.walls[static_cast<size_t>(s.wall)].world_from_wall;
        const auto px = project_wall_point(cam.model, wall.inverse() * s.point_in_world);
        if (!px) continue;
        in.observations.push_back({s.label, s.wall, static_cast<int>(c), ObservationSpace::kImage,
                                   *px, sigma_px * sigma_px * Mat2::Identity()});
        break;
      }
    out.push_back(std::move(in));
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

// The detector's bench frame: camera 0 of the rig at the zero pose with the distractors of a
// ground test switched on (whatever the config's simulation section says about them), so that
// the figure includes rejecting them.
struct DetectScene {
  Image frame;
  ImageView view;
  std::vector<TrackingWindow> windows;  // one per spot predicted in camera 0
  int plumes = 0, glints = 0;
  double reflections = 0.0;
};

std::unique_ptr<DetectScene> detect_scene(const Config& config) {
  const Rig& rig = config.rig;
  RenderOptions o = config.simulation.render_options();
  o.plumes.count = 2;
  o.glints.count = std::max(o.glints.count, 40);
  o.reflections.fraction = std::max(o.reflections.fraction, 0.5);
  auto scene = std::make_unique<DetectScene>();
  scene->plumes = o.plumes.count;
  scene->glints = o.glints.count;
  scene->reflections = o.reflections.fraction;
  const Camera& cam = rig.cameras[0];
  scene->frame = Image(cam.model.width, cam.model.height, cam.pixel_format);
  scene->view = scene->frame.view();
  Renderer renderer(rig, o, 1);
  const Rigid3 zero = rig.world_from_ground;
  const RenderStatus st = renderer.render(
      0, 0, [&](int64_t) { return zero; }, scene->view);
  if (st != RenderStatus::kOk)
    throw std::runtime_error(std::string("bench: rendering the detector's frame failed: ") +
                             to_string(st));
  for (const PredictedPixel& p : predict_pixels(rig, zero))
    if (p.camera == 0) scene->windows.push_back({p.pixel, 0});
  return scene;
}

// The detector baseline, what one writes with OpenCV in an afternoon: one global threshold
// (background median + threshold_sigma x noise, both estimated once per camera, not per frame),
// 8-connected components with their statistics, and the grey-level moments of each component
// of plausible area over its bounding box for the centroid.
class OpenCvDetector {
 public:
  OpenCvDetector(const ImageView& view, const DetectorOptions& options)
      : image_(view.height, view.width, view.format == PixelFormat::kMono8 ? CV_8UC1 : CV_16UC1,
               view.data, static_cast<size_t>(view.stride)),
        min_area_(options.min_area_px),
        max_area_(options.max_area_px) {
    std::vector<int> levels;
    levels.reserve(static_cast<size_t>(view.width) * view.height);
    for (int y = 0; y < view.height; ++y)
      for (int x = 0; x < view.width; ++x) levels.push_back(view.at(x, y));
    const auto mid = levels.begin() + static_cast<std::ptrdiff_t>(levels.size() / 2);
    std::nth_element(levels.begin(), mid, levels.end());
    median_ = *mid;
    for (int& l : levels) l = std::abs(l - static_cast<int>(median_));
    std::nth_element(levels.begin(), mid, levels.end());
    noise_ = std::max(1.4826 * *mid, 0.5 * level_scale(view.format));
    level_ = median_ + options.threshold_sigma * noise_;
    centroids_.reserve(4096);
  }
  // One frame; returns the number of centroids.
  size_t detect() {
    cv::threshold(image_, binary_, level_, image_.depth() == CV_8U ? 255 : 65535,
                  cv::THRESH_BINARY);
    const cv::Mat* bin = &binary_;
    if (binary_.depth() != CV_8U) {
      binary_.convertTo(binary8_, CV_8U, 1.0 / 257.0);
      bin = &binary8_;
    }
    const int n = cv::connectedComponentsWithStats(*bin, labels_, stats_, cc_centroids_, 8, CV_32S);
    centroids_.clear();
    for (int i = 1; i < n; ++i) {
      const int area = stats_.at<int>(i, cv::CC_STAT_AREA);
      if (area < min_area_ || area > max_area_) continue;
      const cv::Rect box(stats_.at<int>(i, cv::CC_STAT_LEFT), stats_.at<int>(i, cv::CC_STAT_TOP),
                         stats_.at<int>(i, cv::CC_STAT_WIDTH),
                         stats_.at<int>(i, cv::CC_STAT_HEIGHT));
      const cv::Moments m = cv::moments(image_(box), false);
      if (m.m00 > 0) centroids_.emplace_back(box.x + m.m10 / m.m00, box.y + m.m01 / m.m00);
    }
    return centroids_.size();
  }
  double level() const { return level_; }

 private:
  cv::Mat image_, binary_, binary8_, labels_, stats_, cc_centroids_;
  int min_area_, max_area_;
  double median_ = 0, noise_ = 0, level_ = 0;
  std::vector<Vec2> centroids_;
};

// The workloads, built on demand: only the benchmarks of the selected figures pay for their
// set-up (the renderer's noise bank, the solver inputs). Each returns one iteration's body.
class Workloads {
 public:
  explicit Workloads(const Config& config) : config_(config), rig_(config.rig) {}

  std::function<void()> make(const std::string& bench) {
    if (bench == "solve_pm" || bench == "solve_pm_fresh") {
      if (inputs_.empty()) inputs_ = pm_inputs(rig_, 1000);
      if (bench == "solve_pm") {
        auto solver = std::make_shared<PmSolver>(rig_.target, config_.solver);
        return [this, solver, i = size_t{0}]() mutable {
          benchmark::DoNotOptimize(solver->solve(inputs_[i], &rig_.world_from_ground));
          i = (i + 1) % inputs_.size();
        };
      }
      return [this, i = size_t{0}]() mutable {
        PmSolver fresh(rig_.target, config_.solver);
        benchmark::DoNotOptimize(fresh.solve(inputs_[i], &rig_.world_from_ground));
        i = (i + 1) % inputs_.size();
      };
    }
    if (bench == "solve_ml") {
      if (inputs_.empty()) inputs_ = pm_inputs(rig_, 1000);
      if (ml_inputs_.empty()) ml_inputs_ = ml_inputs(rig_, config_.solver, inputs_);
      auto solver = std::make_shared<MlSolver>(rig_, config_.solver);
      return [this, solver, i = size_t{0}]() mutable {
        benchmark::DoNotOptimize(solver->solve(ml_inputs_[i].observations, ml_inputs_[i].start));
        i = (i + 1) % ml_inputs_.size();
      };
    }
    if (bench == "rate_filter") {
      // The output stage's rate filter over 1000 ML-like poses of the paper motion (the default
      // rig's pose noise), restarted where the poses wrap around.
      auto poses = std::make_shared<std::vector<Rigid3>>();
      const Trajectory traj(TrajectoryKind::kPaper52);
      std::mt19937_64 rng(1);
      std::normal_distribution<double> n01;
      Vec6 sigma;
      sigma << deg_to_rad(0.0007), deg_to_rad(0.0003), deg_to_rad(0.0027), 0.05, 0.02, 0.18;
      const Mat6 cov = sigma.cwiseProduct(sigma).asDiagonal();
      for (int k = 0; k < 1000; ++k) {
        Rigid3 g = traj.ground_from_body(k * 0.01);
        Vec3 e(n01(rng), n01(rng), n01(rng));
        g.rotation = exp_so3(sigma.head<3>().cwiseProduct(e)) * g.rotation;
        poses->push_back(g);
      }
      auto filter = std::make_shared<RateFilter>(config_.pipeline.rates);
      return [poses, filter, cov, k = int64_t{0}]() mutable {
        const size_t i = static_cast<size_t>(k % 1000);
        if (i == 0) filter->reset();
        benchmark::DoNotOptimize(
            filter->update(k * 10'000'000, RateInput::kMeasurement, (*poses)[i], cov));
        ++k;
      };
    }
    if (bench == "render_frame" || bench == "render_frame_naive") {
      const RenderOptions render_options = config_.simulation.render_options();
      const Camera& cam = rig_.cameras[0];
      const Trajectory traj(TrajectoryKind::kPaper52);
      if (bench == "render_frame") {
        auto renderer = std::make_shared<Renderer>(rig_, render_options, 1);
        auto frame = std::make_shared<Image>(cam.model.width, cam.model.height, cam.pixel_format);
        constexpr int64_t origin = 1'700'000'000'000'000'000LL;  // a constant: not captured
        const int64_t period = frame_period_ns(cam.rate_hz);
        return [renderer, frame, traj, period, k = int64_t{0}]() mutable {
          benchmark::DoNotOptimize(
              render_frames(*renderer, traj, 0, origin, origin + k * period, 1, frame->view()));
          ++k;
        };
      }
      auto naive = std::make_shared<std::vector<uint8_t>>();
      auto rng = std::make_shared<std::mt19937_64>(1);
      return [this, render_options, traj, naive, rng, k = int64_t{0}]() mutable {
        naive_render(rig_, render_options, 0,
                     world_from_body(rig_, traj.ground_from_body(static_cast<double>(k) * 0.01)),
                     *rng, *naive);
        benchmark::DoNotOptimize(naive->data());
        ++k;
      };
    }
    if (bench == "detect_full_frame" || bench == "detect_tracking" || bench == "detect_opencv") {
      if (!scene_) scene_ = detect_scene(config_);
      const DetectScene& scene = *scene_;
      if (bench == "detect_opencv") {
        // One core, as our detector runs (OpenCV would otherwise spread its labelling over the
        // machine's cores).
        cv::setNumThreads(1);
        auto cv_detector = std::make_shared<OpenCvDetector>(scene.view, config_.detector);
        return [cv_detector]() { benchmark::DoNotOptimize(cv_detector->detect()); };
      }
      auto detector = std::make_shared<SpotDetector>(config_.detector);
      auto result = std::make_shared<DetectionResult>();
      if (bench == "detect_full_frame")
        return [detector, result, &scene]() {
          benchmark::DoNotOptimize(detector->detect(scene.view, result.get()));
          benchmark::DoNotOptimize(result->spots.data());
        };
      return [detector, result, &scene]() {
        benchmark::DoNotOptimize(detector->detect_windows(scene.view, scene.windows, result.get()));
        benchmark::DoNotOptimize(result->spots.data());
      };
    }
    throw UsageError("bench: no benchmark named '" + bench +
                     "'; benchmarks: detect_full_frame, detect_opencv, detect_tracking, "
                     "solve_pm, solve_pm_fresh, solve_ml, render_frame, render_frame_naive");
  }

  // What the detector finds on its bench frame, for the table's footnote.
  std::string detect_note() {
    if (!scene_) return {};
    SpotDetector detector(config_.detector);
    DetectionResult full, tracked;
    detector.detect(scene_->view, &full);
    detector.detect_windows(scene_->view, scene_->windows, &tracked);
    OpenCvDetector cv_detector(scene_->view, config_.detector);
    const size_t cv_count = cv_detector.detect();
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "detect frame: camera %s, zero pose, %d plumes, %d glint sites, reflections "
                  "%.2f: %zu spots + %zu rejected full frame, %zu spots in %zu tracking "
                  "windows; the OpenCV baseline (global level %.1f DN) returns %zu centroids",
                  rig_.cameras[0].id.c_str(), scene_->plumes, scene_->glints, scene_->reflections,
                  full.spots.size(), full.rejected.size(), tracked.spots.size(),
                  scene_->windows.size(), cv_detector.level(), cv_count);
    return buf;
  }

 private:
  const Config& config_;
  const Rig& rig_;
  std::vector<std::vector<WorldSpot>> inputs_;
  std::vector<MlInput> ml_inputs_;
  std::unique_ptr<DetectScene> scene_;
};

}  // namespace

int cmd_bench(int argc, char** argv) {
  ArgParser args(
      "bench",
      "planepose bench [--config FILE] [--json] [--min-time S] [--filter REGEX] "
      "[--live-seconds S] [--replay-runs N] [--run BENCH --iterations N]",
      "Benchmarks of the pipeline's stages on the default rig, each beside a baseline run in\n"
      "the same process (docs/cli.md):\n"
      "  detect_full_frame_ms  SpotDetector::detect on camera 0's frame at the zero pose with\n"
      "                        2 plumes, glints and reflections, against OpenCV: a global\n"
      "                        threshold, connectedComponentsWithStats and moments per blob\n"
      "  detect_tracking_ms    detect_windows around the predicted spots (track_radius_px),\n"
      "                        against the full-frame detect\n"
      "  solve_pm_us           the paper's method on 16 noisy spots, against a solver built\n"
      "                        afresh per frame\n"
      "  solve_ml_us           ML refinement from PM's pose of the same 16 spots as image\n"
      "                        centroids, against PM itself (what the refinement adds)\n"
      "  render_frames_per_s   one camera, 1280 x 1024, one core, against a simulator that\n"
      "                        draws fresh noise per pixel\n"
      "  replay_pairs_per_s    run --replay --speed max of a 1000-pair recording (five\n"
      "                        real-time runs of 200 instants; --replay-runs) from page\n"
      "                        cache, against the same replay detecting every frame in full\n"
      "  record_write_mb_per_s the recording writer fed both cameras at the rig's rate for\n"
      "                        2 s (temporary folder), against the MB/s offered\n"
      "  live_latency_p50_ms   the whole pipeline in process on the rig's frames, rendered\n"
      "  live_latency_p99_ms   beforehand and delivered in real time: frame complete on the\n"
      "  live_cpu_percent      host -> pose at the publisher, and CPU (% of one core), against\n"
      "                        the same pipeline with full-frame detection of every frame\n"
      "--run BENCH --iterations N runs N iterations of one benchmark's body after its set-up,\n"
      "untimed (for profilers: scripts/callgrind-detect).");
  args.option("config", "FILE", "rig to benchmark on", "config/paper-rig.yaml");
  args.option("min-time", "S", "minimum measuring time per benchmark", "0.5");
  args.option("filter", "REGEX", "only the figures whose name matches (with their baselines)");
  args.option("run", "BENCH",
              "run one benchmark untimed: detect_full_frame, detect_opencv, detect_tracking, "
              "solve_pm, solve_pm_fresh, solve_ml, render_frame, render_frame_naive");
  args.option("iterations", "N", "iterations of --run", "1");
  args.option("live-seconds", "S",
              "live figures: measuring time per configuration (two alternating passes)", "5");
  args.option("replay-runs", "N",
              "replay figure: real-time runs of 200 rendered instants in its recording", "5");
  args.flag("json", "print one JSON object on stdout instead of the table");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  const Config config = load_config(args.get("config"));
  const Rig& rig = config.rig;
  const double min_time = args.get_double("min-time");
  if (!(min_time > 0)) throw UsageError("bench: --min-time expects a positive number of seconds");
  if (rig.cameras.empty()) throw UsageError("bench: " + args.get("config") + " has no camera");
  Workloads workloads(config);

  if (args.has("run")) {
    const long long n = args.get_int("iterations");
    if (n < 0) throw UsageError("bench: --iterations expects a whole number >= 0");
    std::function<void()> body = workloads.make(args.get("run"));
    for (long long i = 0; i < n; ++i) body();
    std::cerr << "bench: ran " << n << " iterations of " << args.get("run") << "\n";
    return kExitOk;
  }
  if (args.has("iterations")) throw UsageError("bench: --iterations goes with --run");

  const std::vector<Figure> all_figures = {
      {"detect_full_frame_ms", "ms", "detect_full_frame", "opencv_threshold_ccl_moments",
       "detect_opencv", false, 1e-6},
      {"detect_tracking_ms", "ms", "detect_tracking", "full_frame_detect", "detect_full_frame",
       false, 1e-6},
      {"solve_pm_us", "us", "solve_pm", "pm_solver_built_per_frame", "solve_pm_fresh", false, 1e-3},
      {"solve_ml_us", "us", "solve_ml", "pm_on_the_same_spots", "solve_pm", false, 1e-3},
      {"render_frames_per_s", "frames/s", "render_frame", "fresh_noise_point_sampled",
       "render_frame_naive", true, 1e9},
      {"rate_filter_us", "us", "rate_filter", "ml_solve_it_follows", "solve_ml", false, 1e-3},
  };
  std::vector<Figure> figures;
  std::vector<std::string> live_names, replay_names;
  if (args.has("filter")) {
    // POSIX extended regex: libstdc++'s std::regex trips GCC 12's -Wmaybe-uninitialized in the
    // sanitized build.
    regex_t re;
    if (const int err = regcomp(&re, args.get("filter").c_str(), REG_EXTENDED | REG_NOSUB)) {
      char why[256];
      regerror(err, &re, why, sizeof why);
      throw UsageError("bench: --filter: '" + args.get("filter") +
                       "' is not a regular expression (" + why + ")");
    }
    for (const Figure& f : all_figures)
      if (regexec(&re, f.name.c_str(), 0, nullptr, 0) == 0) figures.push_back(f);
    for (const std::string& n : live_figure_names())
      if (regexec(&re, n.c_str(), 0, nullptr, 0) == 0) live_names.push_back(n);
    for (const std::string& n : replay_figure_names())
      if (regexec(&re, n.c_str(), 0, nullptr, 0) == 0) replay_names.push_back(n);
    regfree(&re);
    if (figures.empty() && live_names.empty() && replay_names.empty()) {
      std::string names;
      for (const Figure& f : all_figures) names.append(names.empty() ? "" : ", ").append(f.name);
      for (const std::string& n : live_figure_names()) names.append(", ").append(n);
      for (const std::string& n : replay_figure_names()) names.append(", ").append(n);
      throw UsageError("bench: --filter '" + args.get("filter") +
                       "' matches no figure; figures: " + names);
    }
  } else {
    figures = all_figures;
    live_names = live_figure_names();
    replay_names = replay_figure_names();
  }
  const double live_seconds = args.get_double("live-seconds");
  if (!(live_seconds > 0))
    throw UsageError("bench: --live-seconds expects a positive number of seconds");
  const long long replay_runs = args.get_int("replay-runs");
  if (replay_runs < 1 || replay_runs > 1000)
    throw UsageError("bench: --replay-runs expects a number of runs from 1 to 1000");
  std::vector<std::string> benches;
  for (const Figure& f : figures)
    for (const std::string& b : {f.bench, f.baseline_bench})
      if (std::find(benches.begin(), benches.end(), b) == benches.end()) benches.push_back(b);
  for (const std::string& b : benches) {
    std::function<void()> body = workloads.make(b);
    benchmark::RegisterBenchmark(b.c_str(), [body](benchmark::State& st) mutable {
      for (auto _ : st) body();
    })->MinTime(min_time);
  }

  Collector collector;
  int bargc = 1;
  char name[] = "planepose-bench";
  char* bargv[] = {name, nullptr};
  benchmark::Initialize(&bargc, bargv);
  if (!benches.empty()) benchmark::RunSpecifiedBenchmarks(&collector);
  benchmark::ClearRegisteredBenchmarks();
  std::string live_note;
  const std::vector<BenchRow> live_rows =
      run_live_figures(config, live_names, live_seconds, &live_note);
  for (const auto& [bench, message] : collector.errors())
    std::cerr << "bench: " << bench << " failed: " << message << "\n";

  const auto value_of = [&](const std::string& bench, const Figure& f) {
    const auto it = collector.ns().find(bench);
    if (it == collector.ns().end()) return std::nan("");
    return f.is_rate ? f.scale / it->second : it->second * f.scale;
  };
  std::vector<BenchRow> rows;
  for (const Figure& f : figures)
    rows.push_back({f.name, f.unit, f.baseline, value_of(f.bench, f), value_of(f.baseline_bench, f),
                    f.is_rate});
  rows.insert(rows.end(), live_rows.begin(), live_rows.end());
  std::string replay_note;
  const std::vector<BenchRow> replay_rows = run_replay_figures(
      config, replay_names,
      (std::filesystem::temp_directory_path() / ("planepose-bench-" + std::to_string(getpid())))
          .string(),
      static_cast<int>(replay_runs), &replay_note);
  rows.insert(rows.end(), replay_rows.begin(), replay_rows.end());
  if (args.has("json")) {
    // A benchmark that failed has no figure: its NaN is written as null, keeping the JSON valid.
    Json results = Json::array();
    for (const BenchRow& f : rows)
      results.push_back({{"name", f.name},
                         {"value", f.value},
                         {"unit", f.unit},
                         {"baseline", f.baseline},
                         {"baseline_value", f.baseline_value},
                         {"ratio", f.ratio()}});
    std::cout << json_text(Json{{"results", std::move(results)}}) << "\n";
  } else {
    std::printf("%-22s %12s %-10s %-28s %12s %8s\n", "figure", "value", "unit", "baseline",
                "baseline", "ratio");
    for (const BenchRow& f : rows)
      std::printf("%-22s %12.4g %-10s %-28s %12.4g %8.2f\n", f.name.c_str(), f.value,
                  f.unit.c_str(), f.baseline.c_str(), f.baseline_value, f.ratio());
    std::printf("(ratio > 1: better than the baseline; one core, %s)\n",
                args.get("config").c_str());
    if (const std::string note = workloads.detect_note(); !note.empty())
      std::printf("%s\n", note.c_str());
    if (!live_note.empty()) std::printf("%s\n", live_note.c_str());
    if (!replay_note.empty()) std::printf("%s\n", replay_note.c_str());
  }
  return collector.errors().empty() ? kExitOk : kExitRuntime;
}

}  // namespace planepose::app
