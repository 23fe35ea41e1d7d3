// CSV helpers of the imageio library (image folders, pose CSV) and of the calibration inputs:
// strict line splitting and number parsing that throw ImageIoError with the file and line.
#pragma once

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "planepose/imageio.hpp"

namespace planepose::csv {

inline std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  size_t i = 0;
  while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
  return s.substr(i);
}

inline std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string::npos ? comma : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

// Lines of a CSV text with their 1-based numbers; blank lines are skipped.
template <class Fn>
inline void for_each_line(const std::string& text, Fn&& fn) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (trim(line).empty()) continue;
    fn(n, split(line));
  }
}

inline bool parse_int(const std::string& s, int64_t* v) {
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  const auto r = std::from_chars(b, e, *v);
  return b != e && r.ec == std::errc() && r.ptr == e;
}

inline bool parse_double(const std::string& s, double* v) {
  const char* b = s.data();
  const char* e = b + s.size();
  if (b != e && *b == '+') ++b;
  const auto r = std::from_chars(b, e, *v);
  return b != e && r.ec == std::errc() && r.ptr == e && std::isfinite(*v);
}

template <size_t N>
inline void check_header(const std::vector<std::string>& cells, const char* const (&columns)[N],
                         const std::string& source, int line) {
  std::string expected;
  for (size_t i = 0; i < N; ++i) {
    if (i) expected += ',';
    expected += columns[i];
  }
  for (size_t i = 0; i < N; ++i)
    if (i >= cells.size() || cells[i] != columns[i])
      throw ImageIoError(source, line,
                         "expected the header " + expected + "; column " + std::to_string(i + 1) +
                             " is '" + (i < cells.size() ? cells[i] : "") + "'");
}

inline std::string shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// The whole file as text; ImageIoError when it cannot be read.
inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ImageIoError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream o;
  o << in.rdbuf();
  if (in.bad()) throw ImageIoError(path, 0, "read error");
  return o.str();
}

}  // namespace planepose::csv
