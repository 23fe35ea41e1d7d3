// The one YAML loader of planepose: reads a rig configuration, rejects what is wrong at start-up
// with a message naming the file, line and key, and prints the effective configuration.
#pragma once

#include "planepose/acquire.hpp"
#include "planepose/associate.hpp"
#include "planepose/image.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/render.hpp"
#include "planepose/rig.hpp"
#include "planepose/solver.hpp"

#include <stdexcept>
#include <string>

namespace planepose {

// Pairing of the cameras' frames into one measurement instant.
struct PairingOptions {
  double tolerance_us = 500.0;  // frames further apart than this never pair
  std::string check() const;
};

struct LcmOptions {
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::string pose_channel = "PLANEPOSE_POSE";
  std::string spots_channel = "PLANEPOSE_SPOTS";
  std::string health_channel = "PLANEPOSE_HEALTH";
  std::string truth_channel = "PLANEPOSE_TRUTH";
  std::string check() const;
};

// Recording (`planepose run --record DIR`, record.hpp): the writer's budget and pace.
struct RecordOptions {
  int64_t max_bytes = 0;                   // all files of a recording together; 0: no limit
  int64_t min_free_bytes = 1'073'741'824;  // free space the recording leaves on the disk
  int64_t rotate_bytes = 1'073'741'824;    // a new file once the current one is this big
  int queue_frames = 32;                   // frame buffers per camera in the writer's queue
  int queue_messages = 1024;               // outputs (poses, spots, health) waiting
  double flush_period_s = 0.5;             // written data reaches the kernel this often
  std::string check() const;
};

// What the simulated rig renders and what the Monte Carlo study perturbs by default.
struct SimulationOptions {
  double spot_sigma_px = 1.5;
  double spot_peak_dn = 200.0;
  double background_dn = 10.0;
  double read_noise_dn = 3.0;
  double noise_3d_mm = 2.0;      // montecarlo default 3D spot noise (per in-wall axis)
  double noise_px = 0.0;         // montecarlo default image-coordinate noise
  double frame_rate_hz = 100.0;  // common time grid of the simulated cameras
  double duration_s = 10.0;
  // Sensor model and distractors of the renderer (render.hpp; levels on the 8-bit scale).
  double gain_dn_per_e = 0.05;  // shot noise: variance = gain * signal
  double gradient_x_dn = 4.0;   // background change across the image width (key gradient_dn)
  double gradient_y_dn = 2.0;   // ... and height
  double hot_pixel_fraction = 0.0;
  double hot_pixel_dn = 100.0;
  double drop_probability = 0.0;  // laser flicker, per spot and frame
  PlumeOptions plumes;
  GlintOptions glints;
  ReflectionOptions reflections;
  std::vector<WallOcclusion> occlusions;
  std::string check() const;
  // The renderer's options for this section (accuracy settings at their defaults).
  RenderOptions render_options() const;
};

struct Config {
  std::string source;  // file it came from
  Rig rig;
  SolverOptions solver;
  DetectorOptions detector;
  AssociationOptions association;
  PipelineOptions pipeline;  // tolerance_us and frame_period_ns follow pairing and the cameras
  AcquisitionOptions acquisition;
  PairingOptions pairing;
  LcmOptions lcm;
  RecordOptions record;
  SimulationOptions simulation;
  // Tolerances of the target checks, kept for the effective-config print.
  double coplanarity_tolerance_deg = 0.01;
  double min_disk_angle_deg = 10.0;
};

// Thrown at start-up only. what() is the full message: "FILE:LINE: key 'a.b': what was expected".
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, int line, std::string key, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }  // 1-based; 0 when not tied to a line
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
};

Config load_config(const std::string& path);
// Parses YAML text; `name` stands for the file in messages.
Config parse_config(const std::string& yaml_text, const std::string& name);
// The configuration as loaded, defaults filled in, as YAML that load_config accepts again.
std::string effective_config_yaml(const Config& config);

}  // namespace planepose
