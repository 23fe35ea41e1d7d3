#include "cli.hpp"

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
    if (values_.count(name)) throw UsageError(command_ + ": --" + name + " given twice");
    values_[name] = value;
  }
  if (has("help")) {
    std::cout << help();
    return false;
  }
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

}  // namespace planepose::app
