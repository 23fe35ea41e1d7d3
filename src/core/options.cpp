// The option schemas' rules as text and their checks (options.hpp).
#include "planepose/options.hpp"

#include <cmath>
#include <cstdio>

namespace planepose {

namespace {

std::string bound_text(double v, bool integer) {
  if (integer && std::abs(v) < 9.2e18) return std::to_string(static_cast<long long>(v));
  return format_number(v);
}

}  // namespace

bool rule_passes(const OptionRule& r, double v) {
  if (!r.checks()) return true;
  if (!std::isfinite(v)) return false;
  if (r.lo_open ? !(v > r.lo) : !(v >= r.lo)) return false;
  if (r.hi_open ? !(v < r.hi) : !(v <= r.hi)) return false;
  return true;
}

std::string rule_text(const OptionRule& r, bool integer, bool article) {
  const std::string noun = r.noun != nullptr ? r.noun : integer ? "integer" : "number";
  std::string out;
  if (article) out = (noun.find_first_of("aeiou") == 0 ? "an " : "a ");
  out += noun;
  const bool has_lo = r.lo > -std::numeric_limits<double>::infinity();
  const bool has_hi = r.hi < std::numeric_limits<double>::infinity();
  if (has_lo && has_hi)
    out += std::string(" in ") + (r.lo_open ? "(" : "[") + bound_text(r.lo, integer) + ", " +
           bound_text(r.hi, integer) + (r.hi_open ? ")" : "]");
  else if (has_lo)
    out += std::string(r.lo_open ? " > " : " >= ") + bound_text(r.lo, integer);
  else if (has_hi)
    out += std::string(r.hi_open ? " < " : " <= ") + bound_text(r.hi, integer);
  if (r.note != nullptr) out += std::string(" (") + r.note + ")";
  return out;
}

const char* choice_name(std::span<const OptionChoice> choices, int value) {
  for (const OptionChoice& c : choices)
    if (c.value == value) return c.name;
  return "?";
}

std::string join(const std::vector<std::string>& items, const char* sep) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

std::string quote_string(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

std::string option_type_text(OptionKind kind, const OptionRule& rule,
                             std::span<const OptionChoice> choices, const char* type) {
  if (type != nullptr) return type;
  switch (kind) {
    case OptionKind::kChoice: {
      std::string out;
      for (const OptionChoice& c : choices)
        out += std::string(out.empty() ? "" : " \\| ") + "`" + c.name + "`";
      return out;
    }
    case OptionKind::kBoolean:
      return "`true`/`false`";
    case OptionKind::kString:
      return "string";
    default:
      return rule_text(rule, kind != OptionKind::kNumber, false);
  }
}

}  // namespace planepose
