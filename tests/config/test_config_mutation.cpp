// 2000 random mutations of every configuration file in config/: keys added, deleted and
// duplicated, values of the wrong type, non-finite and out of range, huge lists, deep nesting,
// bytes that are not UTF-8 text, and truncation. Each is edited into the file's text at a node
// that yaml-cpp located, so that the test knows the key path and line the loader must name. A
// mutation that makes the file invalid must give a ConfigError (nothing else, no crash, no hang:
// ctest's timeout) that names this file, the mutated line or the line of the key it blames, and
// that key or one enclosing it; a mutation that leaves a valid file (a deleted optional key, an
// unbounded number) must load, and its effective configuration must load back to itself. A
// sample of the invalid files goes through `planepose run --check-config` as well: exit code 2,
// the file:line and the key on stderr.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include "planepose/config.hpp"
#include "support/run_binary.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

namespace fs = std::filesystem;
using testing::run_planepose;
using testing::scratch_dir;
using testing::slurp;

constexpr int kMutationsPerFile = 2000;
constexpr int kCliSamplesPerFile = 12;

// A node of the file: its key path as the loader spells it ("cameras[1].intrinsics.fx"), where
// it starts in the text, and the line the loader blames for it (a map value: its key's line).
struct Site {
  std::string path;
  int line = 0;      // 1-based line the loader blames
  int own_line = 0;  // 1-based line where the node itself starts
  size_t pos = 0;    // byte offset of the node's first character
  size_t len = 0;    // scalar or flow collection: its length in the text (0: unknown)
  enum Kind { kScalar, kFlowSeq, kFlowMap, kBlock } kind = kBlock;
  bool numeric = false;  // a plain scalar that reads as a number
  // A map entry whose key starts its line (a block map, not a list item's first key).
  bool entry_starts_line = false;
  size_t key_pos = 0, key_column = 0;
};

bool is_number(const std::string& s) {
  if (s.empty()) return false;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

// The end (one past) of the flow collection that opens at `pos`, skipping quoted strings; npos
// when it does not close.
size_t flow_end(const std::string& text, size_t pos) {
  int depth = 0;
  for (size_t i = pos; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '"' || c == '\'') {
      const size_t close = text.find(c, i + 1);
      if (close == std::string::npos) return std::string::npos;
      i = close;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if (c == ']' || c == '}') {
      if (--depth == 0) return i + 1;
    }
  }
  return std::string::npos;
}

class SiteCollector {
 public:
  explicit SiteCollector(const std::string& text) : text_(text) {}

  void walk(const YAML::Node& n, const std::string& path, int blame_line, bool entry,
            size_t key_pos, size_t key_column) {
    Site s;
    s.path = path;
    s.line = blame_line;
    s.own_line = n.Mark().line + 1;
    s.pos = static_cast<size_t>(n.Mark().pos);
    if (entry) {
      s.key_pos = key_pos;
      s.key_column = key_column;
      const size_t line_start = text_.rfind('\n', key_pos == 0 ? 0 : key_pos - 1);
      const size_t from = line_start == std::string::npos || key_pos == 0 ? 0 : line_start + 1;
      s.entry_starts_line =
          text_.find_first_not_of(' ', from) == key_pos && key_column == key_pos - from;
    }
    if (n.IsScalar()) {
      s.kind = Site::kScalar;
      const char c = s.pos < text_.size() ? text_[s.pos] : '\0';
      if (c == '"' || c == '\'') {
        const size_t close = text_.find(c, s.pos + 1);
        s.len = close == std::string::npos ? 0 : close + 1 - s.pos;
      } else if (text_.compare(s.pos, n.Scalar().size(), n.Scalar()) == 0) {
        s.len = n.Scalar().size();
        s.numeric = is_number(n.Scalar());
      }
    } else if ((n.IsSequence() || n.IsMap()) && s.pos < text_.size() &&
               (text_[s.pos] == '[' || text_[s.pos] == '{')) {
      s.kind = text_[s.pos] == '[' ? Site::kFlowSeq : Site::kFlowMap;
      const size_t end = flow_end(text_, s.pos);
      s.len = end == std::string::npos ? 0 : end - s.pos;
    }
    if (!path.empty() && !n.IsNull()) {
      sites.push_back(s);
      blame[path] = blame_line;
    }
    if (n.IsMap()) {
      for (auto it = n.begin(); it != n.end(); ++it) {
        const std::string name = it->first.Scalar();
        const std::string child = path.empty() ? name : path + "." + name;
        walk(it->second, child, it->first.Mark().line + 1, true,
             static_cast<size_t>(it->first.Mark().pos),
             static_cast<size_t>(it->first.Mark().column));
      }
    } else if (n.IsSequence()) {
      for (size_t i = 0; i < n.size(); ++i)
        walk(n[i], path + "[" + std::to_string(i) + "]", n[i].Mark().line + 1, false, 0, 0);
    }
  }

  std::vector<Site> sites;
  std::map<std::string, int> blame;  // path -> the line the loader blames for it

 private:
  const std::string& text_;
};

// The path itself and every path enclosing it: "a.b[2].c", "a.b[2]", "a.b", "a".
std::vector<std::string> self_and_ancestors(const std::string& path) {
  std::vector<std::string> out{path};
  for (size_t i = path.size(); i-- > 0;)
    if (path[i] == '.' || path[i] == '[') out.push_back(path.substr(0, i));
  return out;
}

int line_at(const std::string& text, size_t pos) {
  return 1 +
         static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

// One mutated file and what the loader must say about it.
struct Mutation {
  std::string kind;
  std::string text;
  bool must_fail = true;  // false: it may also be a valid configuration
  // Where the loader must point: `path` or a key enclosing it (empty: any key, or none), on
  // `line` or on the line of the key it names (0: any line >= 1).
  std::string path;
  int line = 0;
  bool key_required = true;  // false: a file-level error (YAML syntax, bytes) may name no key
};

// Whether an error about `key` is an answer to a mutation at `path`: the key itself, one that
// encloses it, or an element inside it (a list of wrong length is refused at its first bad
// element). A number that is in range on its own may break a check across keys (two disks made
// parallel, a beam made equal to another): that check names a key of the same section.
bool names_the_mutation(const Mutation& m, const std::string& key) {
  const std::vector<std::string> up = self_and_ancestors(m.path);
  if (std::find(up.begin(), up.end(), key) != up.end()) return true;
  if (key.rfind(m.path, 0) == 0 && (key[m.path.size()] == '.' || key[m.path.size()] == '['))
    return true;
  const auto section = [](const std::string& p) { return p.substr(0, p.find_first_of(".[")); };
  return m.kind == "number out of range" && section(key) == section(m.path);
}

class Mutator {
 public:
  Mutator(const std::string& text, const SiteCollector& c, uint32_t seed)
      : text_(text), sites_(c.sites), rng_(seed) {}

  Mutation next() {
    for (;;) {
      const int kind = pick(0, 11);
      Mutation m;
      if (make(kind, &m)) return m;
    }
  }

 private:
  int pick(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  const Site* any_site(bool (*ok)(const Site&)) {
    for (int tries = 0; tries < 200; ++tries) {
      const Site& s = sites_[static_cast<size_t>(pick(0, static_cast<int>(sites_.size()) - 1))];
      if (ok(s)) return &s;
    }
    return nullptr;
  }
  std::string replaced(const Site& s, const std::string& with) const {
    return text_.substr(0, s.pos) + with + text_.substr(s.pos + s.len);
  }
  size_t line_start(size_t pos) const {
    const size_t nl = pos == 0 ? std::string::npos : text_.rfind('\n', pos - 1);
    return nl == std::string::npos ? 0 : nl + 1;
  }
  size_t line_end(size_t pos) const {  // one past the line's '\n' (or the text's end)
    const size_t nl = text_.find('\n', pos);
    return nl == std::string::npos ? text_.size() : nl + 1;
  }

  bool make(int kind, Mutation* m) {
    static const auto scalar = [](const Site& s) { return s.kind == Site::kScalar && s.len > 0; };
    static const auto number = [](const Site& s) {
      return s.kind == Site::kScalar && s.len > 0 && s.numeric;
    };
    static const auto flow = [](const Site& s) {
      return (s.kind == Site::kFlowSeq || s.kind == Site::kFlowMap) && s.len > 0;
    };
    static const auto flow_seq = [](const Site& s) {
      return s.kind == Site::kFlowSeq && s.len > 0;
    };
    static const auto block_entry = [](const Site& s) { return s.entry_starts_line; };
    static const auto scalar_entry = [](const Site& s) {
      return s.entry_starts_line && s.kind == Site::kScalar && s.len > 0 && s.own_line == s.line;
    };
    const Site* s = nullptr;
    switch (kind) {
      case 0: {  // an unknown key, inserted before an entry of a block map
        if (!(s = any_site(block_entry))) return false;
        const size_t at = line_start(s->key_pos);
        const size_t dot = s->path.rfind('.');
        const std::string name = "zz_mutant_key";
        m->kind = "unknown key";
        m->text = text_.substr(0, at) + std::string(s->key_column, ' ') + name + ": 1\n" +
                  text_.substr(at);
        m->path = dot == std::string::npos ? name : s->path.substr(0, dot) + "." + name;
        m->line = s->line;
        return true;
      }
      case 1: {  // a key given twice
        if (!(s = any_site(scalar_entry))) return false;
        const size_t from = line_start(s->key_pos), to = line_end(s->key_pos);
        std::string copy = text_.substr(from, to - from);
        if (copy.back() != '\n') copy += '\n';
        m->kind = "duplicate key";
        m->text =
            text_.substr(0, to) + (text_[to - 1] == '\n' ? "" : "\n") + copy + text_.substr(to);
        m->path = s->path;
        m->line = s->line + 1;
        return true;
      }
      case 2: {  // a map where a scalar belongs
        if (!(s = any_site(scalar))) return false;
        m->kind = "map for scalar";
        m->text = replaced(*s, "{zz_mutant: 1}");
        m->path = s->path;
        m->line = s->own_line;
        return true;
      }
      case 3: {  // a non-finite number
        if (!(s = any_site(number))) return false;
        static const char* kValues[] = {".nan", ".inf", "-.inf", "1e999", "-1e999"};
        m->kind = "non-finite number";
        m->text = replaced(*s, kValues[pick(0, 4)]);
        m->path = s->path;
        m->line = s->own_line;
        return true;
      }
      case 4: {  // a word where a number belongs
        if (!(s = any_site(number))) return false;
        m->kind = "word for number";
        m->text = replaced(*s, "zz_mutant");
        m->path = s->path;
        m->line = s->own_line;
        return true;
      }
      case 5: {  // a scalar where a list or map belongs
        if (!(s = any_site(flow))) return false;
        m->kind = "scalar for list";
        m->text = replaced(*s, "zz_mutant");
        m->path = s->path;
        m->line = s->own_line;
        return true;
      }
      case 6: {  // a huge list
        if (!(s = any_site(flow_seq))) return false;
        const std::string inner = text_.substr(s->pos + 1, s->len - 2);
        const std::string first = inner.substr(0, inner.find(','));
        std::string big = "[";
        const int n = pick(1000, 50000);
        for (int i = 0; i < n; ++i) big += (i ? ", " : "") + (first.empty() ? "0" : first);
        big += "]";
        m->kind = "huge list";
        m->text = replaced(*s, big);
        m->must_fail = false;  // a list of any length may be allowed
        m->path = s->path;
        m->line = s->own_line;
        return true;
      }
      case 7: {  // deep nesting where a scalar was
        if (!(s = any_site(scalar))) return false;
        const int depth = pick(0, 1) ? pick(2, 64) : pick(1000, 100000);
        const bool maps = pick(0, 1) == 1;
        std::string deep;
        for (int i = 0; i < depth; ++i) deep += maps ? "{a: " : "[";
        deep += "1";
        for (int i = 0; i < depth; ++i) deep += maps ? "}" : "]";
        m->kind = "deep nesting";
        m->text = replaced(*s, deep);
        m->path = s->path;
        m->line = s->own_line;
        m->key_required = false;  // a nesting depth names no key
        return true;
      }
      case 8: {  // bytes that are not UTF-8 text, anywhere
        static const std::string kBad[] = {"\xff",
                                           "\xc0\x80",
                                           "\xed\xa0\x80",
                                           "\x80",
                                           "\xe2\x82",
                                           "\xf5\x80\x80\x80",
                                           std::string(1, '\x01'),
                                           "\x7f",
                                           std::string(1, '\0')};
        const size_t at = static_cast<size_t>(pick(0, static_cast<int>(text_.size())));
        // Not inside a UTF-8 sequence of the file (its comments hold a few): before a lead byte.
        size_t p = at;
        while (p < text_.size() && (static_cast<unsigned char>(text_[p]) & 0xc0) == 0x80) ++p;
        m->kind = "not UTF-8";
        m->text = text_.substr(0, p) + kBad[pick(0, 8)] + text_.substr(p);
        m->path.clear();
        m->line = line_at(text_, p);
        m->key_required = false;
        return true;
      }
      case 9: {  // an entry deleted with its block
        if (!(s = any_site(block_entry))) return false;
        const size_t from = line_start(s->key_pos);
        size_t to = line_end(s->key_pos);
        while (to < text_.size()) {
          const size_t e = line_end(to);
          const std::string line = text_.substr(to, e - to);
          const size_t first = line.find_first_not_of(" \n");
          if (first == std::string::npos || line[first] == '#' || first > s->key_column)
            to = e;  // blank, a comment, or deeper: still this entry's
          else
            break;
        }
        m->kind = "deleted key";
        m->text = text_.substr(0, from) + text_.substr(to);
        m->must_fail = false;  // an optional key
        m->path.clear();       // a missing key is blamed on its map or on what needs it
        m->line = 0;
        return true;
      }
      case 10: {  // a number out of any range
        if (!(s = any_site(number))) return false;
        static const char* kValues[] = {"-1", "0", "1e30", "-1e30", "1e-300", "123456789012"};
        m->kind = "number out of range";
        m->text = replaced(*s, kValues[pick(0, 5)]);
        m->must_fail = false;
        m->path = s->path;
        m->line = s->own_line;
        return true;
      }
      case 11: {  // the file cut short
        const size_t at = static_cast<size_t>(pick(0, static_cast<int>(text_.size()) - 1));
        m->kind = "truncated";
        m->text = text_.substr(0, at);
        m->must_fail = false;  // a cut at a section's end can leave a valid file
        m->path.clear();
        m->line = 0;
        m->key_required = false;
        return true;
      }
    }
    return false;
  }

  const std::string& text_;
  const std::vector<Site>& sites_;
  std::mt19937 rng_;
};

uint32_t seed() {
  const char* s = std::getenv("PLANEPOSE_MUTATION_SEED");
  return s != nullptr && *s != '\0' ? static_cast<uint32_t>(std::strtoul(s, nullptr, 10))
                                    : 20261218u;
}

class ConfigMutation : public ::testing::TestWithParam<const char*> {};

TEST_P(ConfigMutation, EveryMutationIsNamedOrLoads) {
  const fs::path source = fs::path(PLANEPOSE_SOURCE_DIR) / "config" / GetParam();
  const std::string text = slurp(source);
  ASSERT_FALSE(text.empty()) << source;
  ASSERT_NO_THROW(parse_config(text, source.string())) << "the unmutated file must load";
  SiteCollector sites(text);
  sites.walk(YAML::Load(text), "", 0, false, 0, 0);
  ASSERT_GT(sites.sites.size(), 50u);
  const uint32_t s = seed();
  std::printf("[mutation] %s: %zu nodes, seed %u (PLANEPOSE_MUTATION_SEED)\n", GetParam(),
              sites.sites.size(), s);
  Mutator mutator(text, sites, s);
  const fs::path dir = scratch_dir() / "mutations";
  fs::create_directories(dir);
  std::map<std::string, std::pair<int, int>> counts;  // kind -> (rejected, loaded)
  int cli_samples = 0;
  for (int i = 0; i < kMutationsPerFile; ++i) {
    const Mutation m = mutator.next();
    const std::string path = (dir / (std::to_string(i) + "-" + GetParam())).string();
    {
      std::ofstream out(path, std::ios::binary);
      out << m.text;
    }
    const std::string what = "mutation " + std::to_string(i) + " (" + m.kind + " at '" + m.path +
                             "', line " + std::to_string(m.line) + ") in " + path;
    bool rejected = false;
    try {
      const Config cfg = load_config(path);
      // A valid file: what it means reads back to itself.
      const std::string effective = effective_config_yaml(cfg);
      const Config again = parse_config(effective, path);  // same name: same header line
      EXPECT_EQ(effective_config_yaml(again), effective) << what;
    } catch (const ConfigError& e) {
      rejected = true;
      const std::string msg = e.what();
      EXPECT_EQ(e.file(), path) << what << ": " << msg;
      EXPECT_EQ(msg.rfind(path + ":", 0), 0u) << what << ": " << msg;
      const bool empty_file = m.text.find_first_not_of(" \n") == std::string::npos ||
                              msg.find("is empty") != std::string::npos;
      if (!empty_file) {
        EXPECT_GE(e.line(), 1) << what << ": " << msg;
        EXPECT_EQ(msg.rfind(path + ":" + std::to_string(e.line()) + ": ", 0), 0u)
            << what << ": " << msg;
      }
      if (m.key_required && !empty_file) {
        EXPECT_FALSE(e.key().empty()) << what << ": " << msg;
      }
      if (!m.path.empty() && !e.key().empty()) {
        EXPECT_TRUE(names_the_mutation(m, e.key()))
            << what << ": the error names another key: " << msg;
        const auto blamed = sites.blame.find(e.key());
        const int key_line = blamed == sites.blame.end() ? -1 : blamed->second;
        EXPECT_TRUE(e.line() == m.line || e.line() == key_line) << what << ": " << msg;
      } else if (m.line > 0) {
        EXPECT_EQ(e.line(), m.line) << what << ": " << msg;
      }
      if (m.kind == "not UTF-8") {
        EXPECT_NE(msg.find("expected UTF-8 text"), std::string::npos) << what << ": " << msg;
      }
      // A sample through the command line, as a user meets it.
      if (cli_samples < kCliSamplesPerFile && i % 7 == 0) {
        ++cli_samples;
        const testing::Outcome r = run_planepose("run --check-config --config " + path);
        EXPECT_EQ(r.code, 2) << what << ": " << r.err;
        EXPECT_NE(r.err.find(msg), std::string::npos) << what << ": " << r.err;
      }
    } catch (const std::exception& e) {
      ADD_FAILURE() << what << ": not a ConfigError: " << e.what();
    }
    if (m.must_fail) {
      EXPECT_TRUE(rejected) << what << ": loaded as a valid configuration";
    }
    (rejected ? counts[m.kind].first : counts[m.kind].second) += 1;
    fs::remove(path);
    if (::testing::Test::HasFailure()) break;  // the first one says it; the rest would repeat
  }
  for (const auto& [kind, c] : counts)
    std::printf("[mutation]   %-20s rejected %4d  loaded %4d\n", kind.c_str(), c.first, c.second);
  EXPECT_EQ(cli_samples, kCliSamplesPerFile);
}

INSTANTIATE_TEST_SUITE_P(Files, ConfigMutation,
                         ::testing::Values("paper-rig.yaml", "paper-sim.yaml", "hall-example.yaml"),
                         [](const ::testing::TestParamInfo<const char*>& p) {
                           std::string n = p.param;
                           n = n.substr(0, n.find('.'));
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

}  // namespace
}  // namespace planepose
