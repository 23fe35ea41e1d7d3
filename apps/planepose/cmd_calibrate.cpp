// planepose calibrate <walls|camera|zero|target>: the calibration tools of issue 8 (paper section
// 3). Each reads what the test hall produces (total-station CSVs, images, pose recordings), runs
// the calib library, prints (or writes) a Markdown report, and writes the matching rig-YAML section
// to --out and/or into the rig YAML given by --update -- only when the calibration passed its own
// checks, unless --force says otherwise (and the log says so).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/calib.hpp"
#include "planepose/config.hpp"
#include "planepose/imageio.hpp"

namespace planepose::app {

namespace {

namespace fs = std::filesystem;

std::string f(const char* format, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

Vec3 parse_vec3(const std::string& option, const std::string& s) {
  const auto parts = split_list(s);
  Vec3 v;
  try {
    if (parts.size() != 3) throw std::invalid_argument(s);
    for (int i = 0; i < 3; ++i) v[i] = std::stod(parts[static_cast<size_t>(i)]);
  } catch (const std::exception&) {
    throw UsageError("calibrate: --" + option + ": expected X,Y,Z in mm, found '" + s + "'");
  }
  return v;
}

// --- the YAML sections ---

// A block of the configuration writer (config.hpp) with the calibration's stamp on its first
// line, so that a file shows where and when its values came from.
std::vector<std::string> stamped(std::vector<std::string> block, const std::string& comment) {
  block.front() += "  # " + comment;
  return block;
}

int indent_of(const std::string& line) {
  int n = 0;
  while (n < static_cast<int>(line.size()) && line[static_cast<size_t>(n)] == ' ') ++n;
  return n;
}

bool blank_or_comment(const std::string& line) {
  const size_t i = line.find_first_not_of(' ');
  return i == std::string::npos || line[i] == '#';
}

// The text after "KEY:" on a line at `indent` (empty optional when the line is another key).
bool is_key(const std::string& line, int indent, const std::string& key) {
  return indent_of(line) == indent &&
         line.compare(static_cast<size_t>(indent), key.size() + 1, key + ":") == 0;
}

// Replaces (or adds) block KEY of one item of a rig YAML, leaving every other line as it is:
// the item is `- id: ID` in the top-level list `list` (or the top-level map `list` when id is
// empty). Throws UsageError naming the file when the item is not there.
void replace_block(std::vector<std::string>* lines, const std::string& file,
                   const std::string& list, const std::string& id, const std::string& key,
                   const std::vector<std::string>& block) {
  auto& L = *lines;
  size_t top = 0;
  while (top < L.size() && !is_key(L[top], 0, list)) ++top;
  if (top == L.size()) throw UsageError("calibrate: --update: " + file + " has no '" + list + ":'");
  size_t end = top + 1;  // end of the top-level section
  while (end < L.size() && (blank_or_comment(L[end]) || indent_of(L[end]) > 0)) ++end;
  size_t first = top + 1, last = end;
  int key_indent = -1;
  if (!id.empty()) {
    size_t item = first;
    for (; item < end; ++item) {
      const int in = indent_of(L[item]);
      std::string rest = L[item].substr(static_cast<size_t>(in));
      if (rest.rfind("- id:", 0) != 0) continue;
      rest = rest.substr(5);
      if (const size_t hash = rest.find('#'); hash != std::string::npos) rest.resize(hash);
      rest.erase(0, rest.find_first_not_of(" \"'"));
      rest.erase(rest.find_last_not_of(" \"'") + 1);
      if (rest == id) break;
    }
    if (item == end)
      throw UsageError("calibrate: --update: " + file + " has no " + list + " item with id '" + id +
                       "'");
    const int dash = indent_of(L[item]);
    key_indent = dash + 2;
    first = item;
    last = item + 1;
    while (last < end && (blank_or_comment(L[last]) || indent_of(L[last]) > dash)) ++last;
  } else {
    for (size_t i = first; i < end; ++i)
      if (!blank_or_comment(L[i])) {
        key_indent = indent_of(L[i]);
        break;
      }
    if (key_indent < 0) key_indent = 2;
  }
  while (last > first + 1 && blank_or_comment(L[last - 1]) && indent_of(L[last - 1]) <= key_indent)
    --last;  // trailing comments and blanks belong to what follows
  std::vector<std::string> indented;
  for (const std::string& b : block)
    indented.push_back(std::string(static_cast<size_t>(key_indent), ' ') + b);
  for (size_t i = first; i < last; ++i) {
    // "- id: X" carries the item's first key on the dash line: only look at proper key lines.
    if (!is_key(L[i], key_indent, key)) continue;
    size_t j = i + 1;
    while (j < last &&
           (L[j].find_first_not_of(' ') == std::string::npos || indent_of(L[j]) > key_indent))
      ++j;
    L.erase(L.begin() + static_cast<long>(i), L.begin() + static_cast<long>(j));
    L.insert(L.begin() + static_cast<long>(i), indented.begin(), indented.end());
    return;
  }
  L.insert(L.begin() + static_cast<long>(last), indented.begin(), indented.end());
}

struct Edit {
  std::string list, id, key;
  std::vector<std::string> block;
};

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string l;
  while (std::getline(in, l)) out.push_back(l);
  return out;
}

void write_text(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.flush();
    if (!out) throw std::runtime_error(tmp + ": cannot write");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot replace: " + ec.message());
}

struct Output {
  std::string tool;
  std::string report;       // Markdown
  std::string section;      // YAML fragment for --out
  std::vector<Edit> edits;  // for --update
  bool passed = false;
  std::vector<std::string> problems;
};

// The report's title line and the calibration's verdict.
Output start(const std::string& tool, const std::string& title, const std::string& inputs,
             bool passed, const std::vector<std::string>& problems) {
  Output o;
  o.tool = tool;
  o.passed = passed;
  o.problems = problems;
  o.report = "# planepose calibrate " + title + "\n\n" + utc_now() + ", " + inputs + "\n\n";
  return o;
}

// Report, checks, --force, then --out and --update. Returns the exit code.
int finish(const ArgParser& args, Output& o) {
  std::string report = o.report;
  report += "\n## Checks\n\n";
  if (o.passed) report += "All checks passed.\n";
  for (const std::string& p : o.problems) report += "- FAILED: " + p + "\n";
  if (args.has("report")) {
    write_text(args.get("report"), report);
    std::cout << "calibrate " << o.tool << ": report written to " << args.get("report") << "\n";
  } else {
    std::cout << report;
  }
  const bool write = args.has("out") || args.has("update");
  if (!o.passed) {
    std::string list;
    for (const std::string& p : o.problems) list += "\n  - " + p;
    if (!args.has("force")) {
      std::cerr << "planepose calibrate " << o.tool
                << ": the calibration failed its checks:" << list << "\n"
                << (write ? "nothing written; fix the input, or pass --force to write it anyway\n"
                          : "");
      return kExitUsage;
    }
    std::cerr << "planepose calibrate " << o.tool
              << ": WARNING: --force: writing a calibration that FAILED its checks:" << list
              << "\n";
  }
  if (args.has("out")) {
    write_text(args.get("out"), o.section);
    std::cout << "calibrate " << o.tool << ": section written to " << args.get("out") << "\n";
  }
  if (args.has("update")) {
    const std::string path = args.get("update");
    const std::string before = read_file(path);
    std::vector<std::string> lines = lines_of(before);
    for (const Edit& e : o.edits) replace_block(&lines, path, e.list, e.id, e.key, e.block);
    std::string after;
    for (const std::string& l : lines) after += l + "\n";
    // The edited file must still load: a broken rig YAML is never written.
    try {
      parse_config(after, path);
    } catch (const ConfigError& e) {
      throw std::runtime_error(std::string("the updated configuration does not load (") + e.what() +
                               "); " + path + " left unchanged");
    }
    write_text(path, after);
    std::cout << "calibrate " << o.tool << ": updated " << path << "\n";
  }
  return kExitOk;
}

void add_common(ArgParser& a) {
  a.option("out", "FILE", "write the calibrated rig-YAML section to FILE");
  a.option("update", "RIG.yaml",
           "replace only the calibrated section in this rig YAML (checked to load again)");
  a.option("report", "FILE", "write the Markdown report to FILE (default: stdout)");
  a.flag("force", "write --out/--update even when the calibration failed its checks (logged)");
}

template <class Fn>
auto input(Fn&& fn) {
  try {
    return fn();
  } catch (const CalibInputError& e) {
    throw UsageError(std::string("calibrate: ") + e.what());
  } catch (const ImageIoError& e) {
    throw UsageError(std::string("calibrate: ") + e.what());
  }
}

// --- walls ---

constexpr const char* kWallsHelp =
    "Fits each wall's plane to total-station points (robust total least squares), reports its\n"
    "flatness, builds the wall frames and world_from_wall (paper 3.1: world = the wall-1 frame)\n"
    "and checks the walls' relative pose (parallelism, distance).\n\n"
    "Input (--points): CSV with header wall,x_mm,y_mm,z_mm, one row per scanned point, in the\n"
    "instrument frame in millimetres. The instrument must be levelled: its +z is up. Points\n"
    "labelled with the wrong wall, and coordinates in metres, are refused (exit 2).\n\n"
    "Frames: wall k's z is its plane normal, y the instrument's up projected into the wall,\n"
    "x = y cross z. Wall 1's z points into the room (towards the instrument); another wall's z\n"
    "points as wall 1's when they face each other (within 45 deg), else into the room. Wall 1's\n"
    "origin is the foot on it of --origin (instrument frame, default the instrument itself);\n"
    "another wall's origin is the foot of wall 1's origin on it. Wall-frame mark coordinates for\n"
    "'calibrate camera' must be in these frames.\n\n"
    "Output: the walls' world_from_wall (--out: a walls: section; --update: replaces each\n"
    "wall's world_from_wall, nothing else). The report lists per wall the points used, the\n"
    "rejected ones (CSV line, distance), flatness RMS and max, the normal's and offset's sigma,\n"
    "the points' extent in the wall frame (for x_range_mm / y_range_mm), world_from_instrument,\n"
    "parallelism and distance.";

int run_walls(int argc, char** argv) {
  ArgParser args("calibrate walls",
                 "planepose calibrate walls --points FILE [--walls ID,ID] [options]", kWallsHelp);
  args.required("points", "FILE", "total-station points: wall,x_mm,y_mm,z_mm (instrument frame)");
  args.option("walls", "ID,ID",
              "wall ids in order, wall 1 first (default: --config's, else the "
              "CSV's order)");
  args.option("config", "RIG.yaml", "rig whose wall ids to use");
  args.option("origin", "X,Y,Z", "instrument-frame point whose foot on wall 1 is the world origin",
              "0,0,0");
  args.option("max-flatness-mm", "MM", "check: RMS of each wall about its plane", "3");
  args.option("max-parallel-deg", "DEG", "check: facing walls' angle from parallel", "5");
  add_common(args);
  if (!args.parse(argc, argv, 2)) return kExitOk;
  std::vector<std::string> ids = split_list(args.get("walls"));
  if (ids.empty() && args.has("config"))
    for (const Wall& w : load_config(args.get("config")).rig.walls) ids.push_back(w.id);
  const std::string src = args.get("points");
  WallsOptions wo;
  wo.max_flatness_mm = args.get_double("max-flatness-mm");
  wo.max_parallel_deg = args.get_double("max-parallel-deg");
  if (const std::string e = wo.check(); !e.empty()) throw UsageError("calibrate walls: " + e);
  const Vec3 origin = parse_vec3("origin", args.get("origin"));
  const WallsCalibration c = input([&] {
    return calibrate_walls(parse_wall_points_csv(read_file(src), src), ids, origin, wo, src);
  });

  Output o = start("walls", "walls", "points: " + src, c.passed, c.problems);
  std::string& r = o.report;
  r += "| wall | points | rejected | flatness RMS mm | max mm | normal sigma deg | offset sigma mm "
       "| x extent mm | y extent mm |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const WallFit& w : c.walls)
    r += "| " + w.id + " | " + std::to_string(w.points) + " | " +
         std::to_string(w.rejected_lines.size()) + " | " +
         f("%.3f | %.3f | %.5f | ", w.flatness_rms_mm, w.flatness_max_mm, w.normal_sigma_deg) +
         f("%.3f | [%.1f, %.1f] | ", w.offset_sigma_mm, w.x_min_mm, w.x_max_mm) +
         f("[%.1f, %.1f] |\n", w.y_min_mm, w.y_max_mm);
  for (const WallFit& w : c.walls)
    for (size_t i = 0; i < w.rejected_lines.size(); ++i)
      r += "- rejected: " + w.id + ", " + src + ":" + std::to_string(w.rejected_lines[i]) +
           f(", %.2f mm from the plane\n", w.rejected_mm[i]);
  for (size_t k = 1; k < c.walls.size(); ++k)
    r += "\n" + c.walls[k].id + " against " + c.walls[0].id +
         f(": %.5f deg from parallel, %.2f mm apart (centroid from wall-1 plane)\n",
           c.parallelism_deg[k - 1], c.distance_mm[k - 1]);
  const Vec3 it = c.world_from_instrument.translation;
  r +=
      "\nworld_from_instrument translation " + f("[%.2f, %.2f, %.2f] mm\n", it.x(), it.y(), it.z());
  o.section = "walls:\n";
  for (size_t k = 0; k < c.walls.size(); ++k) {
    const WallFit& w = c.walls[k];
    o.section += "  - id: " + w.id + "\n";
    const auto block = stamped(transform_yaml("world_from_wall", c.world_from_wall[k]),
                               "planepose calibrate walls " + utc_now());
    for (const std::string& l : block) o.section += "    " + l + "\n";
    o.section += "    x_range_mm: [" +
                 f("%.0f, %.0f", std::floor(w.x_min_mm), std::ceil(w.x_max_mm)) +
                 "]\n    y_range_mm: [" +
                 f("%.0f, %.0f", std::floor(w.y_min_mm), std::ceil(w.y_max_mm)) + "]\n";
    o.edits.push_back({"walls", w.id, "world_from_wall", block});
  }
  return finish(args, o);
}

// --- camera ---

constexpr const char* kCameraHelp =
    "camera_from_wall of one camera (and, with --intrinsics, its intrinsics and distortion)\n"
    "from images of its wall carrying dark calibration marks.\n\n"
    "Inputs: --marks, a CSV with header id,x_mm,y_mm[,z_mm]: the marks measured by total station\n"
    "in the camera's wall frame (mm; z, the small distance off the wall surface, 0 if absent);\n"
    "--images, the camera's images (PNG/TIFF, 8/16 bit) of the lit wall: dark discs of 2..40 px\n"
    "radius. The first image is the camera in its measuring position: its pose is the result;\n"
    "further images (--intrinsics, taken from other poses) only add to the intrinsics.\n\n"
    "Method: marks detected with sub-pixel centres (darkness-weighted centroids), matched to the\n"
    "CSV through the configured camera model as a prior (a common shift of up to --search-px,\n"
    "then candidates within --gate-px and a RANSAC homography; missing and extra marks are\n"
    "fine), OpenCV solvePnP / calibrateCamera (k3 kept at its configured value) to start, then a\n"
    "Ceres bundle adjustment with each mark's position a parameter under its survey noise\n"
    "(--survey-sigma-mm); outliers rejected; covariance from Ceres.\n\n"
    "Frames: camera x right, y down, z forward (OpenCV); pixels with the origin at the centre of\n"
    "the top-left pixel.\n\n"
    "Output: cameras[ID].camera_from_wall (and intrinsics, distortion with --intrinsics). The\n"
    "report lists the RMS, every mark's residual, the rejected marks and the 1-sigma of the\n"
    "rotation (deg), the camera centre in the wall frame (mm) and the intrinsics.\n"
    "Too few marks, collinear or clustered marks, a CSV that does not match, an image without\n"
    "marks, or coordinates in metres: exit 2 with what to fix.";

int run_camera(int argc, char** argv) {
  ArgParser args(
      "calibrate camera",
      "planepose calibrate camera --config RIG.yaml --camera ID --marks FILE --images A[,B..]",
      kCameraHelp);
  args.required("config", "FILE", "the rig YAML (the camera's prior model and size)");
  args.required("camera", "ID", "camera id in the rig");
  args.required("marks", "FILE", "surveyed marks: id,x_mm,y_mm[,z_mm] in the wall frame");
  args.required("images", "A[,B..]", "images of the marks; the first in the measuring position");
  args.flag("intrinsics", "also estimate fx, fy, cx, cy, k1, k2, p1, p2 (needs >= 3 images)");
  args.option("survey-sigma-mm", "MM", "total-station noise per mark coordinate", "0.3");
  args.option("gate-px", "PX", "match gate around a predicted mark", "60");
  args.option("search-px", "PX", "largest common error of the prior's predictions", "400");
  args.option("min-contrast", "DN", "darkest level of a mark below the wall (8-bit scale)", "15");
  args.option("max-rms-px", "PX", "check: reprojection RMS", "1");
  add_common(args);
  if (!args.parse(argc, argv, 2)) return kExitOk;
  const Config cfg = load_config(args.get("config"));
  const Camera* cam = nullptr;
  for (const Camera& c : cfg.rig.cameras)
    if (c.id == args.get("camera")) cam = &c;
  if (!cam)
    throw UsageError("calibrate camera: --camera: " + args.get("config") + " has no camera '" +
                     args.get("camera") + "'");
  CameraCalibOptions co;
  co.estimate_intrinsics = args.has("intrinsics");
  co.survey_sigma_mm = args.get_double("survey-sigma-mm");
  co.match.gate_px = args.get_double("gate-px");
  co.match.search_px = args.get_double("search-px");
  co.detector.min_contrast_dn = args.get_double("min-contrast");
  co.max_rms_px = args.get_double("max-rms-px");
  if (const std::string e = co.check(); !e.empty()) throw UsageError("calibrate camera: " + e);
  const std::string marks_file = args.get("marks");
  const auto marks = input([&] {
    auto m = parse_points_csv(read_file(marks_file), marks_file);
    std::vector<Vec3> p;
    for (const auto& s : m) p.push_back(s.position_mm);
    check_extent_mm(p, 100.0, marks_file, "the marks' coordinates");
    return m;
  });
  std::vector<MarkView> views;
  for (const std::string& file : split_list(args.get("images"))) {
    const Image img = input([&] { return read_image(file); });
    if (img.width != cam->model.width || img.height != cam->model.height)
      throw UsageError("calibrate camera: " + file + " is " + std::to_string(img.width) + " x " +
                       std::to_string(img.height) + " px, camera '" + cam->id + "' delivers " +
                       std::to_string(cam->model.width) + " x " +
                       std::to_string(cam->model.height));
    Image copy = img;
    MarkView v{file, detect_marks(copy.view(), co.detector), {}};
    v.matches = match_marks(v.detections, marks, cam->model, co.match);
    views.push_back(std::move(v));
  }
  const CameraCalibration c = input([&] { return calibrate_camera(views, marks, cam->model, co); });

  Output o =
      start("camera", "camera " + cam->id,
            "marks: " + marks_file + ", images: " + args.get("images"), c.passed, c.problems);
  std::string& r = o.report;
  r += "views " + std::to_string(c.views) + ", marks detected " + std::to_string(c.marks_detected) +
       ", used " + std::to_string(c.marks_used) + f(", reprojection RMS %.4f px", c.rms_px) +
       f(", spread %.3f, image coverage %.1f%%\n\n", c.spread, 100 * c.coverage);
  const Vec3 centre = c.model.camera_from_wall.inverse().translation;
  r += "camera centre in the wall frame " +
       f("[%.3f, %.3f, %.3f] mm", centre.x(), centre.y(), centre.z()) + ", sigma " +
       f("[%.3f, %.3f, %.3f] mm\n", c.centre_sigma_mm.x(), c.centre_sigma_mm.y(),
         c.centre_sigma_mm.z());
  r += "rotation sigma (camera axes) " + f("[%.5f, %.5f, %.5f] deg\n", c.rotation_sigma_deg.x(),
                                           c.rotation_sigma_deg.y(), c.rotation_sigma_deg.z());
  const Intrinsics& k = c.model.intrinsics;
  const Distortion& d = c.model.distortion;
  r += f("intrinsics fx %.3f fy %.3f ", k.fx, k.fy) + f("cx %.3f cy %.3f px", k.cx, k.cy) +
       f(", distortion k1 %.6f k2 %.6f ", d.k1, d.k2) +
       f("p1 %.6f p2 %.6f k3 %.6f", d.p1, d.p2, d.k3) +
       (co.estimate_intrinsics ? " (estimated)\n" : " (configured, held)\n");
  if (!c.intrinsics_sigma.empty()) {
    r += "intrinsics sigma:";
    const char* names[9] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
    for (int i = 0; i < 9; ++i)
      r +=
          std::string(" ") + names[i] + " " + f("%.4g", c.intrinsics_sigma[static_cast<size_t>(i)]);
    r += "\n";
  }
  r += "\n| view | mark | u px | v px | du px | dv px | |\n|---|---|---|---|---|---|---|\n";
  for (const MarkResidual& m : c.residuals)
    r += "| " + std::to_string(m.view) + " | " + m.id + " | " +
         f("%.3f | %.3f | ", m.pixel.x(), m.pixel.y()) +
         f("%.4f | %.4f | ", m.residual.x(), m.residual.y()) + (m.rejected ? "REJECTED" : "") +
         " |\n";
  const std::string stamp =
      "planepose calibrate camera " + utc_now() + f(", RMS %.3f px", c.rms_px);
  const auto block = stamped(transform_yaml("camera_from_wall", c.model.camera_from_wall), stamp);
  o.section = "cameras:\n  - id: " + cam->id + "\n";
  const std::vector<std::string> intr_lines = {intrinsics_yaml(c.model), distortion_yaml(c.model)};
  if (co.estimate_intrinsics) {
    for (const std::string& l : intr_lines) o.section += "    " + l + "\n";
    o.edits.push_back({"cameras", cam->id, "intrinsics", {intr_lines[0]}});
    o.edits.push_back({"cameras", cam->id, "distortion", {intr_lines[1]}});
  }
  for (const std::string& l : block) o.section += "    " + l + "\n";
  o.edits.push_back({"cameras", cam->id, "camera_from_wall", block});
  return finish(args, o);
}

// --- zero ---

constexpr const char* kZeroHelp =
    "The ground frame, frames.world_from_ground (paper 3.1: the body frame at the zero instant),\n"
    "from the vehicle standing at its zero pose:\n"
    "  --prisms-body FILE --prisms FILE: prisms on the vehicle, CSVs id,x_mm,y_mm,z_mm: their\n"
    "    body-frame coordinates and the same prisms measured by total station at the zero pose,\n"
    "    in the world frame, or in the instrument frame when --walls-points (the walls' survey\n"
    "    from the same station, as for 'calibrate walls', with its --origin) gives the world;\n"
    "  --poses FILE: a pose CSV (docs/formats.md; seq,timestamp_ns,x_mm,y_mm,z_mm,qw,...)\n"
    "    measured at the zero pose with --config's world_from_ground: the mean pose (quaternion\n"
    "    mean) composed onto it, OK poses only.\n"
    "The report gives the result, the prisms' residuals or the poses' spread (1-sigma, mm and\n"
    "arcsec). Output: frames.world_from_ground.";

int run_zero(int argc, char** argv) {
  ArgParser args("calibrate zero",
                 "planepose calibrate zero (--prisms-body F --prisms F | --poses F) [options]",
                 kZeroHelp);
  args.option("config", "RIG.yaml", "the rig (needed with --poses: the configured ground)");
  args.option("prisms-body", "FILE", "prism coordinates in the body frame: id,x_mm,y_mm,z_mm");
  args.option("prisms", "FILE", "the prisms measured at the zero pose: id,x_mm,y_mm,z_mm");
  args.option("walls-points", "FILE",
              "walls survey of the same station: --prisms are then in the "
              "instrument frame");
  args.option("origin", "X,Y,Z", "as calibrate walls --origin", "0,0,0");
  args.option("poses", "FILE", "pose CSV recorded at the zero pose");
  args.option("max-rms-mm", "MM", "check: prism fit residual RMS", "1");
  args.option("max-spread-mm", "MM", "check: poses' position spread (1-sigma)", "0.5");
  args.option("max-spread-arcsec", "AS", "check: poses' attitude spread (1-sigma)", "30");
  add_common(args);
  if (!args.parse(argc, argv, 2)) return kExitOk;
  const bool prisms = args.has("prisms") || args.has("prisms-body");
  if (prisms == args.has("poses"))
    throw UsageError("calibrate zero: give either --prisms-body and --prisms, or --poses");
  ZeroCalibration z;
  std::string inputs;
  if (prisms) {
    if (!args.has("prisms") || !args.has("prisms-body"))
      throw UsageError("calibrate zero: --prisms and --prisms-body go together");
    const std::string pb = args.get("prisms-body"), pw = args.get("prisms");
    inputs = "prisms: " + pw + ", body: " + pb;
    z = input([&] {
      const auto body = parse_points_csv(read_file(pb), pb, true);
      auto world = parse_points_csv(read_file(pw), pw, true);
      if (args.has("walls-points")) {
        const std::string wp = args.get("walls-points");
        const WallsCalibration w =
            calibrate_walls(parse_wall_points_csv(read_file(wp), wp), {},
                            parse_vec3("origin", args.get("origin")), WallsOptions{}, wp);
        for (auto& p : world) p.position_mm = w.world_from_instrument * p.position_mm;
      }
      return zero_from_prisms(body, world, args.get_double("max-rms-mm"), pw);
    });
  } else {
    if (!args.has("config")) throw UsageError("calibrate zero: --poses needs --config");
    const Config cfg = load_config(args.get("config"));
    const std::string pf = args.get("poses");
    inputs = "poses: " + pf;
    z = input([&] {
      std::vector<Rigid3> poses;
      for (const PoseRecord& p : parse_pose_csv(read_file(pf), pf))
        if (p.status == PoseStatus::kOk) poses.push_back(p.ground_from_body);
      return zero_from_poses(poses, cfg.rig.world_from_ground, args.get_double("max-spread-mm"),
                             args.get_double("max-spread-arcsec"));
    });
  }
  Output o = start("zero", "zero", inputs, z.passed, z.problems);
  std::string& r = o.report;
  const Vec3 t = z.world_from_ground.translation;
  const Euler e = euler_from_rotation(z.world_from_ground.rotation);
  r += "world_from_ground: translation " + f("[%.3f, %.3f, %.3f] mm", t.x(), t.y(), t.z()) +
       ", euler (pitch, yaw, roll) " +
       f("[%.5f, %.5f, %.5f] deg\n", rad_to_deg(e.pitch), rad_to_deg(e.yaw), rad_to_deg(e.roll));
  r += std::to_string(z.samples) + (prisms ? " prisms" : " poses") + ", 1-sigma position " +
       f("[%.3f, %.3f, %.3f] mm", z.position_sigma_mm.x(), z.position_sigma_mm.y(),
         z.position_sigma_mm.z()) +
       ", attitude " +
       f("[%.2f, %.2f, %.2f] arcsec\n", z.rotation_sigma_arcsec.x(), z.rotation_sigma_arcsec.y(),
         z.rotation_sigma_arcsec.z());
  if (prisms) {
    r += f("prism fit RMS %.3f mm\n\n| prism | residual mm |\n|---|---|\n", z.rms_mm);
    for (size_t i = 0; i < z.ids.size(); ++i)
      r += "| " + z.ids[i] + f(" | %.3f |\n", z.residuals_mm[i]);
  }
  const auto block = stamped(transform_yaml("world_from_ground", z.world_from_ground),
                             "planepose calibrate zero " + utc_now());
  o.section = "frames:\n";
  for (const std::string& l : block) o.section += "  " + l + "\n";
  o.edits.push_back({"frames", "", "world_from_ground", block});
  return finish(args, o);
}

// --- target ---

constexpr const char* kTargetHelp =
    "The target's own geometry -- each disk's centre and each beam end's direction in the body\n"
    "frame (the manufacturing errors of paper 4.3) -- from frames of the vehicle at known\n"
    "attitudes, by a joint Ceres adjustment over all spots with the rig's walls, cameras and\n"
    "world_from_ground held as configured (calibrate those first).\n\n"
    "Inputs: --frames, an image folder (frames.csv seq,camera,timestamp_ns,file and\n"
    "the images); --attitudes, a CSV seq,alpha_deg,beta_deg,gamma_deg[,x_mm,y_mm,z_mm]: the\n"
    "attitude device's ground_from_body per frame seq (pitch about Z, yaw about Y, roll about X,\n"
    "R = Rz Ry Rx; the stage position in mm, 0 if absent). Spots are detected with the config's\n"
    "detector and labelled by the nearest spot predicted from the configured target (within\n"
    "--gate-px). Attitudes spread over the motion range and positions across the room separate a\n"
    "disk centre's offset from its beams' tilts.\n\n"
    "Output: target.disks (centre_mm, beams as body directions -- each beam's line, the mean of\n"
    "its two ends -- and the fitted normal). The report gives per beam the straightness (angle\n"
    "between its + and reversed - end) and its angle from the disk plane, in arcsec with 1-sigma,\n"
    "flags bent beams (straightness above 3 sigma), the centres with their sigma and the RMS.";

int run_target(int argc, char** argv) {
  ArgParser args("calibrate target",
                 "planepose calibrate target --config RIG.yaml --frames DIR --attitudes FILE",
                 kTargetHelp);
  args.required("config", "FILE", "the rig YAML (walls, cameras, ground and the nominal target)");
  args.required("frames", "DIR", "image folder of the vehicle at the known attitudes");
  args.required("attitudes", "FILE", "seq,alpha_deg,beta_deg,gamma_deg[,x_mm,y_mm,z_mm]");
  args.option("gate-px", "PX", "label a spot by the nearest prediction within this", "15");
  args.option("pixel-sigma-px", "PX", "centroid noise (the residuals scale it when larger)",
              "0.03");
  add_common(args);
  if (!args.parse(argc, argv, 2)) return kExitOk;
  const Config cfg = load_config(args.get("config"));
  const double gate = args.get_double("gate-px");
  TargetCalibOptions to;
  to.pixel_sigma_px = args.get_double("pixel-sigma-px");
  if (const std::string e = to.check(); !e.empty()) throw UsageError("calibrate target: " + e);
  const std::string af = args.get("attitudes");
  const auto attitudes = input([&] { return parse_attitudes_csv(read_file(af), af); });
  const ImageFolder folder = input([&] { return ImageFolder::open(args.get("frames")); });
  std::vector<Rigid3> poses;
  std::map<int64_t, int> pose_of_seq;
  for (const KnownAttitude& a : attitudes) {
    pose_of_seq[a.seq] = static_cast<int>(poses.size());
    poses.push_back(world_from_body(cfg.rig, a.ground_from_body));
  }
  SpotDetector detector(cfg.detector);
  DetectionResult det;
  std::vector<TargetObservation> obs;
  int frames = 0, unlabelled = 0;
  for (const FrameRecord& fr : folder.frames) {
    const auto it = pose_of_seq.find(fr.seq);
    if (it == pose_of_seq.end()) continue;  // a frame without a known attitude
    int cam = -1;
    for (size_t c = 0; c < cfg.rig.cameras.size(); ++c)
      if (cfg.rig.cameras[c].id == fr.camera) cam = static_cast<int>(c);
    if (cam < 0)
      throw UsageError("calibrate target: " + folder.dir +
                       "/frames.csv:" + std::to_string(fr.line) + ": camera '" + fr.camera +
                       "' is not in " + args.get("config"));
    Image img = input([&] { return folder.load(fr); });
    detector.detect(img.view(), &det);
    ++frames;
    // Each predicted spot takes the nearest detected one, if no other prediction is nearer.
    std::vector<PredictedPixel> pred;
    for (const PredictedPixel& p : predict_pixels(cfg.rig, poses[static_cast<size_t>(it->second)]))
      if (p.camera == cam) pred.push_back(p);
    for (const PredictedPixel& p : pred) {
      int best = -1;
      double best_d = gate;
      for (size_t i = 0; i < det.spots.size(); ++i) {
        const double d = (det.spots[i].pixel - p.pixel).norm();
        if (d < best_d) best_d = d, best = static_cast<int>(i);
      }
      if (best < 0) {
        ++unlabelled;
        continue;
      }
      bool nearer = false;
      for (const PredictedPixel& q : pred)
        if (!(q.spot.label == p.spot.label) &&
            (det.spots[static_cast<size_t>(best)].pixel - q.pixel).norm() < best_d)
          nearer = true;
      if (nearer) {
        ++unlabelled;
        continue;
      }
      obs.push_back({it->second, cam, p.spot.label, det.spots[static_cast<size_t>(best)].pixel});
    }
  }
  TargetCalibration t = input([&] { return calibrate_target(cfg.rig, poses, obs, to); });
  // The rig refuses beams off their disk plane beyond its tolerance: say so before writing.
  for (const BeamCalib& b : t.beams)
    if (std::abs(b.off_plane_arcsec) > cfg.coplanarity_tolerance_deg * 3600.0) {
      t.passed = false;
      t.problems.push_back(
          "beam " + cfg.rig.target.disks[static_cast<size_t>(b.disk)].id +
          std::to_string(b.beam + 1) +
          f(" is %.1f arcsec off its disk plane, beyond target.coplanarity_tolerance_deg "
            "(%.1f arcsec); raise the tolerance if the disk really is so",
            b.off_plane_arcsec, cfg.coplanarity_tolerance_deg * 3600.0));
    }

  Output o = start("target", "target", "frames: " + args.get("frames") + ", attitudes: " + af,
                   t.passed, t.problems);
  std::string& r = o.report;
  r += std::to_string(poses.size()) + " attitudes, " + std::to_string(frames) + " frames, " +
       std::to_string(t.observations) + " spots labelled (" + std::to_string(unlabelled) +
       " predicted spots without a detection)" + f(", RMS %.4f px\n\n", t.rms_px);
  r += "| disk | centre mm | sigma mm |\n|---|---|---|\n";
  for (size_t k = 0; k < t.disks.size(); ++k) {
    const Vec3& c = t.disks[k].center_in_body;
    const Vec3& s = t.disks[k].center_sigma_mm;
    r += "| " + cfg.rig.target.disks[k].id + " | " + f("[%.3f, %.3f, %.3f]", c.x(), c.y(), c.z()) +
         " | " + f("[%.3f, %.3f, %.3f] |\n", s.x(), s.y(), s.z());
  }
  r += "\n| beam | spots | line sigma arcsec | straightness arcsec | off plane arcsec | |\n"
       "|---|---|---|---|---|---|\n";
  for (const BeamCalib& b : t.beams)
    r += "| " + cfg.rig.target.disks[static_cast<size_t>(b.disk)].id + std::to_string(b.beam + 1) +
         " | " + std::to_string(b.spots) + " | " + f("%.2f | ", b.line_sigma_arcsec) +
         f("%.1f +- %.1f | ", b.straightness_arcsec, b.straightness_sigma_arcsec) +
         f("%.1f +- %.1f | ", b.off_plane_arcsec, b.off_plane_sigma_arcsec) +
         (b.bent ? "BENT" : "") + " |\n";
  const auto block = stamped(disks_yaml(t.target), "planepose calibrate target " + utc_now());
  o.section = "target:\n";
  for (const std::string& l : block) o.section += "  " + l + "\n";
  o.edits.push_back({"target", "", "disks", block});
  return finish(args, o);
}

}  // namespace

int cmd_calibrate(int argc, char** argv) {
  const std::string usage =
      "usage: planepose calibrate <walls|camera|zero|target> [OPTIONS]   (planepose calibrate TOOL "
      "--help)\n\n"
      "  walls   wall planes, flatness and world_from_wall from total-station points\n"
      "  camera  camera_from_wall (and intrinsics) from images of surveyed dark marks\n"
      "  zero    the ground frame (world_from_ground) from prisms or a recording at rest\n"
      "  target  beam directions and disk centres from frames at known attitudes\n\n"
      "Each writes a Markdown report (--report, else stdout) and the matching rig-YAML section\n"
      "(--out FILE and/or --update RIG.yaml), only when its own checks pass (--force: anyway,\n"
      "logged). Lengths in mm, angles in degrees; exit 2 for bad input with what to fix.\n";
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cout << usage;
    return argc < 2 ? kExitUsage : kExitOk;
  }
  const std::string tool = argv[1];
  if (tool == "walls") return run_walls(argc, argv);
  if (tool == "camera") return run_camera(argc, argv);
  if (tool == "zero") return run_zero(argc, argv);
  if (tool == "target") return run_target(argc, argv);
  throw UsageError("calibrate: unknown tool '" + tool + "'; tools: walls, camera, zero, target");
}

}  // namespace planepose::app
