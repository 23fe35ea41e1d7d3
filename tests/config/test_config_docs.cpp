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

// Replaces the table between "<!-- keys: NAME -->" and "<!-- /keys -->"; false when the markers
// are missing.
bool replace_table(std::string* text, const std::string& name, const std::string& table) {
  const std::string open = "<!-- keys: " + name + " -->\n", close = "<!-- /keys -->";
  const size_t begin = text->find(open);
  if (begin == std::string::npos) return false;
  const size_t end = text->find(close, begin);
  if (end == std::string::npos) return false;
  text->replace(begin + open.size(), end - begin - open.size(), table);
  return true;
}

TEST(ConfigDocs, KeyTablesOfTheReadmeAreTheGeneratedOnes) {
  const std::string path = source_path("config/README.md");
  const std::string committed = slurp(path);
  ASSERT_FALSE(committed.empty()) << path;
  std::string generated = committed;
  for (const auto& [name, table] : config_key_tables())
    EXPECT_TRUE(replace_table(&generated, name, table))
        << path << ": no <!-- keys: " << name << " --> ... <!-- /keys --> block";
  // PLANEPOSE_UPDATE_DOCS=1 writes the generated tables into the file instead of failing.
  if (const char* update = std::getenv("PLANEPOSE_UPDATE_DOCS");
      update != nullptr && std::string(update) == "1" && generated != committed) {
    std::ofstream(path, std::ios::binary) << generated;
    GTEST_SKIP() << "rewrote the key tables of " << path;
  }
  EXPECT_EQ(generated, committed)
      << path << " differs from the tables the option schemas generate; regenerate them with "
      << "PLANEPOSE_UPDATE_DOCS=1 ctest -R ConfigDocs";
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
