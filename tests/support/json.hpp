// The JSON reader of the tests that check the commands' JSON output (docs/cli.md): nlohmann's
// parser, strict (it throws at the first character that is not JSON), and also refusing a key
// repeated in one object, which nlohmann would otherwise let overwrite the first.
#pragma once

#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace planepose::testing {

using Json = nlohmann::json;

// The whole text as one JSON document; throws nlohmann::json::exception when it is not.
inline Json parse_json(const std::string& text) {
  std::vector<std::set<std::string>> keys;  // one set per open object
  const Json::parser_callback_t no_repeated_keys = [&](int, Json::parse_event_t event,
                                                       Json& parsed) {
    if (event == Json::parse_event_t::object_start) keys.emplace_back();
    if (event == Json::parse_event_t::object_end) keys.pop_back();
    if (event == Json::parse_event_t::key && !keys.back().insert(parsed.get<std::string>()).second)
      throw std::runtime_error("JSON: repeated key " + parsed.dump());
    return true;
  };
  return Json::parse(text, no_repeated_keys);
}

}  // namespace planepose::testing
