#include "cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

namespace planepose::app {

ArgParser::ArgParser(std::string command, std::string usage, std::string summary)
    : command_(std::move(command)), usage_(std::move(usage)), summary_(std::move(summary)) {
  flag("help", "print this help and exit");
}

void ArgParser::option(const std::string& name, const std::string& value_name,
                       const std::string& help, const std::string& default_value) {
  specs_.push_back({name, value_name, help, default_value, true});
}

void ArgParser::flag(const std::string& name, const std::string& help) {
  specs_.push_back({name, "", help, "", false});
}

void ArgParser::required(const std::string& name, const std::string& value_name,
                         const std::string& help) {
  specs_.push_back({name, value_name, help, "", true, true});
}

void ArgParser::repeatable(const std::string& name, const std::string& value_name,
                           const std::string& help) {
  specs_.push_back({name, value_name, help + "; repeatable", "", true, false, true});
}

const ArgParser::Spec& ArgParser::spec(const std::string& name) const {
  for (const Spec& s : specs_)
    if (s.name == name) return s;
  throw std::logic_error("undeclared option --" + name);
}

bool ArgParser::parse(int argc, char** argv, int first) {
  for (int i = first; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0)
      throw UsageError(command_ + ": unexpected argument '" + arg + "' (options start with --)");
    std::string name = arg.substr(2), value;
    bool inline_value = false;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    const Spec* s = nullptr;
    for (const Spec& c : specs_)
      if (c.name == name) s = &c;
    if (s == nullptr)
      throw UsageError(command_ + ": unknown option --" + name + " (see " + command_ + " --help)");
    if (s->takes_value) {
      if (!inline_value) {
        if (i + 1 >= argc) throw UsageError(command_ + ": --" + name + " expects " + s->value_name);
        value = argv[++i];
      }
    } else if (inline_value) {
      throw UsageError(command_ + ": --" + name + " takes no value");
    }
    if (s->repeatable) {
      repeated_[name].push_back(value);
    } else if (values_.count(name)) {
      throw UsageError(command_ + ": --" + name + " given twice");
    }
    values_[name] = value;
  }
  if (has("help")) {
    std::cout << help();
    return false;
  }
  for (const Spec& s : specs_)
    if (s.required && !values_.count(s.name))
      throw UsageError(command_ + ": --" + s.name + " is required (see " + command_ + " --help)");
  return true;
}

bool ArgParser::has(const std::string& name) const {
  spec(name);
  return values_.count(name) > 0;
}

std::string ArgParser::get(const std::string& name) const {
  const auto it = values_.find(name);
  return it != values_.end() ? it->second : spec(name).default_value;
}

std::vector<std::string> ArgParser::get_all(const std::string& name) const {
  spec(name);
  const auto it = repeated_.find(name);
  return it != repeated_.end() ? it->second : std::vector<std::string>{};
}

double ArgParser::get_double(const std::string& name) const {
  const std::string v = get(name);
  errno = 0;
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || errno != 0 || !std::isfinite(d))
    throw UsageError(command_ + ": --" + name + " expects a number, got '" + v + "'");
  return d;
}

long long ArgParser::get_int(const std::string& name) const {
  const std::string v = get(name);
  errno = 0;
  char* end = nullptr;
  const long long n = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || end != v.c_str() + v.size() || errno != 0)
    throw UsageError(command_ + ": --" + name + " expects a whole number, got '" + v + "'");
  return n;
}

size_t ArgParser::get_choice(const std::string& name,
                             const std::vector<std::string>& choices) const {
  const std::string v = get(name);
  std::string listed;
  for (size_t i = 0; i < choices.size(); ++i) {
    if (choices[i] == v) return i;
    listed += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
  }
  throw UsageError(command_ + ": --" + name + " expects " + listed + ", got '" + v + "'");
}

std::string ArgParser::help() const {
  std::ostringstream o;
  o << "usage: " << usage_ << "\n\n" << summary_ << "\n\noptions:\n";
  for (const Spec& s : specs_) {
    std::string left = "  --" + s.name + (s.takes_value ? " " + s.value_name : "");
    if (left.size() < 30)
      left.resize(30, ' ');
    else
      left += "\n" + std::string(30, ' ');
    o << left << s.help;
    if (s.required) o << " (required)";
    if (!s.default_value.empty()) o << " (default " << s.default_value << ")";
    o << "\n";
  }
  return o.str();
}

}  // namespace planepose::app

#include <cstring>
#include <fstream>

namespace planepose::app {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError(path + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream o;
  o << in.rdbuf();
  if (in.bad()) throw UsageError(path + ": read error");
  return o.str();
}

void add_config_option(ArgParser& args, Need need) {
  const char* help = "rig configuration (YAML, config/README.md)";
  if (need == Need::kRequired)
    args.required("config", "FILE", help);
  else
    args.option("config", "FILE", help);
}

void add_trajectory_option(ArgParser& args, const std::string& default_name) {
  args.option("trajectory", "NAME",
              "paper-5.1, paper-5.2, static, single-axis-{pitch,yaw,roll}, or a trajectory CSV "
              "(truth.csv layout)",
              default_name);
}

Trajectory trajectory_from_arg(const std::string& arg) {
  if (auto t = Trajectory::named(arg)) return *t;
  std::ifstream probe(arg);
  if (!probe)
    throw UsageError("--trajectory: '" + arg +
                     "' is neither paper-5.1, paper-5.2, static, single-axis-{pitch,yaw,roll} "
                     "nor a readable CSV file");
  try {
    return Trajectory::from_csv(read_file(arg), arg);
  } catch (const TrajectoryError& e) {
    throw UsageError(std::string("--trajectory: ") + e.what());
  }
}

sigset_t block_stop_signals() {
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  return stop_signals;
}

const char* wait_for_stop_signal(const sigset_t& signals, int64_t wait_ns) {
  wait_ns = std::max<int64_t>(wait_ns, 1'000'000);
  const timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000),
                    static_cast<long>(wait_ns % 1'000'000'000)};
  siginfo_t info{};
  const int sig = sigtimedwait(&signals, &info, &ts);
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : nullptr;
}

}  // namespace planepose::app
