// The configuration's documentation and print cannot drift from the code: the key tables of
// config/README.md are the ones the modules' option schemas generate, and the effective config
// of every file in config/ is the one saved in tests/config/effective/ (the print before the
// schemas took it over, byte for byte).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "planepose/config.hpp"

namespace planepose {
namespace {

std::string source_path(const std::string& relative) {
  return std::string(PLANEPOSE_SOURCE_DIR) + "/" + relative;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The text between "<!-- keys: NAME -->" and "<!-- /keys -->": where it begins and how long
// it is; npos when the markers are missing.
std::pair<size_t, size_t> table_span(const std::string& text, const std::string& name) {
  const std::string open = "<!-- keys: " + name + " -->\n", close = "<!-- /keys -->";
  const size_t begin = text.find(open);
  if (begin == std::string::npos) return {std::string::npos, 0};
  const size_t end = text.find(close, begin);
  if (end == std::string::npos) return {std::string::npos, 0};
  return {begin + open.size(), end - begin - open.size()};
}

TEST(ConfigDocs, KeyTablesOfTheReadmeAreTheGeneratedOnes) {
  const std::string path = source_path("config/README.md");
  const std::string committed = slurp(path);
  ASSERT_FALSE(committed.empty()) << path;
  std::string generated = committed;
  for (const auto& [name, table] : config_key_tables()) {
    const auto [at, length] = table_span(generated, name);
    if (at == std::string::npos) {
      ADD_FAILURE() << path << ": no <!-- keys: " << name << " --> ... <!-- /keys --> block";
      continue;
    }
    EXPECT_EQ(generated.substr(at, length), table)
        << path << ": the `" << name << "` table differs from the one its option schema "
        << "generates; regenerate the tables with PLANEPOSE_UPDATE_DOCS=1 ctest -R ConfigDocs";
    generated.replace(at, length, table);
  }
  // PLANEPOSE_UPDATE_DOCS=1 writes the generated tables into the file instead of failing.
  if (const char* update = std::getenv("PLANEPOSE_UPDATE_DOCS");
      update != nullptr && std::string(update) == "1" && generated != committed) {
    std::ofstream(path, std::ios::binary) << generated;
    GTEST_SKIP() << "rewrote the key tables of " << path;
  }
}

class EffectiveConfig : public ::testing::TestWithParam<const char*> {};

TEST_P(EffectiveConfig, IsByteIdenticalToTheSavedPrint) {
  const std::string name = GetParam();
  const std::string file = source_path("config/" + name + ".yaml");
  std::string printed = effective_config_yaml(load_config(file));
  // The print names the file as it was given; the saved one was given as config/NAME.yaml.
  const size_t at = printed.find(file);
  ASSERT_NE(at, std::string::npos);
  printed.replace(at, file.size(), "config/" + name + ".yaml");
  EXPECT_EQ(printed, slurp(source_path("tests/config/effective/" + name + ".yaml")));
}

INSTANTIATE_TEST_SUITE_P(Files, EffectiveConfig,
                         ::testing::Values("paper-rig", "paper-sim", "hall-example"),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

}  // namespace
}  // namespace planepose
