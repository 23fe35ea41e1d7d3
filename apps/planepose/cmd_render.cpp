// planepose render: the simulated rig's frames written to an image folder (docs/formats.md), with
// the truth of every pose, spot and distractor.
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/associate.hpp"
#include "planepose/config.hpp"
#include "planepose/imageio.hpp"
#include "planepose/render.hpp"

namespace planepose::app {

namespace {

namespace fs = std::filesystem;

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// A camera id as a folder name: ids are free text in the config.
std::string path_safe(const std::string& id) {
  std::string out;
  for (const char c : id)
    out +=
        (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  return out.empty() || out == "." || out == ".." ? "camera" : out;
}

// Counts over the annotated frames of one camera, for the closing summary.
struct AnnotateTotals {
  int frames = 0, detected = 0, assigned = 0, wrong = 0, missed = 0, rejected = 0;
  std::map<std::string, int> reasons;
  std::string last_picture;
};

std::string label_text(const Rig& rig, const SpotLabel& l) {
  return rig.target.disks[static_cast<size_t>(l.disk)].id + std::to_string(l.beam) +
         (l.end > 0 ? "+" : "-");
}

// The picture a person looks at, from what the measurement pipeline made of the frame: each
// detected spot labelled by the beam the association gave it (green; "?" when unassigned, "!"
// after the label when the truth says another beam's spot is there), each rejected blob with
// its reason (red), and each visible truth spot that no detection found (orange).
void annotate(const std::string& out, const std::string& dir, const char* name, const Rig& rig,
              int camera, int64_t trigger_ns, const FrameTruth& truth,
              const DetectionResult& detection, const AssociationResult& association,
              const ImageView& image, AnnotateTotals& totals) {
  std::vector<ImageMark> marks;
  std::vector<const AssignedSpot*> assigned(detection.spots.size(), nullptr);
  for (const AssignedSpot& a : association.assigned)
    if (a.camera == camera && a.index >= 0 && static_cast<size_t>(a.index) < assigned.size())
      assigned[static_cast<size_t>(a.index)] = &a;
  // A detection matches a truth spot within the footprint plus the motion blur.
  const auto near = [](const SpotTruth& t, const Vec2& p) {
    return (t.pixel - p).norm() <= std::max(3.0, t.blur_px + 2.0 * t.sigma_major_px);
  };
  for (size_t i = 0; i < detection.spots.size(); ++i) {
    const Spot& s = detection.spots[i];
    std::string label = "?";
    if (const AssignedSpot* a = assigned[i]) {
      label = label_text(rig, a->label);
      ++totals.assigned;
      for (const SpotTruth& t : truth.spots)
        if (t.label == a->label && t.state == SpotState::kVisible && !near(t, s.pixel)) {
          label += "!";
          ++totals.wrong;
        }
    }
    marks.push_back({s.pixel, 3 * std::max(1.0, s.sigma_major_px), label, ImageMark::Kind::kSpot});
  }
  for (const RejectedBlob& b : detection.rejected) {
    // Blobs too small to be a spot (noise, hot pixels, plume texture) are many: a plain small
    // circle each, so that the reasons of the others stay readable.
    const bool small = b.reason == BlobReason::kTooSmall;
    marks.push_back({b.pixel, small ? 3.0 : std::max(4.0, 3 * b.sigma_major_px),
                     small ? "" : to_string(b.reason), ImageMark::Kind::kRejected});
    ++totals.reasons[to_string(b.reason)];
  }
  for (const SpotTruth& t : truth.spots) {
    if (t.state != SpotState::kVisible) continue;
    bool found = false;
    for (const Spot& s : detection.spots) found = found || near(t, s.pixel);
    if (found) continue;
    marks.push_back({t.pixel, 3 * std::max(1.0, t.sigma_major_px),
                     label_text(rig, t.label) + " missed", ImageMark::Kind::kDistractor});
    ++totals.missed;
  }
  ++totals.frames;
  totals.detected += static_cast<int>(detection.spots.size());
  totals.rejected += static_cast<int>(detection.rejected.size());
  const fs::path dir_path = fs::path(out) / "annotated" / dir;
  std::error_code ec;
  fs::create_directories(dir_path, ec);
  totals.last_picture = (dir_path / (std::string(name) + ".png")).string();
  write_annotated_png(
      totals.last_picture, image, marks,
      rig.cameras[static_cast<size_t>(camera)].id + " " + std::to_string(trigger_ns) +
          " ns: green spot BEAM (? unassigned), red rejected (small: too-small), orange missed");
}

// --occlude WALL:XMIN:XMAX:YMIN:YMAX (wall by id; the numbers are the last four fields).
WallOcclusion parse_occlusion(const std::string& arg, const Rig& rig) {
  const std::string usage =
      "render: --occlude expects WALL:XMIN:XMAX:YMIN:YMAX (mm, wall coordinates), got '" + arg +
      "'";
  std::vector<std::string> parts;
  std::string rest = arg;
  for (int i = 0; i < 4; ++i) {
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos) throw UsageError(usage);
    parts.insert(parts.begin(), rest.substr(colon + 1));
    rest = rest.substr(0, colon);
  }
  WallOcclusion o;
  for (size_t w = 0; w < rig.walls.size(); ++w)
    if (rig.walls[w].id == rest) o.wall = static_cast<int>(w);
  if (o.wall < 0) {
    std::string ids;
    for (const Wall& w : rig.walls) ids.append(ids.empty() ? "" : ", ").append(w.id);
    throw UsageError("render: --occlude: no wall has id '" + rest + "'; walls: " + ids);
  }
  double v[4];
  for (int i = 0; i < 4; ++i) {
    char* end = nullptr;
    v[i] = std::strtod(parts[static_cast<size_t>(i)].c_str(), &end);
    if (parts[static_cast<size_t>(i)].empty() || *end != '\0' || !std::isfinite(v[i]))
      throw UsageError(usage);
  }
  o.x_min_mm = v[0];
  o.x_max_mm = v[1];
  o.y_min_mm = v[2];
  o.y_max_mm = v[3];
  if (!(o.x_min_mm < o.x_max_mm && o.y_min_mm < o.y_max_mm))
    throw UsageError(usage + ": needs XMIN < XMAX and YMIN < YMAX");
  return o;
}

// Creates (or, with --overwrite, reuses) the output folder. A path that cannot be a folder is a
// usage error (exit 2); a folder that cannot be created or written is a runtime failure (exit 3,
// from the ImageIoError the writer throws).
void check_out_dir(const std::string& dir, bool overwrite) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return;
  if (!fs::is_directory(dir, ec))
    throw UsageError("render: --out " + dir + " exists and is not a folder");
  if (!overwrite && !fs::is_empty(dir, ec))
    throw UsageError("render: --out " + dir +
                     " is not empty; choose a new folder or pass --overwrite");
}

}  // namespace

int cmd_render(int argc, char** argv) {
  ArgParser args(
      "render",
      "planepose render --config FILE --out DIR [--trajectory NAME|CSV] [--frames N] [--seed S] "
      "[...]",
      "Renders the rig's cameras for a vehicle motion into an image folder (docs/formats.md):\n"
      "a PNG per camera and frame (8 or 16 bit as the camera's pixel format) under DIR/CAMERA/,\n"
      "frames.csv (seq,camera,timestamp_ns,file; timestamp = trigger instant), truth.csv (the\n"
      "pose ground_from_body at mid-exposure = trigger + exposure / 2), spots.csv (every spot\n"
      "of every frame: label, state, mid-exposure pixel, rendered centroid, flux, footprint)\n"
      "and distractors.csv (plumes, glints, reflections). Frame k is triggered at\n"
      "time-origin + start + k / rate (the cameras' common rate). The same seed and instant\n"
      "give the same bytes as the simulated cameras of `planepose sim`. Sensor model and\n"
      "distractors come from the config's simulation section; the switches below override it.");
  add_config_option(args, Need::kRequired);
  args.required("out", "DIR", "output folder (created; must be new or empty unless --overwrite)");
  add_trajectory_option(args, "paper-5.2");
  args.option("frames", "N", "frames per camera", "100");
  args.option("seed", "S", "random seed of noise and distractors (integer >= 0)", "1");
  args.option("start", "S", "trajectory time of the first frame, seconds", "0");
  args.option("time-origin", "NS",
              "timestamp of trajectory time 0, ns (e.g. the Unix time of a sim run)", "0");
  args.option("format", "png|tiff", "image file format", "png");
  args.flag("noise-free", "no read noise, shot noise or hot pixels (background and spots stay)");
  args.option("plumes", "N", "flame / hot-gas plumes per camera (config simulation.plumes.count)");
  args.option("glints", "N", "glint sites per camera (config simulation.glints.count)");
  args.option("reflections", "FRACTION",
              "share of spots with a weak reflection (config simulation.reflections.fraction)");
  args.option("occlude", "WALL:XMIN:XMAX:YMIN:YMAX",
              "hide a wall rectangle (mm) from the beams, in addition to the config's");
  args.option("drop-spots", "P", "probability that a spot flickers off in a frame");
  args.option("hot-pixels", "FRACTION", "share of fixed-pattern hot pixels");
  args.flag("overwrite", "write into an existing, non-empty --out folder");
  args.flag("annotate",
            "also run the measurement's detector and beam association (FrameTracker, the config's "
            "detector and association sections) on the frames and write annotated/CAMERA/"
            "NNNNNN.png: each detected spot labelled DISK BEAM END as associated, rejected blobs "
            "with their reason, missed truth spots; prints per camera what was found");
  args.flag("timing", "print the render throughput (render only, one core) and write time");
  if (!args.parse(argc, argv, 1)) return kExitOk;
  const Config config = load_config(args.get("config"));
  const Rig& rig = config.rig;
  const Trajectory trajectory = trajectory_from_arg(args.get("trajectory"));

  const long long frames = args.get_int("frames");
  if (frames < 1 || frames > 10'000'000)
    throw UsageError("render: --frames expects a whole number in [1, 10000000], got " +
                     args.get("frames"));
  const long long seed = args.get_int("seed");
  if (seed < 0)
    throw UsageError("render: --seed expects a whole number >= 0, got " + args.get("seed"));
  const double start_s = args.get_double("start");
  if (std::abs(start_s) > 1e9) throw UsageError("render: --start is out of range");
  const long long origin_ns = args.get_int("time-origin");
  const bool tiff = args.get_choice("format", {"png", "tiff"}) == 1;

  RenderOptions ro = config.simulation.render_options();
  if (args.has("noise-free")) {
    ro.read_noise_dn = 0;
    ro.gain_dn_per_e = 0;
    ro.hot_pixel_fraction = 0;
  }
  auto count_arg = [&](const char* name) {
    const long long n = args.get_int(name);
    if (n < 0 || n > std::numeric_limits<int>::max())
      throw UsageError(std::string("render: --") + name + " expects a whole number >= 0");
    return static_cast<int>(n);
  };
  if (args.has("plumes")) ro.plumes.count = count_arg("plumes");
  if (args.has("glints")) ro.glints.count = count_arg("glints");
  if (args.has("reflections")) ro.reflections.fraction = args.get_double("reflections");
  if (args.has("drop-spots")) ro.drop_probability = args.get_double("drop-spots");
  if (args.has("hot-pixels")) ro.hot_pixel_fraction = args.get_double("hot-pixels");
  if (args.has("occlude")) ro.occlusions.push_back(parse_occlusion(args.get("occlude"), rig));
  if (const std::string e = ro.check(rig); !e.empty())
    throw UsageError("render: " + e + " (from the switches or the config's simulation section)");

  // One grid for all cameras (docs/rig.md: the simulated cameras free-run on a common grid).
  const double rate = rig.cameras.front().rate_hz;
  for (const Camera& c : rig.cameras)
    if (c.rate_hz != rate)
      throw UsageError("render: the cameras must share one rate for a common frame grid; '" +
                       rig.cameras.front().id + "' runs at " + num(rate) + " Hz, '" + c.id +
                       "' at " + num(c.rate_hz) + " Hz");
  const int64_t period = frame_period_ns(rate);
  const int64_t first = origin_ns + static_cast<int64_t>(std::llround(start_s * 1e9));

  const std::string out = args.get("out");
  check_out_dir(out, args.has("overwrite"));
  Renderer renderer(rig, ro, static_cast<uint64_t>(seed));
  ImageFolderWriter folder(out);
  const int spots_table = folder.add_table(
      "spots.csv",
      "seq,camera,timestamp_ns,disk,beam,end,wall,state,u_px,v_px,centroid_u_px,centroid_v_px,"
      "flux_dn,peak_dn,sigma_major_px,sigma_minor_px,major_angle_deg,blur_px,visible_fraction,"
      "wall_x_mm,wall_y_mm,has_reflection");
  const int distractor_table = folder.add_table(
      "distractors.csv",
      "seq,camera,timestamp_ns,kind,u_px,v_px,peak_dn,size_px,source_disk,source_beam,"
      "source_end");

  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(rig,
                           trajectory.ground_from_body(static_cast<double>(t - origin_ns) * 1e-9));
  };
  std::vector<Image> images;
  std::vector<std::string> dirs;
  for (const Camera& c : rig.cameras) {
    images.emplace_back(c.model.width, c.model.height, c.pixel_format);
    dirs.push_back(path_safe(c.id));
  }
  for (size_t i = 0; i < dirs.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (dirs[i] == dirs[j]) dirs[i].append("_").append(std::to_string(i));
  const std::string ext = tiff ? ".tif" : ".png";
  std::vector<FrameTruth> truths(rig.cameras.size());
  const bool annotating = args.has("annotate");
  std::optional<FrameTracker> tracker;
  std::vector<ImageView> views;
  for (Image& im : images) views.push_back(im.view());
  std::vector<AnnotateTotals> totals(rig.cameras.size());
  int tracked = 0, reacquired = 0, lost = 0;
  if (annotating) tracker.emplace(rig, config.detector, config.solver, config.association);
  using Clock = std::chrono::steady_clock;
  Clock::duration render_time{}, write_time{};
  char name[32];
  for (long long k = 0; k < frames; ++k) {
    const int64_t trigger = first + k * period;
    // The pose at the first camera's mid-exposure (the cameras share it when their exposures
    // agree, as in the default rig).
    const int64_t mid =
        trigger + static_cast<int64_t>(std::llround(rig.cameras.front().exposure_us * 1e3)) / 2;
    folder.add_truth(k, mid, ground_from_body(rig, pose(mid)));
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      FrameTruth& truth = truths[c];
      const Clock::time_point t0 = Clock::now();
      const RenderStatus st =
          renderer.render(static_cast<int>(c), trigger, pose, images[c].view(), &truth);
      const Clock::time_point t1 = Clock::now();
      render_time += t1 - t0;
      if (st != RenderStatus::kOk)
        throw std::runtime_error(std::string("render failed: ") + to_string(st));
      std::snprintf(name, sizeof name, "%06lld", k);
      const std::string& cam = rig.cameras[c].id;
      folder.add_frame(k, cam, trigger, dirs[c] + "/" + name + ext, images[c].view());
      const std::string key = std::to_string(k) + "," + cam + "," + std::to_string(trigger) + ",";
      for (const SpotTruth& s : truth.spots) {
        std::ostringstream row;
        row << key << rig.target.disks[static_cast<size_t>(s.label.disk)].id << "," << s.label.beam
            << "," << s.label.end << "," << rig.walls[static_cast<size_t>(s.wall)].id << ","
            << to_string(s.state) << "," << num(s.pixel.x()) << "," << num(s.pixel.y()) << ","
            << (s.flux_dn > 0 ? num(s.centroid.x()) : "") << ","
            << (s.flux_dn > 0 ? num(s.centroid.y()) : "") << "," << num(s.flux_dn) << ","
            << num(s.peak_dn) << "," << num(s.sigma_major_px) << "," << num(s.sigma_minor_px) << ","
            << num(rad_to_deg(s.major_angle_rad)) << "," << num(s.blur_px) << ","
            << num(s.visible_fraction) << "," << num(s.point_in_wall.x()) << ","
            << num(s.point_in_wall.y()) << "," << (s.has_reflection ? 1 : 0);
        folder.row(spots_table, row.str());
      }
      for (const DistractorTruth& d : truth.distractors) {
        std::ostringstream row;
        row << key << to_string(d.kind) << "," << num(d.pixel.x()) << "," << num(d.pixel.y()) << ","
            << num(d.peak_dn) << "," << num(d.size_px) << ",";
        if (d.kind == DistractorKind::kReflection)
          row << rig.target.disks[static_cast<size_t>(d.source.disk)].id << "," << d.source.beam
              << "," << d.source.end;
        else
          row << ",,";
        folder.row(distractor_table, row.str());
      }
      write_time += Clock::now() - t1;
    }
    if (annotating) {
      // The frames of all cameras of this instant, as the live pipeline sees them.
      const TrackResult& r = tracker->process(views, mid);
      switch (r.association.status) {
        case AssociationStatus::kTracked:
          ++tracked;
          break;
        case AssociationStatus::kReacquired:
          ++reacquired;
          break;
        case AssociationStatus::kLost:
          ++lost;
          break;
      }
      std::snprintf(name, sizeof name, "%06lld", k);
      for (size_t c = 0; c < rig.cameras.size(); ++c)
        annotate(out, dirs[c], name, rig, static_cast<int>(c), trigger, truths[c],
                 r.detections.at(c), r.association, views[c], totals[c]);
    }
  }
  folder.close();

  const long long images_written = frames * static_cast<long long>(rig.cameras.size());
  std::cout << "planepose render: " << frames << " frames x " << rig.cameras.size() << " cameras ("
            << trajectory.name() << ", seed " << seed << ") -> " << out
            << "/ (frames.csv, truth.csv, spots.csv, distractors.csv)\n";
  if (annotating) {
    std::cout << "association (detector + FrameTracker): " << tracked << " frames tracked, "
              << reacquired << " re-acquired, " << lost << " lost of " << frames << "\n";
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const AnnotateTotals& t = totals[c];
      std::string reasons;
      for (const auto& [reason, n] : t.reasons)
        reasons.append(reasons.empty() ? "" : ", ").append(reason + " " + std::to_string(n));
      std::cout << "camera " << rig.cameras[c].id << ": " << t.detected << " spots detected, "
                << t.assigned << " assigned to beams";
      if (t.wrong > 0) std::cout << " (" << t.wrong << " to the wrong beam)";
      std::cout << ", " << t.missed << " truth spots missed, " << t.rejected << " blobs rejected"
                << (reasons.empty() ? "" : " (" + reasons + ")");
      if (frames > 1) std::cout << " over " << frames << " frames";
      std::cout << "; picture: " << t.last_picture << "\n";
    }
  }
  if (args.has("timing")) {
    const double r_ms = std::chrono::duration<double, std::milli>(render_time).count();
    const double w_ms = std::chrono::duration<double, std::milli>(write_time).count();
    std::printf(
        "timing: render %.3f ms per image = %.0f images/s on one core (%dx%d first camera); "
        "writing %.2f ms per image\n",
        r_ms / images_written, 1e3 * images_written / r_ms, rig.cameras.front().model.width,
        rig.cameras.front().model.height, w_ms / images_written);
  }
  return kExitOk;
}

}  // namespace planepose::app
