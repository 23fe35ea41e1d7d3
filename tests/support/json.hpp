// A strict little JSON reader for the tests that check the JSON output of the commands
// (docs/cli.md): enough to check shapes and read numbers, with the offset of the first error.
#pragma once

#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace planepose::testing {

struct Json {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject } type = Type::kNull;
  bool b = false;
  double n = 0;
  std::string s;
  std::vector<Json> a;
  std::map<std::string, Json> o;
  const Json& at(const std::string& key) const {
    static const Json missing;
    const auto it = o.find(key);
    return it == o.end() ? missing : it->second;
  }
  bool has(const std::string& key) const { return o.count(key) > 0; }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string& text) : t_(text) {}
  // Throws std::runtime_error at the first character that is not JSON.
  Json document() {
    Json v = value();
    space();
    if (i_ != t_.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("JSON: " + what + " at offset " + std::to_string(i_));
  }
  void space() {
    while (i_ < t_.size() && (t_[i_] == ' ' || t_[i_] == '\n' || t_[i_] == '\t' || t_[i_] == '\r'))
      ++i_;
  }
  bool eat(char c) {
    space();
    if (i_ < t_.size() && t_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail(std::string("expected '") + c + "'");
  }
  std::string string() {
    expect('"');
    std::string out;
    while (i_ < t_.size() && t_[i_] != '"') {
      if (t_[i_] == '\\') {
        ++i_;
        if (i_ >= t_.size()) fail("bad escape");
        if (t_[i_] == 'u') {
          out += '?';
          i_ += 4;
        } else {
          out += t_[i_];
        }
      } else {
        out += t_[i_];
      }
      ++i_;
    }
    expect('"');
    return out;
  }
  Json value() {
    space();
    if (i_ >= t_.size()) fail("unexpected end");
    Json v;
    const char c = t_[i_];
    if (c == '{') {
      v.type = Json::Type::kObject;
      ++i_;
      if (eat('}')) return v;
      do {
        const std::string key = string();
        expect(':');
        if (v.o.count(key)) fail("duplicate key " + key);
        v.o[key] = value();
      } while (eat(','));
      expect('}');
    } else if (c == '[') {
      v.type = Json::Type::kArray;
      ++i_;
      if (eat(']')) return v;
      do v.a.push_back(value());
      while (eat(','));
      expect(']');
    } else if (c == '"') {
      v.type = Json::Type::kString;
      v.s = string();
    } else if (t_.compare(i_, 4, "true") == 0 || t_.compare(i_, 5, "false") == 0) {
      v.type = Json::Type::kBool;
      v.b = t_[i_] == 't';
      i_ += v.b ? 4 : 5;
    } else if (t_.compare(i_, 4, "null") == 0) {
      i_ += 4;
    } else {
      const char* begin = t_.c_str() + i_;
      char* end = nullptr;
      v.n = std::strtod(begin, &end);
      if (end == begin || (*begin != '-' && (*begin < '0' || *begin > '9'))) fail("not a value");
      v.type = Json::Type::kNumber;
      i_ += static_cast<size_t>(end - begin);
    }
    return v;
  }
  const std::string& t_;
  size_t i_ = 0;
};

}  // namespace planepose::testing
