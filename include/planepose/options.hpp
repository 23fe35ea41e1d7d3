// Option schemas: each module declares the keys of its config section once, next to its
// options struct (key, member, rule, one-line doc), and everything else follows from that
// declaration: the struct's check(), the loader's reading and key list, the effective-config
// print and the key tables of config/README.md. Pure data and functions, no YAML: the config
// layer composes the sections, the modules stay free of it.
#pragma once

#include <cstdint>
#include <functional>
#include <iterator>
#include <limits>
#include <span>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "planepose/core.hpp"

namespace planepose {

// Where a number must lie. Bounds are inclusive unless open; infinite bounds are absent.
// Non-finite values never pass a rule with a bound.
struct OptionRule {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  const char* noun = nullptr;  // "angle", "probability"; else "number" or "integer"
  const char* note = nullptr;  // appended in parentheses: "0: no limit"
  bool finite = false;         // any finite number (no bounds)

  bool bounded() const {
    return lo > -std::numeric_limits<double>::infinity() ||
           hi < std::numeric_limits<double>::infinity();
  }
  bool checks() const { return finite || bounded(); }
};

// The usual rules.
inline OptionRule any_value() {
  return {};
}
inline OptionRule finite_number() {
  OptionRule r;
  r.noun = "finite number";
  r.finite = true;
  return r;
}
inline OptionRule positive(const char* note = nullptr) {
  return {0.0, std::numeric_limits<double>::infinity(), true, false, nullptr, note};
}
inline OptionRule at_least(double lo, const char* note = nullptr) {
  return {lo, std::numeric_limits<double>::infinity(), false, false, nullptr, note};
}
// [lo, hi]; `open` makes it (lo, hi) ("()"), (lo, hi] ("(]") or [lo, hi) ("[)").
inline OptionRule in_range(double lo, double hi, const char* ends = "[]",
                           const char* noun = nullptr, const char* note = nullptr) {
  return {lo, hi, ends[0] == '(', ends[1] == ')', noun, note};
}

// The text of a rule for a value of `integer` kind: "a number > 0", "an integer in [2, 4096]",
// "an angle in (0, 90)", "an integer >= 6 (two disks of 3 spots)". `article` false: without
// "a"/"an", as the tables print it.
std::string rule_text(const OptionRule& rule, bool integer, bool article = true);
bool rule_passes(const OptionRule& rule, double v);

// A key's enum names: the config's spelling and the enumerator's value.
struct OptionChoice {
  const char* name;
  int value;
};

// A broken rule: the key as its section spells it and what was wrong ("expected ..., found ...").
struct OptionError {
  std::string key;
  std::string what;
  explicit operator bool() const { return !key.empty(); }
};

enum class OptionKind {
  kNumber,
  kInteger,
  kInteger64,
  kBoolean,
  kString,
  kChoice,
  kNumberPair,
  kCustom,  // read, checked and printed by the section's owner; the schema gives place and row
};

// Two number members written as one key, "[a, b]" (gradient_dn: [x, y]); the rule holds for each.
template <class T>
struct NumberPair {
  double T::*first;
  double T::*second;
};

template <class T>
struct OptionField {
  using Member = std::variant<double T::*, int T::*, int64_t T::*, bool T::*, std::string T::*,
                              NumberPair<T>, std::monostate>;
  const char* key = "";
  Member member{};
  OptionRule rule{};
  const char* doc = "";
  // Enumerations (kind kChoice): their names and how to get and set them as int.
  std::span<const OptionChoice> choices{};
  std::function<int(const T&)> get_choice{};
  std::function<void(T&, int)> set_choice{};
  // For the tables where the rule's text does not say it all ("integer >= `min_area_px`").
  const char* type = nullptr;
  // A key the file must give: it has no default.
  bool required = false;
  // kCustom keys that may be left out: the table's default column ("the 8 corners").
  const char* default_text = nullptr;

  OptionKind kind() const {
    if (!choices.empty()) return OptionKind::kChoice;
    // By the member's alternative, in Member's order.
    constexpr OptionKind kByMember[] = {
        OptionKind::kNumber, OptionKind::kInteger,    OptionKind::kInteger64, OptionKind::kBoolean,
        OptionKind::kString, OptionKind::kNumberPair, OptionKind::kCustom};
    static_assert(std::size(kByMember) == std::variant_size_v<Member>);
    return kByMember[member.index()];
  }
};

template <class T>
OptionField<T> option(const char* key, typename OptionField<T>::Member member, OptionRule rule,
                      const char* doc, const char* type = nullptr) {
  return {.key = key, .member = member, .rule = rule, .doc = doc, .type = type};
}

template <class T, class E, size_t N>
OptionField<T> choice_option(const char* key, E T::*member, const OptionChoice (&choices)[N],
                             const char* doc) {
  OptionField<T> f;
  f.key = key;
  f.doc = doc;
  f.choices = std::span<const OptionChoice>(choices, N);
  f.get_choice = [member](const T& o) { return static_cast<int>(o.*member); };
  f.set_choice = [member](T& o, int v) { o.*member = static_cast<E>(v); };
  return f;
}

// A key the file must give (no default): required(option<T>(...)), required(choice_option(...)).
template <class T>
OptionField<T> required(OptionField<T> f) {
  f.required = true;
  return f;
}

// A key whose value is more than a scalar (a list, a transform, a reference to another list):
// its owner reads, checks and prints it; the schema keeps its place among the keys and its row
// of the table. `default_text` nullptr: required.
template <class T>
OptionField<T> custom_option(const char* key, const char* type, const char* default_text,
                             const char* doc) {
  OptionField<T> f;
  f.key = key;
  f.member = std::monostate{};
  f.type = type;
  f.doc = doc;
  f.required = default_text == nullptr;
  f.default_text = default_text;
  return f;
}

// One config section: its name, its keys in the order they are printed, and the rules between
// keys (max >= min, ...), which see a value that passed every key's own rule.
template <class T>
struct OptionSection {
  const char* name = "";
  std::vector<OptionField<T>> fields;
  std::function<OptionError(const T&)> relations{};

  std::vector<std::string> keys() const {
    std::vector<std::string> out;
    for (const auto& f : fields) out.push_back(f.key);
    return out;
  }
};

// The name of an enumerator, "?" when it has none.
const char* choice_name(std::span<const OptionChoice> choices, int value);

// The items with `sep` between them ("a, b, c").
std::string join(const std::vector<std::string>& items, const char* sep = ", ");

// A field's value as the effective config prints it: numbers by format_number, booleans as
// true/false, strings double-quoted with \" \\ and \xNN escapes, enumerations by name.
std::string quote_string(const std::string& s);
inline std::string member_text(double v) {
  return format_number(v);
}
inline std::string member_text(bool v) {
  return v ? "true" : "false";
}
inline std::string member_text(const std::string& v) {
  return quote_string(v);
}
inline std::string member_text(int v) {
  return std::to_string(v);
}
inline std::string member_text(int64_t v) {
  return std::to_string(v);
}
template <class T>
std::string option_value_text(const OptionField<T>& f, const T& o) {
  if (f.kind() == OptionKind::kChoice) return choice_name(f.choices, f.get_choice(o));
  return std::visit(
      [&o](auto m) -> std::string {
        if constexpr (std::is_same_v<decltype(m), std::monostate>) {
          return "";  // printed by the section's owner
        } else if constexpr (std::is_same_v<decltype(m), NumberPair<T>>) {
          std::string out = "[";  // appended: GCC 12's false -Wrestrict on "[" + std::string&&
          out += format_number(o.*m.first) + ", " + format_number(o.*m.second) + "]";
          return out;
        } else {
          return member_text(o.*m);
        }
      },
      f.member);
}

// The first key whose value breaks its rule, then the first broken relation; empty if none.
template <class T>
OptionError validate_options(const OptionSection<T>& s, const T& o) {
  for (const auto& f : s.fields) {
    if (f.kind() == OptionKind::kChoice || f.kind() == OptionKind::kBoolean ||
        f.kind() == OptionKind::kString || f.kind() == OptionKind::kCustom || !f.rule.checks())
      continue;
    const bool integer = f.kind() != OptionKind::kNumber && f.kind() != OptionKind::kNumberPair;
    const auto broken = std::visit(
        [&](auto m) -> bool {
          if constexpr (std::is_same_v<decltype(m), std::monostate>) {
            return false;
          } else if constexpr (std::is_same_v<decltype(m), NumberPair<T>>) {
            return !rule_passes(f.rule, o.*m.first) || !rule_passes(f.rule, o.*m.second);
          } else {
            using V = std::remove_cvref_t<decltype(o.*m)>;
            if constexpr (std::is_arithmetic_v<V>)
              return !rule_passes(f.rule, static_cast<double>(o.*m));
            else
              return false;
          }
        },
        f.member);
    if (broken) {
      const std::string what = f.kind() == OptionKind::kNumberPair
                                   ? "2 numbers, each " + rule_text(f.rule, false, false)
                                   : rule_text(f.rule, integer);
      return {f.key, "expected " + what + ", found " + option_value_text(f, o)};
    }
  }
  if (s.relations) return s.relations(o);
  return {};
}

// check()'s text: "section.key: expected ..., found ...", empty if the options pass.
template <class T>
std::string check_options(const OptionSection<T>& s, const T& o) {
  const OptionError e = validate_options(s, o);
  return e ? std::string(s.name) + "." + e.key + ": " + e.what : std::string();
}

// The section's Markdown table: key | type | default | meaning, defaults from T{}.
std::string option_type_text(OptionKind kind, const OptionRule& rule,
                             std::span<const OptionChoice> choices, const char* type);
template <class T>
std::string options_table(const OptionSection<T>& s, const T& defaults = T{}) {
  std::string out = "| key | type | default | meaning |\n| --- | --- | --- | --- |\n";
  for (const auto& f : s.fields) {
    std::string value;
    if (f.required) {
      value = "required";
    } else if (f.kind() == OptionKind::kCustom) {
      value = f.default_text;
    } else {
      value = option_value_text(f, defaults);
      // Strings without their quotes, unless empty.
      if (f.kind() == OptionKind::kString && value.size() > 2)
        value = value.substr(1, value.size() - 2);
      value = "`" + value + "`";
    }
    out += std::string("| `") + f.key + "` | " +
           option_type_text(f.kind(), f.rule, f.choices, f.type) + " | " + value + " | " + f.doc +
           " |\n";
  }
  return out;
}

}  // namespace planepose
