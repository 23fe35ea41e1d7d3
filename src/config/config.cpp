// The YAML loader of planepose (docs/architecture.md): one pass over the document that converts
// every key into the rig model, rejects whatever it does not know, and says where a mistake is. The
// effective-config writer at the end emits the same schema back with every default filled in.
#include "planepose/config.hpp"

#include <arpa/inet.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>
#include <utility>
#include <vector>

namespace planepose {

namespace {

std::string compose_message(const std::string& file, int line, const std::string& key,
                            const std::string& message) {
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line);
  out += ": ";
  if (!key.empty()) out += "key '" + key + "': ";
  return out + message;
}

std::string num(double v) {
  return format_number(v);
}

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// --- names of the enumerations as the config spells them (kept here, not in to_string(), so
// that the parser and the writer cannot drift apart) ---

// --- reading ---

int line_of(const YAML::Mark& mark) {
  return mark.is_null() ? 0 : mark.line + 1;
}

// A node with its dotted path and the line to blame: a map value is blamed on its key's line
// (yaml-cpp marks an empty value on the line after its key), a list item on its own line.
struct Item {
  YAML::Node node;
  std::string key;
  int line = 0;
};

std::string describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "an empty value";
    case YAML::NodeType::Scalar: {
      std::string s = n.Scalar();
      if (s.size() > 40) s = s.substr(0, 37) + "...";
      // yaml-cpp tags a quoted scalar "!" and a plain one "?".
      return n.Tag() == "!" ? "the quoted string \"" + s + "\"" : "'" + s + "'";
    }
    case YAML::NodeType::Sequence:
      return "a list of " + std::to_string(n.size()) + (n.size() == 1 ? " item" : " items");
    case YAML::NodeType::Map:
      return "a map";
    case YAML::NodeType::Undefined:
      break;
  }
  return "nothing";
}

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(int line, const std::string& key, const std::string& what) const {
    throw ConfigError(file_, line, key, what);
  }
  [[noreturn]] void fail(const Item& at, const std::string& what) const {
    fail(at.line, at.key, what);
  }

  double number(const Item& it) const {
    const auto v = parse_number(it.node);
    if (!v) fail(it, "expected a number, found " + describe(it.node));
    return *v;
  }
  double positive(const Item& it) const {
    const double v = number(it);
    if (!(v > 0.0)) fail(it, "expected a number > 0, found " + num(v));
    return v;
  }
  double non_negative(const Item& it) const {
    const double v = number(it);
    if (!(v >= 0.0)) fail(it, "expected a number >= 0, found " + num(v));
    return v;
  }

  bool boolean(const Item& it) const {
    if (it.node.IsScalar()) {
      const std::string& v = it.node.Scalar();
      if (v == "true") return true;
      if (v == "false") return false;
    }
    fail(it, "expected true or false, found " + describe(it.node));
  }
  int integer(const Item& it) const {
    const long long v = integer64(it);
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
      fail(it, "integer " + it.node.Scalar() + " is out of range");
    return static_cast<int>(v);
  }
  // Byte counts (record.max_bytes) exceed int.
  long long integer64(const Item& it) const {
    if (it.node.IsScalar() && it.node.Tag() == "?") {
      std::string_view s = it.node.Scalar();
      if (!s.empty() && s.front() == '+') s.remove_prefix(1);
      long long v = 0;
      const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
      if (r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty()) return v;
      if (r.ec == std::errc::result_out_of_range)
        fail(it, "integer " + std::string(s) + " is out of range");
    }
    fail(it, "expected an integer, found " + describe(it.node));
  }
  int integer_in(const Item& it, int lo, int hi) const {
    const int v = integer(it);
    if (v < lo || v > hi)
      fail(it, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                   "], found " + std::to_string(v));
    return v;
  }

  std::string string(const Item& it) const {
    if (!it.node.IsScalar()) fail(it, "expected a string, found " + describe(it.node));
    return it.node.Scalar();
  }
  std::string name(const Item& it) const {
    std::string s = string(it);
    if (s.empty()) fail(it, "expected a non-empty name");
    return s;
  }

  // A list; an empty value reads as an error, since every list in the schema means something.
  std::vector<Item> list(const Item& it, const std::string& expected) const {
    if (!it.node.IsSequence()) fail(it, "expected " + expected + ", found " + describe(it.node));
    std::vector<Item> out;
    for (size_t i = 0; i < it.node.size(); ++i) {
      const YAML::Node e = it.node[i];
      const int line = line_of(e.Mark());
      out.push_back({e, it.key + "[" + std::to_string(i) + "]", line > 0 ? line : it.line});
    }
    return out;
  }

  std::vector<double> numbers(const Item& it, size_t count, const std::string& expected) const {
    if (!it.node.IsSequence() || it.node.size() != count)
      fail(it, "expected " + expected + ", found " + describe(it.node));
    std::vector<double> out;
    for (const Item& e : list(it, expected)) out.push_back(number(e));
    return out;
  }

  Vec3 vec3(const Item& it) const {
    const auto v = numbers(it, 3, "[x, y, z] (3 numbers)");
    return {v[0], v[1], v[2]};
  }
  Vec3 direction(const Item& it) const {
    const Vec3 v = vec3(it);
    if (!(v.norm() > 0.0)) fail(it, "expected a non-zero direction, found [0, 0, 0]");
    // A unit vector to rounding (an effective config read back) stays bit for bit, so that the
    // printed configuration reads back to itself.
    return std::abs(v.squaredNorm() - 1.0) <= 1e-15 ? v : v.normalized();
  }

  // [min, max] with min < max.
  std::pair<double, double> range(const Item& it) const {
    const auto v = numbers(it, 2, "[min, max] (2 numbers)");
    if (!(v[0] < v[1]))
      fail(it, "expected [min, max] with min < max, found [" + num(v[0]) + ", " + num(v[1]) + "]");
    return {v[0], v[1]};
  }

 private:
  static std::optional<double> parse_number(const YAML::Node& n) {
    // Quoted scalars are strings: "5" where a number belongs is a mistake worth reporting.
    if (!n.IsScalar() || n.Tag() != "?") return std::nullopt;
    std::string_view s = n.Scalar();
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return std::nullopt;
    double v = 0.0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v))
      return std::nullopt;
    return v;
  }

  std::string file_;
};

// The keys of one YAML map, checked against the schema when it is read: unknown and duplicate
// keys fail at once, with the line of the offending key.
class Map {
 public:
  Map(const Reader& reader, const Item& item, std::vector<std::string> allowed)
      : reader_(reader), item_(item) {
    // An empty value stands for an empty map, so that `solver:` with every line commented out
    // means "all defaults" rather than a type error.
    if (item.node.IsNull()) return;
    if (!item.node.IsMap())
      reader.fail(item,
                  "expected a map with keys " + join(allowed) + ", found " + describe(item.node));
    for (auto it = item.node.begin(); it != item.node.end(); ++it) {
      const YAML::Node k = it->first;
      const int line = line_of(k.Mark());
      if (!k.IsScalar()) reader.fail(line, item.key, "expected a key name, found " + describe(k));
      const std::string name = k.Scalar();
      const std::string path = child(name);
      if (std::find(allowed.begin(), allowed.end(), name) == allowed.end())
        reader.fail(line, path, "unknown key; expected one of " + join(allowed));
      for (const auto& e : entries_)
        if (e.first == name)
          reader.fail(line, path,
                      "duplicate key (first given at line " + std::to_string(e.second.line) + ")");
      entries_.push_back({name, Item{it->second, path, line}});
    }
  }

  std::optional<Item> get(const std::string& name) const {
    for (const auto& e : entries_)
      if (e.first == name) return e.second;
    return std::nullopt;
  }
  Item need(const std::string& name, const std::string& expected) const {
    if (auto v = get(name)) return *v;
    reader_.fail(item_.line, child(name), "required key is missing; expected " + expected);
  }
  const Item& self() const { return item_; }
  std::string child(const std::string& name) const {
    return item_.key.empty() ? name : item_.key + "." + name;
  }

 private:
  const Reader& reader_;
  Item item_;
  std::vector<std::pair<std::string, Item>> entries_;
};

// The file's structure: the keys the loader reads itself (lists, transforms, names of other
// entries), declared once for the key lists it accepts, their order and config/README.md's
// tables; the sections of scalar options are their modules' (options.hpp). A key: its
// section's name (as the tables spell it), the key, the table's type and default columns
// (default nullptr: required) and a doc.
struct StructureKey {
  const char* section;
  const char* key;
  const char* type;
  const char* default_text;
  const char* doc;
};

constexpr StructureKey kStructureKeys[] = {
    {"top-level", "walls", "list of `walls[i]` (at least 1)", nullptr, "the walls the beams meet"},
    {"top-level", "cameras", "list of `cameras[i]` (at least 1)", nullptr,
     "the cameras, each imaging one wall"},
    {"top-level", "target", "map", nullptr, "the laser disks and the TM feature points"},
    {"top-level", "frames", "map", nullptr, "the zero pose"},
    {"top-level", "solver", "map", "all defaults", "pose solver options"},
    {"top-level", "detector", "map", "all defaults", "spot detector options"},
    {"top-level", "association", "map", "all defaults", "beam association and tracking options"},
    {"top-level", "pairing", "map", "all defaults", "frame pairing options"},
    {"top-level", "pipeline", "map", "all defaults", "the live pipeline's threads and rings"},
    {"top-level", "rates", "map", "all defaults",
     "the angular and linear rates of every pose (docs/rates.md)"},
    {"top-level", "acquisition", "map", "all defaults",
     "GigE Vision stream settings of every camera"},
    {"top-level", "lcm", "map", "all defaults", "LCM URL and channel names"},
    {"top-level", "simulation", "map", "all defaults",
     "what the simulated rig renders and the Monte Carlo study perturbs"},
    {"top-level", "record", "map", "all defaults",
     "recording (`planepose run --record DIR`): disk budget, file rotation, "
     "writer queue"},
    {"TRANSFORM", "translation_mm", "`[x, y, z]`", nullptr, "`t`, in mm"},
    {"TRANSFORM", "rotation", "3 rows of 3 numbers", "one of the two",
     "`R`, row-major: `[[r00, r01, r02], [r10, r11, r12], [r20, r21, "
     "r22]]`"},
    {"TRANSFORM", "euler_deg", "`[pitch, yaw, roll]`", "one of the two",
     "`R = Rz(pitch) * Ry(yaw) * Rx(roll)` (the paper's section 5.1 "
     "convention), degrees"},
    {"walls[i]", "id", "string", nullptr, "unique name, referenced by `cameras[].wall`"},
    {"walls[i]", "world_from_wall", "TRANSFORM", nullptr,
     "wall frame in world; the first wall is normally the identity (world "
     "is the wall-1 frame)"},
    {"walls[i]", "x_range_mm", "`[min, max]`", nullptr,
     "usable rectangle on the wall, wall x, min < max"},
    {"walls[i]", "y_range_mm", "`[min, max]`", nullptr, "the same for wall y"},
    {"target", "coplanarity_tolerance_deg", "angle in (0, 90)", "`0.01`",
     "largest angle a beam may make with its disk plane; also how far a "
     "fan's axis may be from perpendicular to its normal"},
    {"target", "min_disk_angle_deg", "angle in (0, 90]", "`10`",
     "two disk planes closer than this are an error (their normals give "
     "no attitude)"},
    {"target", "disks", "list of `target.disks[i]` (at least 2)", nullptr, "the laser disks"},
    {"target", "tm_points_mm", "list of `[x, y, z]`", "the 8 corners (±500, ±500, ±500)",
     "body points observed by the TM (stereo) baseline; at least 3, not "
     "all on one line"},
    {"target.disks[i]", "id", "string", nullptr, "unique name"},
    {"target.disks[i]", "center_mm", "`[x, y, z]`", nullptr, "where the beams cross"},
    {"target.disks[i]", "beams", "list of `[x, y, z]`", "one of `beams` / `fan`",
     "beam directions (normalised on load; a zero vector is an error). Each "
     "beam is a full line: it can leave a spot at both ends"},
    {"target.disks[i]", "normal", "`[x, y, z]`", "with `beams` only",
     "the disk's unit normal (normalised on load); left out: `d0 x dk` "
     "normalised, for the first beam `k` not parallel to beam 0"},
    {"target.disks[i]", "fan", "map", "one of `beams` / `fan`",
     "a fan of beams (`target.disks[i].fan`)"},
    {"target.disks[i].fan", "normal", "`[x, y, z]`", nullptr, "the fan's normal"},
    {"target.disks[i].fan", "axis", "`[x, y, z]`", nullptr,
     "direction of angle 0; perpendicular to `normal` within "
     "`coplanarity_tolerance_deg` (the residue is removed)"},
    {"target.disks[i].fan", "angles_deg", "list of numbers", nullptr,
     "beam `i` = `cos(a_i) * axis + sin(a_i) * (normal x axis)`"},
    {"simulation.occlusions[i]", "wall", "string", nullptr, "id of the wall"},
    {"simulation.occlusions[i]", "x_range_mm", "`[min, max]`", nullptr,
     "rectangle in that wall's coordinates"},
    {"simulation.occlusions[i]", "y_range_mm", "`[min, max]`", nullptr, "the same for wall y"},
    {"frames", "world_from_ground", "TRANSFORM", nullptr,
     "the vehicle's zero pose: the body frame at the zero instant, in world "
     "(paper section 3.1)"},
    {"frames", "site_from_world", "TRANSFORM", "not set",
     "the world frame in the hall's levelled survey frame (`site`: z up, against gravity), "
     "from the hall's survey; published for consumers in `rig_t` (the solution does not use "
     "it)"},
    {"frames", "site_north_azimuth_deg", "number in [-360, 360]", "not set",
     "true north in the site frame: the angle from site +x towards site +y, degrees; only "
     "with `site_from_world`"},
};

// The keys of one section of the structure, as a schema of kCustom keys: the key list the
// loader accepts and the section's table.
const OptionSection<StructureKey>& structure(const std::string& name) {
  static const std::map<std::string, OptionSection<StructureKey>> sections = [] {
    std::map<std::string, OptionSection<StructureKey>> m;
    for (const StructureKey& k : kStructureKeys) {
      OptionSection<StructureKey>& s = m[k.section];
      s.name = k.section;
      s.fields.push_back(custom_option<StructureKey>(k.key, k.type, k.default_text, k.doc));
    }
    return m;
  }();
  return sections.at(name);
}

Rigid3 read_transform(const Reader& r, const Item& item) {
  const Map m(r, item, structure("TRANSFORM").keys());
  Rigid3 t;
  t.translation = r.vec3(m.need("translation_mm", "[x, y, z] in mm"));
  const auto rot = m.get("rotation");
  const auto euler = m.get("euler_deg");
  if (rot && euler) r.fail(item, "has both 'rotation' and 'euler_deg'; give exactly one of them");
  if (!rot && !euler)
    r.fail(item, "needs a rotation: 'rotation' (3x3, row-major) or 'euler_deg' [pitch, yaw, roll]");
  if (euler) {
    const Vec3 e = r.vec3(*euler);
    t.rotation = rotation_from_euler({deg_to_rad(e[0]), deg_to_rad(e[1]), deg_to_rad(e[2])});
    return t;
  }
  const std::string expected = "a 3x3 matrix as 3 rows of 3 numbers";
  const auto rows = r.list(*rot, expected);
  if (rows.size() != 3) r.fail(*rot, "expected " + expected + ", found " + describe(rot->node));
  Mat3 m3;
  for (int i = 0; i < 3; ++i) {
    const auto row = r.numbers(rows[i], 3, "a row of 3 numbers");
    for (int j = 0; j < 3; ++j) m3(i, j) = row[j];
  }
  const double det = m3.determinant();
  if (det < 0.0)
    r.fail(*rot, "expected a rotation, found a matrix with determinant " + fixed(det, 6) +
                     " (a reflection: an axis is flipped)");
  const double err = orthonormality_error(m3);
  if (err > 1e-6) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2g", err);
    r.fail(*rot, std::string("expected an orthonormal matrix with determinant +1 (within 1e-6), "
                             "found a deviation of ") +
                     buf + "; write the entries to at least 8 significant digits");
  }
  // Nine digits make a rotation only to ~1e-9; projecting keeps every composition rigid. A matrix
  // already orthonormal to rounding (an effective config written back) stays bit for bit: its
  // projection would only move the last digits, and the printed config would not read back to
  // itself.
  t.rotation = err > 1e-14 ? project_to_so3(m3) : m3;
  return t;
}

std::vector<Wall> read_walls(const Reader& r, const Item& item) {
  std::vector<Wall> walls;
  const auto items = r.list(item, "a list of walls");
  if (items.empty()) r.fail(item, "expected at least 1 wall, found an empty list");
  std::vector<int> id_lines;
  for (const Item& wi : items) {
    const Map m(r, wi, structure("walls[i]").keys());
    Wall w;
    const Item id = m.need("id", "a wall name");
    w.id = r.name(id);
    for (size_t k = 0; k < walls.size(); ++k)
      if (walls[k].id == w.id)
        r.fail(id, "duplicate wall id '" + w.id + "' (first at line " +
                       std::to_string(id_lines[k]) + ")");
    id_lines.push_back(id.line);
    w.world_from_wall = read_transform(r, m.need("world_from_wall", "a transform"));
    std::tie(w.x_min_mm, w.x_max_mm) = r.range(m.need("x_range_mm", "[min, max] in mm"));
    std::tie(w.y_min_mm, w.y_max_mm) = r.range(m.need("y_range_mm", "[min, max] in mm"));
    walls.push_back(w);
  }
  return walls;
}

// A section declared by its module (options.hpp): each key present is read by its kind (a
// required one must be present; kCustom keys are the caller's), then
// the module's rules are checked; a broken rule names its key, at the key's line when the file
// has it, else at the section's.
template <class T>
void read_options(const Reader& r, const Map& m, const OptionSection<T>& section, T& o) {
  for (const OptionField<T>& f : section.fields) {
    if (f.kind() == OptionKind::kCustom) continue;  // the caller's
    const auto v = m.get(f.key);
    if (!v) {
      if (f.required) {
        std::string expected;
        if (f.kind() == OptionKind::kChoice) {
          for (const OptionChoice& c : f.choices)
            expected += (expected.empty() ? "one of " : ", ") + std::string(c.name);
        } else if (f.kind() == OptionKind::kString) {
          expected = "a string";
        } else {
          expected = rule_text(f.rule, f.kind() != OptionKind::kNumber);
        }
        m.need(f.key, expected);  // fails, naming the key
      }
      continue;
    }
    if (f.kind() == OptionKind::kChoice) {
      std::vector<std::string> names;
      for (const OptionChoice& c : f.choices) names.emplace_back(c.name);
      bool found = false;
      if (v->node.IsScalar())
        for (const OptionChoice& c : f.choices)
          if (v->node.Scalar() == c.name) {
            f.set_choice(o, c.value);
            found = true;
          }
      if (!found) r.fail(*v, "expected one of " + join(names) + ", found " + describe(v->node));
      continue;
    }
    std::visit(
        [&](auto member) {
          if constexpr (std::is_same_v<decltype(member), std::monostate>) {
            return;  // kCustom, skipped above
          } else if constexpr (std::is_same_v<decltype(member), NumberPair<T>>) {
            const auto pair = r.numbers(*v, 2, "[a, b] (2 numbers)");
            o.*member.first = pair[0];
            o.*member.second = pair[1];
            return;
          } else {
            auto& field = o.*member;
            using V = std::remove_cvref_t<decltype(field)>;
            if constexpr (std::is_same_v<V, double>)
              field = r.number(*v);
            else if constexpr (std::is_same_v<V, int>)
              field = r.integer(*v);
            else if constexpr (std::is_same_v<V, int64_t>)
              field = r.integer64(*v);
            else if constexpr (std::is_same_v<V, bool>)
              field = r.boolean(*v);
            else
              field = r.string(*v);
          }
        },
        f.member);
  }
  if (const OptionError e = validate_options(section, o)) {
    const auto at = m.get(e.key);
    r.fail(at ? at->line : m.self().line, m.child(e.key), e.what);
  }
}

Camera read_camera(const Reader& r, const Item& item, const std::vector<Wall>& walls,
                   const std::vector<Camera>& others) {
  const OptionSection<Camera>& section = camera_options_section();
  const Map m(r, item, section.keys());
  Camera c;
  const Item id = m.need("id", "a camera name");
  c.id = r.name(id);
  for (const Camera& o : others)
    if (o.id == c.id) r.fail(id, "duplicate camera id '" + c.id + "'");
  const Item wall = m.need("wall", "the id of the wall this camera images");
  const std::string wall_id = r.name(wall);
  std::vector<std::string> wall_ids;
  for (size_t k = 0; k < walls.size(); ++k) {
    wall_ids.push_back(walls[k].id);
    if (walls[k].id == wall_id) c.wall = static_cast<int>(k);
  }
  if (c.wall < 0) r.fail(wall, "no wall has id '" + wall_id + "'; walls: " + join(wall_ids));
  // The acquisition settings: their kinds, rules and the rate / exposure relation.
  read_options(r, m, section, c);
  if (const auto a = m.get("address")) {
    in_addr parsed{};
    if (!c.address.empty() && inet_pton(AF_INET, c.address.c_str(), &parsed) != 1)
      r.fail(*a, "expected an IPv4 address like 192.168.1.10, found '" + c.address + "'");
    // Two entries for one physical camera would fight over it at start-up.
    for (const Camera& o : others)
      if (!c.address.empty() && o.address == c.address)
        r.fail(*a, "camera '" + o.id + "' already has address " + c.address);
  }
  if (const auto s = m.get("serial"))
    for (const Camera& o : others)
      if (!c.serial.empty() && o.serial == c.serial)
        r.fail(*s, "camera '" + o.id + "' already has serial '" + c.serial + "'");
  if (c.address.empty() && c.serial.empty() && c.user_id.empty())
    r.fail(item, "needs 'address', 'serial' or 'user_id' to find the camera");

  const Item res = m.need("resolution", "[width, height] in px");
  const auto res_items = r.list(res, "[width, height] (2 integers)");
  if (res_items.size() != 2)
    r.fail(res, "expected [width, height] (2 integers), found " + describe(res.node));
  c.model.width = r.integer_in(res_items[0], 1, 1 << 16);
  c.model.height = r.integer_in(res_items[1], 1, 1 << 16);

  const Map k(r, m.need("intrinsics", "{fx, fy, cx, cy} in px"), {"fx", "fy", "cx", "cy"});
  c.model.intrinsics.fx = r.positive(k.need("fx", "the focal length in px"));
  c.model.intrinsics.fy = r.positive(k.need("fy", "the focal length in px"));
  c.model.intrinsics.cx = r.number(k.need("cx", "the principal point in px"));
  c.model.intrinsics.cy = r.number(k.need("cy", "the principal point in px"));
  const auto d = r.numbers(m.need("distortion", "[k1, k2, p1, p2, k3]"), 5,
                           "5 coefficients [k1, k2, p1, p2, k3] (OpenCV order)");
  c.model.distortion = {d[0], d[1], d[2], d[3], d[4]};
  c.model.camera_from_wall = read_transform(r, m.need("camera_from_wall", "a transform"));
  if (const auto f = m.get("features")) {
    for (const Item& e : r.list(*f, "a list of \"NAME=VALUE\" strings")) {
      // A plain `Name=1.5` or `Flag=true` scalar is a string too: keep the text as written.
      const std::string text = r.string(e);
      FeatureSetting parsed;
      if (const std::string why = parse_feature_setting(text, &parsed); !why.empty())
        r.fail(e, why);
      c.features.push_back(text);
    }
  }

  // docs/network.md: a camera whose payload exceeds its link loses frames silently; say so here.
  const double payload = c.payload_mb_per_s();
  const double capacity = c.link_payload_mb_per_s();
  if (payload > capacity)
    r.fail(item, "payload " + fixed(payload, 1) + " MB/s (" + std::to_string(c.model.width) +
                     " x " + std::to_string(c.model.height) + " " + to_string(c.pixel_format) +
                     " at " + num(c.rate_hz) + " Hz) exceeds the " + fixed(capacity, 1) +
                     " MB/s a " + num(c.link_speed_mbps) +
                     " Mb/s link carries; use a faster link (2.5/5/10 GigE), a sensor ROI or "
                     "binning, or a lower rate");
  return c;
}

std::vector<Camera> read_cameras(const Reader& r, const Item& item,
                                 const std::vector<Wall>& walls) {
  std::vector<Camera> cams;
  const auto items = r.list(item, "a list of cameras");
  if (items.empty()) r.fail(item, "expected at least 1 camera, found an empty list");
  for (const Item& ci : items) cams.push_back(read_camera(r, ci, walls, cams));
  return cams;
}

// Angle in degrees between a unit direction and the plane with unit normal n.
double angle_to_plane_deg(const Vec3& n, const Vec3& d) {
  return rad_to_deg(std::asin(std::min(1.0, std::abs(n.dot(d)))));
}

std::string vec_text(const Vec3& v) {
  return "[" + fixed(v.x(), 6) + ", " + fixed(v.y(), 6) + ", " + fixed(v.z(), 6) + "]";
}

// Below this |d_i x d_j| two beams count as parallel (they would give no plane).
constexpr double kParallelSin = 1e-6;

Disk read_disk(const Reader& r, const Item& item, double tol_deg, const std::vector<Disk>& others) {
  const Map m(r, item, structure("target.disks[i]").keys());
  Disk d;
  const Item id = m.need("id", "a disk name");
  d.id = r.name(id);
  for (const Disk& o : others)
    if (o.id == d.id) r.fail(id, "duplicate disk id '" + d.id + "'");
  d.center_in_body = r.vec3(m.need("center_mm", "[x, y, z] in body frame, mm"));
  const auto beams = m.get("beams");
  const auto fan = m.get("fan");
  const auto normal = m.get("normal");
  if (beams && fan) r.fail(item, "has both 'beams' and 'fan'; give exactly one of them");
  if (!beams && !fan)
    r.fail(item,
           "needs its beams: 'beams' (a list of body directions) or 'fan' {normal, axis, "
           "angles_deg}");

  Item list_item;                // the list the beams came from, to blame a count
  std::vector<Item> beam_items;  // to blame one beam
  if (fan) {
    if (normal) r.fail(*normal, "a fan disk takes its normal inside 'fan', not beside it");
    const Map f(r, *fan, structure("target.disks[i].fan").keys());
    const Vec3 n = r.direction(f.need("normal", "[x, y, z], the fan's normal in body frame"));
    const Item axis_item = f.need("axis", "[x, y, z], the direction of angle 0 in body frame");
    Vec3 a = r.direction(axis_item);
    const double off = angle_to_plane_deg(n, a);
    if (off > tol_deg)
      r.fail(axis_item, "expected an axis perpendicular to the fan normal (within " + num(tol_deg) +
                            " deg), found it " + fixed(off, 4) + " deg out of the fan plane");
    // Remove the tolerated residue so that the generated beams lie in the plane exactly.
    a = (a - a.dot(n) * n).normalized();
    const Vec3 b = n.cross(a);
    list_item = f.need("angles_deg", "a list of beam angles in degrees from the axis");
    beam_items = r.list(list_item, "a list of beam angles in degrees");
    for (const Item& e : beam_items) {
      const double phi = deg_to_rad(r.number(e));
      d.beam_directions_in_body.push_back(std::cos(phi) * a + std::sin(phi) * b);
    }
    d.normal_in_body = n;
  } else {
    list_item = *beams;
    beam_items = r.list(list_item, "a list of beam directions [x, y, z]");
    for (const Item& e : beam_items) d.beam_directions_in_body.push_back(r.direction(e));
  }
  const auto& dirs = d.beam_directions_in_body;
  if (dirs.size() < 2)
    r.fail(list_item, "expected at least 2 beams (a plane needs two directions), found " +
                          std::to_string(dirs.size()));
  for (size_t j = 1; j < dirs.size(); ++j)
    for (size_t i = 0; i < j; ++i)
      if (dirs[i].cross(dirs[j]).norm() < kParallelSin)
        r.fail(beam_items[j], "beam " + std::to_string(j) + " of disk '" + d.id +
                                  "' is parallel to beam " + std::to_string(i) +
                                  "; every beam of a disk needs its own direction");
  if (beams) {
    if (normal) {
      d.normal_in_body = r.direction(*normal);
    } else {
      for (size_t k = 1; k < dirs.size(); ++k)
        if (dirs[0].cross(dirs[k]).norm() >= kParallelSin) {
          d.normal_in_body = dirs[0].cross(dirs[k]).normalized();
          break;
        }
    }
  }
  for (size_t k = 0; k < dirs.size(); ++k) {
    const double off = angle_to_plane_deg(d.normal_in_body, dirs[k]);
    if (off > tol_deg)
      r.fail(beam_items[k], "beam " + std::to_string(k) + " of disk '" + d.id + "' is " +
                                fixed(off, 4) + " deg out of the disk plane (normal " +
                                vec_text(d.normal_in_body) + "); expected at most " +
                                "coplanarity_tolerance_deg = " + num(tol_deg));
  }
  return d;
}

// Angle in degrees between two planes given by their normals, folded into [0, 90].
double plane_angle_deg(const Vec3& a, const Vec3& b) {
  return rad_to_deg(std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))));
}

bool collinear(const std::vector<Vec3>& pts) {
  double scale = 0.0;
  for (const Vec3& p : pts) scale = std::max(scale, (p - pts[0]).norm());
  if (scale == 0.0) return true;
  for (size_t i = 1; i < pts.size(); ++i)
    for (size_t j = i + 1; j < pts.size(); ++j)
      if ((pts[i] - pts[0]).cross(pts[j] - pts[0]).norm() > 1e-9 * scale * scale) return false;
  return true;
}

Target read_target(const Reader& r, const Item& item, Config& cfg) {
  const Map m(r, item, structure("target").keys());
  if (const auto t = m.get("coplanarity_tolerance_deg")) {
    cfg.coplanarity_tolerance_deg = r.positive(*t);
    if (!(cfg.coplanarity_tolerance_deg < 90.0))
      r.fail(*t, "expected an angle in (0, 90) deg, found " + num(cfg.coplanarity_tolerance_deg));
  }
  if (const auto a = m.get("min_disk_angle_deg")) {
    cfg.min_disk_angle_deg = r.positive(*a);
    if (!(cfg.min_disk_angle_deg <= 90.0))
      r.fail(*a, "expected an angle in (0, 90] deg, found " + num(cfg.min_disk_angle_deg));
  }
  Target target;
  const Item disks = m.need("disks", "a list of laser disks");
  const auto disk_items = r.list(disks, "a list of laser disks");
  if (disk_items.size() < 2)
    r.fail(disks, "expected at least 2 disks (the attitude needs two planes), found " +
                      std::to_string(disk_items.size()));
  for (const Item& di : disk_items)
    target.disks.push_back(read_disk(r, di, cfg.coplanarity_tolerance_deg, target.disks));
  for (size_t j = 1; j < target.disks.size(); ++j)
    for (size_t i = 0; i < j; ++i) {
      const Disk& a = target.disks[i];
      const Disk& b = target.disks[j];
      const double angle = plane_angle_deg(a.normal_in_body, b.normal_in_body);
      if (angle < cfg.min_disk_angle_deg)
        r.fail(disk_items[j], "the planes of disks '" + a.id + "' and '" + b.id +
                                  "' are nearly parallel: " + fixed(angle, 3) +
                                  " deg apart, expected at least min_disk_angle_deg = " +
                                  num(cfg.min_disk_angle_deg));
    }
  if (const auto tm = m.get("tm_points_mm")) {
    for (const Item& p : r.list(*tm, "a list of [x, y, z] body points in mm"))
      target.tm_points_in_body.push_back(r.vec3(p));
    if (target.tm_points_in_body.size() < 3)
      r.fail(*tm, "expected at least 3 points (a rigid pose needs 3), found " +
                      std::to_string(target.tm_points_in_body.size()));
    if (collinear(target.tm_points_in_body))
      r.fail(*tm, "expected points that are not all on one line (they fix no roll about it)");
  } else {
    // The paper's TM baseline: feature points spread over about 1 m (docs/rig.md).
    for (int i = 0; i < 8; ++i)
      target.tm_points_in_body.emplace_back(i & 1 ? 500.0 : -500.0, i & 2 ? 500.0 : -500.0,
                                            i & 4 ? 500.0 : -500.0);
  }
  return target;
}

// The item of `name` in a section, or the section itself standing in for a key left at its
// default (so that an error about a default still names the key).
Item key_or_section(const Map& m, const std::string& name) {
  if (auto v = m.get(name)) return *v;
  return {YAML::Node(), m.child(name), m.self().line};
}

void read_solver(const Reader& r, const Map& m, Config& cfg) {
  SolverOptions& s = cfg.solver;
  read_options(r, m, solver_options_section(), s);

  // Settings the target can never satisfy would leave every frame without a pose.
  for (const Disk& d : cfg.rig.target.disks) {
    const int spots = 2 * static_cast<int>(d.beam_directions_in_body.size());
    if (spots < s.min_spots_per_disk)
      r.fail(key_or_section(m, "min_spots_per_disk"),
             "expected at most " + std::to_string(spots) + " (disk '" + d.id + "' has " +
                 std::to_string(spots / 2) + " beams, so at most " + std::to_string(spots) +
                 " spots), found " + std::to_string(s.min_spots_per_disk));
  }
  double best = 0.0;
  const auto& disks = cfg.rig.target.disks;
  for (size_t j = 1; j < disks.size(); ++j)
    for (size_t i = 0; i < j; ++i)
      best = std::max(best, plane_angle_deg(disks[i].normal_in_body, disks[j].normal_in_body));
  if (best < s.min_normals_angle_deg)
    r.fail(key_or_section(m, "min_normals_angle_deg"),
           "expected at most " + fixed(best, 3) +
               " deg (the largest angle between two disk planes of the target), found " +
               num(s.min_normals_angle_deg));
}

void read_association(const Reader& r, const Map& m, const Target& target, AssociationOptions& o) {
  read_options(r, m, association_options_section(), o);
  // A pose that needs more spots than the target has beam ends would never be verified.
  int ends = 0;
  for (const Disk& d : target.disks) ends += 2 * static_cast<int>(d.beam_directions_in_body.size());
  if (o.min_spots > ends)
    r.fail(key_or_section(m, "min_spots"),
           "expected at most " + std::to_string(ends) + " (the target's " +
               std::to_string(target.disks.size()) + " disks have " + std::to_string(ends / 2) +
               " beams, so at most " + std::to_string(ends) + " spots), found " +
               std::to_string(o.min_spots));
}

// pairing.tolerance_us goes into the pipeline's options, which the pipeline section reads next.
void read_pairing(const Reader& r, const Map& m, const std::vector<Camera>& cams,
                  PipelineOptions& o) {
  read_options(r, m, pairing_options_section(), o);
  // Beyond half a frame period a frame could pair with its neighbour's partner as well.
  const Camera* fastest = nullptr;
  for (const Camera& c : cams)
    if (!fastest || c.rate_hz > fastest->rate_hz) fastest = &c;
  if (!fastest) return;
  const double half_period_us = 0.5e6 / fastest->rate_hz;
  if (!(o.tolerance_us < half_period_us))
    r.fail(key_or_section(m, "tolerance_us"),
           "expected less than half the frame period of camera '" + fastest->id + "' (" +
               num(half_period_us) + " us at " + num(fastest->rate_hz) + " Hz), found " +
               num(o.tolerance_us) + " us");
}

void read_pipeline(const Reader& r, const Map& m, const Config& cfg, PipelineOptions& o) {
  read_options(r, m, pipeline_options_section(), o);
  double rate = 0;
  for (const Camera& c : cfg.rig.cameras) rate = std::max(rate, c.rate_hz);
  if (rate > 0) o.frame_period_ns = static_cast<int64_t>(std::llround(1e9 / rate));
}

std::vector<WallOcclusion> read_occlusions(const Reader& r, const Item& item,
                                           const std::vector<Wall>& walls) {
  std::vector<WallOcclusion> out;
  for (const Item& oi : r.list(item, "a list of {wall, x_range_mm, y_range_mm}")) {
    const Map m(r, oi, structure("simulation.occlusions[i]").keys());
    WallOcclusion o;
    const Item wall = m.need("wall", "the id of the wall the region is on");
    const std::string id = r.name(wall);
    std::vector<std::string> ids;
    for (size_t k = 0; k < walls.size(); ++k) {
      ids.push_back(walls[k].id);
      if (walls[k].id == id) o.wall = static_cast<int>(k);
    }
    if (o.wall < 0) r.fail(wall, "no wall has id '" + id + "'; walls: " + join(ids));
    std::tie(o.x_min_mm, o.x_max_mm) = r.range(m.need("x_range_mm", "[min, max] in mm"));
    std::tie(o.y_min_mm, o.y_max_mm) = r.range(m.need("y_range_mm", "[min, max] in mm"));
    out.push_back(o);
  }
  return out;
}

// The simulation section: its scalar keys, its maps (each a section of its own) and occlusions.
void read_simulation(const Reader& r, const Item& item, const std::vector<Wall>& walls,
                     SimulationOptions& o) {
  std::vector<std::string> keys = simulation_options_section().keys();
  keys.insert(keys.end(), {"plumes", "glints", "reflections", "occlusions"});
  const Map m(r, item, keys);
  read_options(r, m, simulation_options_section(), o);
  const auto map = [&](const auto& section, auto& options) {
    if (const auto v = m.get(section.name))
      read_options(r, Map(r, *v, section.keys()), section, options);
  };
  map(plume_options_section(), o.plumes);
  map(glint_options_section(), o.glints);
  map(reflection_options_section(), o.reflections);
  if (const auto v = m.get("occlusions")) o.occlusions = read_occlusions(r, *v, walls);
}

// A section that may be left out reads as an empty map at the line of its key (0 if absent).
Item section(const Map& root, const std::string& name) {
  if (auto v = root.get(name)) return *v;
  return {YAML::Node(), name, 0};
}

// --- writing ---

std::string list_text(const Vec3& v) {
  // Appended, not "[" + std::string&&: GCC 12 warns falsely (-Wrestrict, its bug 105651) there.
  std::string out = "[";
  out += num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
  return out;
}

class Writer {
 public:
  void put(int indent, const std::string& text) {
    out_.append(static_cast<size_t>(indent), ' ');
    out_ += text;
    out_ += '\n';
  }
  void lines(int indent, const std::vector<std::string>& block) {
    for (const std::string& l : block) put(indent, l);
  }
  // A map on one line: "NAME: {key: value, ...}".
  template <class T>
  void flow_map(int indent, const OptionSection<T>& s, const T& o) {
    std::string text = std::string(s.name) + ": {";
    for (const OptionField<T>& f : s.fields)
      text += (&f == &s.fields.front() ? "" : ", ") + std::string(f.key) + ": " +
              option_value_text(f, o);
    put(indent, text + "}");
  }
  template <class T>
  void section(const char* name, const OptionSection<T>& s, const T& o) {
    put(0, std::string(name) + ":");
    for (const OptionField<T>& f : s.fields)
      put(2, std::string(f.key) + ": " + option_value_text(f, o));
  }
  const std::string& str() const { return out_; }

 private:
  std::string out_;
};

}  // namespace

std::vector<std::string> transform_yaml(const std::string& key, const Rigid3& t) {
  std::vector<std::string> out = {key + ":", "  translation_mm: " + list_text(t.translation),
                                  "  rotation:"};
  for (int i = 0; i < 3; ++i) out.push_back("    - " + list_text(t.rotation.row(i).transpose()));
  return out;
}

// `[]`, or the entries as a flow list of quoted strings.
std::string features_yaml(const std::vector<std::string>& features) {
  std::vector<std::string> quoted;
  for (const std::string& f : features) quoted.push_back(quote_string(f));
  return "[" + join(quoted) + "]";
}

std::string intrinsics_yaml(const CameraModel& m) {
  return "intrinsics: {fx: " + num(m.intrinsics.fx) + ", fy: " + num(m.intrinsics.fy) +
         ", cx: " + num(m.intrinsics.cx) + ", cy: " + num(m.intrinsics.cy) + "}";
}

std::string distortion_yaml(const CameraModel& m) {
  const Distortion& d = m.distortion;
  return "distortion: [" + num(d.k1) + ", " + num(d.k2) + ", " + num(d.p1) + ", " + num(d.p2) +
         ", " + num(d.k3) + "]";
}

std::vector<std::string> disks_yaml(const Target& target) {
  std::vector<std::string> out = {"disks:"};
  for (const Disk& disk : target.disks) {
    out.push_back("  - id: " + quote_string(disk.id));
    out.push_back("    center_mm: " + list_text(disk.center_in_body));
    out.push_back("    beams:");
    for (const Vec3& b : disk.beam_directions_in_body) out.push_back("      - " + list_text(b));
    out.push_back("    normal: " + list_text(disk.normal_in_body));
  }
  return out;
}

ConfigError::ConfigError(std::string file, int line, std::string key, const std::string& message)
    : std::runtime_error(compose_message(file, line, key, message)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)) {}

// The first byte of `text` that is not UTF-8 text (RFC 3629: no overlong forms, no surrogates,
// nothing above U+10FFFF) or is a control character YAML does not allow (all of C0 but tab, LF
// and CR, and DEL); text.size() when there is none. yaml-cpp takes such bytes into strings (a
// camera id, an LCM channel) that would go out in messages and files.
static size_t first_bad_text_byte(const std::string& text, std::string* what) {
  const auto* b = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  size_t i = 0;
  while (i < n) {
    const unsigned c = b[i];
    if (c < 0x80) {
      if ((c < 0x20 && c != '\t' && c != '\n' && c != '\r') || c == 0x7f) {
        *what = "a control character";
        return i;
      }
      ++i;
      continue;
    }
    // Length and the smallest code point of the sequence (anything less is overlong).
    const int len = c >= 0xc2 && c <= 0xdf   ? 2
                    : c >= 0xe0 && c <= 0xef ? 3
                    : c >= 0xf0 && c <= 0xf4 ? 4
                                             : 0;
    uint32_t cp = len == 2 ? c & 0x1f : len == 3 ? c & 0x0f : c & 0x07;
    bool ok = len > 0 && i + static_cast<size_t>(len) <= n;
    for (int k = 1; ok && k < len; ++k) {
      ok = (b[i + k] & 0xc0) == 0x80;
      cp = cp << 6 | (b[i + k] & 0x3f);
    }
    ok = ok && !(len == 3 && (cp < 0x800 || (cp >= 0xd800 && cp <= 0xdfff))) &&
         !(len == 4 && (cp < 0x10000 || cp > 0x10ffff));
    if (!ok) {
      *what = "not UTF-8";
      return i;
    }
    i += static_cast<size_t>(len);
  }
  return n;
}

// The first byte of a structure yaml-cpp 0.7 mishandles, or text.size(); *what says which.
// - Flow collections ([...] and {...}) nested deeper than `max_depth`: no configuration nests
//   more than a few levels, and yaml-cpp stops a runaway nesting at its own limit with the bare
//   message "bad file".
// - A block value that begins with ',' (a flow indicator, which YAML does not allow to start a
//   plain scalar): yaml-cpp loops forever, taking memory, on a document that begins so.
// Brackets and commas inside quotes and comments do not count, nor those inside a plain scalar
// in block context (`a[1]`, `x,y`): a value begins only at a line's start, after "- ", ": " or
// "? ", or after an anchor or tag there.
static size_t first_bad_structure_byte(const std::string& text, int max_depth, std::string* what) {
  int depth = 0;
  char quote = 0;
  bool comment = false;
  bool property = false;  // inside an anchor (&a) or tag (!t) where a block value begins
  char last = '\n';       // the last byte outside quotes and comments that is not a space or tab
  bool spaced = true;     // a space or tab came after `last`
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (comment) {
      comment = c != '\n';
      if (!comment) {
        last = '\n';
        spaced = true;
      }
      continue;
    }
    if (quote) {
      if (quote == '"' && c == '\\') {
        ++i;
      } else if (c == quote) {
        if (quote == '\'' && i + 1 < text.size() && text[i + 1] == '\'') {
          ++i;  // '' is a quote inside a single-quoted scalar
        } else {
          quote = 0;
          last = c;
          spaced = false;
        }
      }
      continue;
    }
    const bool blank = c == ' ' || c == '\t' || c == '\r';
    if (property) {  // it ends at a blank or a flow indicator, and the value begins there
      property = !blank && c != '\n' && c != ',' && c != '[' && c != ']' && c != '{' && c != '}';
      if (property) continue;
    }
    const bool block_indicator = (last == '-' || last == ':' || last == '?') && spaced;
    const bool value_starts =
        depth > 0 ? last == '[' || last == '{' || last == ',' || last == ':' || last == '?'
                  : last == '\n' || block_indicator;
    if (c == '#' && (i == 0 || text[i - 1] == ' ' || text[i - 1] == '\t' || text[i - 1] == '\n')) {
      comment = true;
    } else if ((c == '"' || c == '\'') && value_starts) {
      quote = c;
    } else if ((c == '[' || c == '{') && (depth > 0 || value_starts)) {
      if (++depth > max_depth) {
        *what = "lists and maps nested more than " + std::to_string(max_depth) +
                " deep; expected a configuration value";
        return i;
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    } else if (c == ',' && depth == 0 && value_starts) {
      *what = "a value begins with ','; expected a value (quote text that starts with a comma)";
      return i;
    } else if ((c == '&' || c == '!') && depth == 0 && value_starts) {
      property = true;  // what follows the property still begins the value
      continue;
    }
    if (c == '\n') {
      last = '\n';
      spaced = true;
    } else if (blank) {
      spaced = true;
    } else {
      last = c;
      spaced = false;
    }
  }
  return text.size();
}

// Fails naming the line, byte offset and column of text[offset].
[[noreturn]] static void fail_at_byte(const Reader& r, const std::string& text, size_t offset,
                                      const std::string& what) {
  const size_t newline = offset == 0 ? std::string::npos : text.rfind('\n', offset - 1);
  const size_t column = offset - (newline == std::string::npos ? 0 : newline + 1);
  const auto line =
      1 + std::count(text.begin(), text.begin() + static_cast<ptrdiff_t>(offset), '\n');
  r.fail(static_cast<int>(line), "",
         "byte offset " + std::to_string(offset) + " (column " + std::to_string(column + 1) +
             "): " + what);
}

namespace {
// Records where each document begins and ignores the nodes: the parse that counts documents.
struct DocumentStarts final : YAML::EventHandler {
  std::vector<YAML::Mark> marks;
  void OnDocumentStart(const YAML::Mark& mark) override { marks.push_back(mark); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t,
                const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};
}  // namespace

Config parse_config(const std::string& yaml_text, const std::string& name) {
  const Reader r(name);
  std::string bad_what;
  if (const size_t bad = first_bad_text_byte(yaml_text, &bad_what); bad < yaml_text.size()) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned char>(yaml_text[bad]));
    fail_at_byte(r, yaml_text, bad,
                 std::string("byte ") + hex + " is " + bad_what + "; expected UTF-8 text");
  }
  constexpr int kMaxFlowDepth = 64;
  std::string structure_what;
  if (const size_t at = first_bad_structure_byte(yaml_text, kMaxFlowDepth, &structure_what);
      at < yaml_text.size())
    fail_at_byte(r, yaml_text, at, structure_what);
  // yaml-cpp 0.7's LoadAll loops forever, taking memory, on a document whose first token no
  // node can begin with (it pushes an empty document without consuming the token): parse at
  // most two documents with the Parser instead, so any input ends, and load only the first.
  YAML::Node root;
  try {
    std::istringstream stream(yaml_text);
    YAML::Parser parser(stream);
    DocumentStarts starts;
    for (int n = 0; n < 2 && parser.HandleNextDocument(starts); ++n) {
    }
    if (starts.marks.size() > 1) {
      const YAML::Mark& second = starts.marks[1];
      r.fail(line_of(second), "",
             "byte offset " + std::to_string(second.pos) + " (column " +
                 std::to_string(second.column + 1) +
                 "): expected one YAML document, but a second begins here (a '---', or text "
                 "that cannot continue the first, such as a ',' outside [ ] or { })");
    }
    if (!starts.marks.empty()) root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    r.fail(line_of(e.mark), "", "invalid YAML: " + e.msg);
  }
  if (root.IsNull())
    r.fail(0, "",
           "the configuration is empty; expected a map with the keys walls, cameras, target, "
           "frames");
  if (!root.IsMap())
    r.fail(line_of(root.Mark()), "",
           "expected a map with the top-level keys " + join(structure("top-level").keys()) +
               ", found " + describe(root));
  const Map top(r, Item{root, "", line_of(root.Mark())}, structure("top-level").keys());

  Config cfg;
  cfg.source = name;
  Rig& rig = cfg.rig;
  rig.walls = read_walls(r, top.need("walls", "a list of walls"));
  rig.cameras = read_cameras(r, top.need("cameras", "a list of cameras"), rig.walls);
  rig.target = read_target(r, top.need("target", "the laser-disk target"), cfg);
  const Map frames(r, top.need("frames", "a map with world_from_ground"),
                   structure("frames").keys());
  rig.world_from_ground =
      read_transform(r, frames.need("world_from_ground", "the vehicle's zero pose in world"));
  if (const auto site = frames.get("site_from_world"))
    rig.site_from_world = read_transform(r, *site);
  if (const auto north = frames.get("site_north_azimuth_deg")) {
    if (!rig.site_from_world)
      r.fail(*north, "is the azimuth of north in the site frame: it needs frames.site_from_world");
    const double a = r.number(*north);
    if (!(a >= -360.0 && a <= 360.0))
      r.fail(*north, "expected an angle in degrees within [-360, 360], found " + num(a));
    rig.site_north_azimuth_deg = a;
  }

  read_solver(r, Map(r, section(top, "solver"), solver_options_section().keys()), cfg);
  read_options(r, Map(r, section(top, "detector"), detector_options_section().keys()),
               detector_options_section(), cfg.detector);
  read_association(r, Map(r, section(top, "association"), association_options_section().keys()),
                   rig.target, cfg.association);
  read_pairing(r, Map(r, section(top, "pairing"), pairing_options_section().keys()), rig.cameras,
               cfg.pipeline);
  read_pipeline(r, Map(r, section(top, "pipeline"), pipeline_options_section().keys()), cfg,
                cfg.pipeline);
  read_options(r, Map(r, section(top, "rates"), rate_options_section().keys()),
               rate_options_section(), cfg.pipeline.rates);
  read_options(r, Map(r, section(top, "acquisition"), acquisition_options_section().keys()),
               acquisition_options_section(), cfg.acquisition);
  read_options(r, Map(r, section(top, "lcm"), lcm_options_section().keys()), lcm_options_section(),
               cfg.lcm);
  read_options(r, Map(r, section(top, "record"), record_options_section().keys()),
               record_options_section(), cfg.record);
  read_simulation(r, section(top, "simulation"), rig.walls, cfg.simulation);
  return cfg;
}

Config load_config(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw ConfigError(path, 0, "", "cannot open the configuration file: no such file");
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path, 0, "", "cannot open the configuration file: it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ConfigError(path, 0, "",
                      std::string("cannot open the configuration file: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError(path, 0, "", "cannot read the configuration file");
  return parse_config(text.str(), path);
}

std::string effective_config_yaml(const Config& c) {
  Writer w;
  w.put(0, "# planepose effective configuration: every key, defaults filled in. Lengths in mm,");
  w.put(0, "# angles in degrees, rotations as row-major target_from_source matrices.");
  if (!c.source.empty()) w.put(0, "# Loaded from " + c.source);
  const Rig& rig = c.rig;

  w.put(0, "walls:");
  for (const Wall& wall : rig.walls) {
    w.put(2, "- id: " + quote_string(wall.id));
    w.lines(4, transform_yaml("world_from_wall", wall.world_from_wall));
    w.put(4, "x_range_mm: [" + num(wall.x_min_mm) + ", " + num(wall.x_max_mm) + "]");
    w.put(4, "y_range_mm: [" + num(wall.y_min_mm) + ", " + num(wall.y_max_mm) + "]");
  }

  w.put(0, "cameras:");
  for (const Camera& cam : rig.cameras) {
    const CameraModel& m = cam.model;
    // The schema's keys in its order; its kCustom ones written here.
    const std::map<std::string, std::vector<std::string>> custom = {
        {"id", {}},
        {"wall", {"wall: " + quote_string(rig.walls.at(static_cast<size_t>(cam.wall)).id)}},
        {"resolution",
         {"resolution: [" + std::to_string(m.width) + ", " + std::to_string(m.height) + "]"}},
        {"intrinsics", {intrinsics_yaml(m)}},
        {"distortion", {distortion_yaml(m)}},
        {"camera_from_wall", transform_yaml("camera_from_wall", m.camera_from_wall)},
        {"features", {"features: " + features_yaml(cam.features)}}};
    w.put(2, "- id: " + quote_string(cam.id));
    for (const OptionField<Camera>& f : camera_options_section().fields) {
      if (f.kind() == OptionKind::kCustom)
        w.lines(4, custom.at(f.key));
      else
        w.put(4, std::string(f.key) + ": " + option_value_text(f, cam));
    }
  }

  w.put(0, "target:");
  w.put(2, "coplanarity_tolerance_deg: " + num(c.coplanarity_tolerance_deg));
  w.put(2, "min_disk_angle_deg: " + num(c.min_disk_angle_deg));
  w.lines(2, disks_yaml(rig.target));
  w.put(2, "tm_points_mm:");
  for (const Vec3& p : rig.target.tm_points_in_body) w.put(4, "- " + list_text(p));

  w.put(0, "frames:");
  w.lines(2, transform_yaml("world_from_ground", rig.world_from_ground));
  if (rig.site_from_world) {
    w.lines(2, transform_yaml("site_from_world", *rig.site_from_world));
    if (std::isfinite(rig.site_north_azimuth_deg))
      w.put(2, "site_north_azimuth_deg: " + num(rig.site_north_azimuth_deg));
  }

  w.section("solver", solver_options_section(), c.solver);
  w.section("detector", detector_options_section(), c.detector);
  w.section("association", association_options_section(), c.association);

  w.section("pairing", pairing_options_section(), c.pipeline);
  w.section("pipeline", pipeline_options_section(), c.pipeline);
  w.section("rates", rate_options_section(), c.pipeline.rates);
  w.section("acquisition", acquisition_options_section(), c.acquisition);
  w.section("lcm", lcm_options_section(), c.lcm);
  w.section("record", record_options_section(), c.record);

  const SimulationOptions& sim = c.simulation;
  w.section("simulation", simulation_options_section(), sim);
  w.flow_map(2, plume_options_section(), sim.plumes);
  w.flow_map(2, glint_options_section(), sim.glints);
  w.flow_map(2, reflection_options_section(), sim.reflections);
  w.put(2, sim.occlusions.empty() ? "occlusions: []" : "occlusions:");
  for (const WallOcclusion& o : sim.occlusions)
    w.put(4, "- {wall: " + quote_string(rig.walls.at(static_cast<size_t>(o.wall)).id) +
                 ", x_range_mm: [" + num(o.x_min_mm) + ", " + num(o.x_max_mm) + "], y_range_mm: [" +
                 num(o.y_min_mm) + ", " + num(o.y_max_mm) + "]}");
  return w.str();
}

std::vector<std::pair<std::string, std::string>> config_key_tables() {
  return {{"top-level", options_table(structure("top-level"))},
          {"TRANSFORM", options_table(structure("TRANSFORM"))},
          {"walls[i]", options_table(structure("walls[i]"))},
          {"cameras[i]", options_table(camera_options_section())},
          {"target", options_table(structure("target"))},
          {"target.disks[i]", options_table(structure("target.disks[i]"))},
          {"target.disks[i].fan", options_table(structure("target.disks[i].fan"))},
          {"frames", options_table(structure("frames"))},
          {"simulation.occlusions[i]", options_table(structure("simulation.occlusions[i]"))},
          {"solver", options_table(solver_options_section())},
          {"detector", options_table(detector_options_section())},
          {"association", options_table(association_options_section())},
          {"pairing", options_table(pairing_options_section())},
          {"pipeline", options_table(pipeline_options_section())},
          {"rates", options_table(rate_options_section())},
          {"acquisition", options_table(acquisition_options_section())},
          {"lcm", options_table(lcm_options_section())},
          {"record", options_table(record_options_section())},
          {"simulation", options_table(simulation_options_section())},
          {"simulation.plumes", options_table(plume_options_section())},
          {"simulation.glints", options_table(glint_options_section())},
          {"simulation.reflections", options_table(reflection_options_section())}};
}

}  // namespace planepose
