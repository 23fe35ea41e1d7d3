// libFuzzer target: the configuration loader (config.hpp) over arbitrary bytes. Every input must
// either load or end in a ConfigError that names the file, never in a crash, a hang or another
// exception; a configuration that loads must print an effective configuration that loads back to
// the same text (what the daemon runs on is what it says it runs on).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "planepose/config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::string effective;
  try {
    effective = planepose::effective_config_yaml(planepose::parse_config(text, "fuzz.yaml"));
  } catch (const planepose::ConfigError& e) {
    if (e.file() != "fuzz.yaml" || e.line() < 0) std::abort();
    return 0;
  }
  try {
    if (planepose::effective_config_yaml(planepose::parse_config(effective, "fuzz.yaml")) !=
        effective)
      std::abort();
  } catch (const planepose::ConfigError&) {
    std::abort();  // the effective configuration of a valid one must load
  }
  return 0;
}
