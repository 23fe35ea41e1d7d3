// Command-line parsing shared by the subcommands: long options only, each listed in --help.
#pragma once

#include <signal.h>

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace planepose::app {

// Bad usage: the message names the option and what was expected; main turns it into exit 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Exit codes of docs/cli.md.
constexpr int kExitOk = 0;
constexpr int kExitUsage = 2;
constexpr int kExitRuntime = 3;

class ArgParser {
 public:
  ArgParser(std::string command, std::string usage, std::string summary);
  // An option that takes a value ("--name VALUE" or "--name=VALUE").
  void option(const std::string& name, const std::string& value_name, const std::string& help,
              const std::string& default_value = "");
  void flag(const std::string& name, const std::string& help);
  // An option that parse() demands ("CMD: --NAME is required"), marked so in --help.
  void required(const std::string& name, const std::string& value_name, const std::string& help);
  // An option that may be given many times; get_all() returns its values in order.
  void repeatable(const std::string& name, const std::string& value_name, const std::string& help);
  // Parses argv[first..]; throws UsageError. Returns false when --help was asked (printed).
  bool parse(int argc, char** argv, int first);

  bool has(const std::string& name) const;
  std::string get(const std::string& name) const;                   // value or default
  std::vector<std::string> get_all(const std::string& name) const;  // a repeatable's values
  double get_double(const std::string& name) const;
  long long get_int(const std::string& name) const;
  // The index of the value (or default) in choices; UsageError listing them otherwise.
  size_t get_choice(const std::string& name, const std::vector<std::string>& choices) const;
  std::string help() const;

 private:
  struct Spec {
    std::string name, value_name, help, default_value;
    bool takes_value = false;
    bool required = false;
    bool repeatable = false;
  };
  const Spec& spec(const std::string& name) const;
  std::string command_, usage_, summary_;
  std::vector<Spec> specs_;
  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> repeated_;
};

}  // namespace planepose::app

#include "planepose/trajectory.hpp"

namespace planepose::app {

// Blocks SIGINT and SIGTERM in the calling thread and returns them as a set, for a command that
// takes them synchronously (sigtimedwait). Call it before any thread exists, so that every
// thread started later inherits the mask.
sigset_t block_stop_signals();
// Waits up to wait_ns (at least 1 ms) for one of `signals`: its name ("SIGINT", "SIGTERM"),
// or nullptr when the time ran out first.
const char* wait_for_stop_signal(const sigset_t& signals, int64_t wait_ns);

// Whole file as text; UsageError naming the file when it cannot be read.
std::string read_file(const std::string& path);
// --trajectory NAME|FILE: a named motion, else a trajectory CSV (errors name file and line).
Trajectory trajectory_from_arg(const std::string& arg);
// Declares --config FILE, the rig configuration (YAML) that most commands start from.
enum class Need { kRequired, kOptional };
void add_config_option(ArgParser& args, Need need);
// Declares --trajectory with the names trajectory_from_arg knows.
void add_trajectory_option(ArgParser& args, const std::string& default_name);

}  // namespace planepose::app
