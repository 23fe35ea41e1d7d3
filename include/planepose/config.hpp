// The one YAML loader of planepose: reads a rig configuration, rejects what is wrong at start-up
// with a message naming the file, line and key, and prints the effective configuration.
#pragma once

#include "planepose/acquire.hpp"
#include "planepose/associate.hpp"
#include "planepose/image.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/pipeline.hpp"
#include "planepose/record.hpp"
#include "planepose/render.hpp"
#include "planepose/rig.hpp"
#include "planepose/solver.hpp"

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace planepose {

struct Config {
  std::string source;  // file it came from
  Rig rig;
  SolverOptions solver;
  DetectorOptions detector;
  AssociationOptions association;
  // pairing.tolerance_us is pipeline.tolerance_us; frame_period_ns follows the cameras.
  PipelineOptions pipeline;
  AcquisitionOptions acquisition;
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
// Blocks of a rig file as the effective configuration writes them, one line each, without the
// indentation of their place (`calibrate` puts them into a user's file in place of the old
// ones): a transform (KEY, translation_mm, rotation), a camera's intrinsics and distortion
// lines, and the target's disks list.
std::vector<std::string> transform_yaml(const std::string& key, const Rigid3& t);
std::string intrinsics_yaml(const CameraModel& model);
std::string distortion_yaml(const CameraModel& model);
std::vector<std::string> disks_yaml(const Target& target);
// The Markdown key tables of the sections the modules declare (options.hpp), by section name,
// as config/README.md carries them.
std::vector<std::pair<std::string, std::string>> config_key_tables();

}  // namespace planepose
