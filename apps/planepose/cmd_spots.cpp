// planepose spots: the spots of one camera image (docs/cli.md), a user's first check of a camera:
// the detector of the measurement pipeline run once, full frame, with every rejected blob and
// the reason it was rejected.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "planepose/config.hpp"
#include "planepose/image.hpp"
#include "planepose/imageio.hpp"
#include "planepose/report.hpp"

namespace planepose::app {

namespace {

namespace fs = std::filesystem;

std::string size_text(int w, int h) {
  return std::to_string(w) + " x " + std::to_string(h);
}

void print_json(const std::string& camera, const std::string& file, const Image& image,
                DetectStatus status, const DetectionResult& r) {
  Json j;
  j["camera"] = camera;
  j["image"] = file;
  j["width"] = image.width;
  j["height"] = image.height;
  j["pixel_format"] = to_string(image.format);
  j["status"] = to_string(status);
  Json& spots = j["spots"] = Json::array();
  for (const Spot& s : r.spots)
    spots.push_back({{"u", s.pixel.x()},
                     {"v", s.pixel.y()},
                     {"sigma_u", s.sigma_u_px},
                     {"sigma_v", s.sigma_v_px},
                     {"flux", s.flux_dn},
                     {"peak", s.peak_dn},
                     {"saturated", s.saturated},
                     {"background", s.background_dn},
                     {"snr", s.snr},
                     {"area", s.area_px}});
  Json& rejected = j["rejected"] = Json::array();
  for (const RejectedBlob& b : r.rejected)
    rejected.push_back({{"u", b.pixel.x()},
                        {"v", b.pixel.y()},
                        {"area", b.area_px},
                        {"peak", b.peak_dn},
                        {"flux", b.flux_dn},
                        {"reason", to_string(b.reason)}});
  j["background"] = r.background_dn;
  j["noise"] = r.noise_dn;
  std::cout << json_text(j) << "\n";
}

void print_table(const std::string& camera, const std::string& file, const Image& image,
                 DetectStatus status, const DetectionResult& r) {
  std::printf("planepose spots: %s, camera %s, %s %s\n", file.c_str(), camera.c_str(),
              size_text(image.width, image.height).c_str(), to_string(image.format));
  std::printf("%4s %10s %10s %8s %8s %10s %8s %8s %7s %5s %4s\n", "#", "u_px", "v_px", "sigma_u",
              "sigma_v", "flux_dn", "peak_dn", "bg_dn", "snr", "area", "sat");
  for (size_t i = 0; i < r.spots.size(); ++i) {
    const Spot& s = r.spots[i];
    std::printf("%4zu %10.3f %10.3f %8.4f %8.4f %10.1f %8.1f %8.2f %7.1f %5d %4s\n", i, s.pixel.x(),
                s.pixel.y(), s.sigma_u_px, s.sigma_v_px, s.flux_dn, s.peak_dn, s.background_dn,
                s.snr, s.area_px, s.saturated ? "yes" : "no");
  }
  if (!r.rejected.empty()) {
    std::printf("\nrejected blobs:\n%4s %10s %10s %5s %8s %10s %8s %8s  %s\n", "#", "u_px", "v_px",
                "area", "peak_dn", "flux_dn", "s_major", "s_minor", "reason");
    for (size_t i = 0; i < r.rejected.size(); ++i) {
      const RejectedBlob& b = r.rejected[i];
      std::printf("%4zu %10.3f %10.3f %5d %8.1f %10.1f %8.3f %8.3f  %s\n", i, b.pixel.x(),
                  b.pixel.y(), b.area_px, b.peak_dn, b.flux_dn, b.sigma_major_px, b.sigma_minor_px,
                  to_string(b.reason));
    }
  }
  std::printf("\n%zu spots, %zu rejected blobs; frame background %.2f DN, noise %.2f DN",
              r.spots.size(), r.rejected.size(), r.background_dn, r.noise_dn);
  if (status != DetectStatus::kOk) std::printf("; status %s", to_string(status));
  std::printf("\n");
}

}  // namespace

int cmd_spots(int argc, char** argv) {
  ArgParser args(
      "spots", "planepose spots --config FILE --camera ID --image FILE [--json] [--annotate PNG]",
      "Detects and centroids the spots of one camera image (PNG or TIFF, 8 or 16 bit) with the\n"
      "config's detector section, full frame: a user's first check of a camera. Prints every\n"
      "spot (centroid u, v in px with the origin at the centre of the top-left pixel, its\n"
      "1-sigma uncertainty from the noise model, background-subtracted flux and peak, local\n"
      "background, SNR, saturation), every rejected blob with the reason, and the frame's\n"
      "background and noise. The image must have the camera's resolution.");
  add_config_option(args, Need::kRequired);
  args.required("camera", "ID", "id of the camera (cameras[].id) that took the image");
  args.required("image", "FILE", "the image (PNG or TIFF, 8 or 16 bit grayscale)");
  args.flag("json", "print one JSON object on stdout instead of the table (docs/cli.md)");
  args.option("annotate", "PNG",
              "also write a picture for a person: spots circled green, rejected blobs red with "
              "their reason");
  if (!args.parse(argc, argv, 1)) return kExitOk;

  const Config config = load_config(args.get("config"));
  const std::string id = args.get("camera");
  const Camera* camera = nullptr;
  std::string ids;
  for (const Camera& c : config.rig.cameras) {
    ids.append(ids.empty() ? "" : ", ").append(c.id);
    if (c.id == id) camera = &c;
  }
  if (camera == nullptr)
    throw UsageError("spots: --camera: " + args.get("config") + " has no camera '" + id +
                     "'; cameras: " + ids);

  const std::string file = args.get("image");
  Image image;
  try {
    image = read_image(file);
  } catch (const ImageIoError& e) {
    throw UsageError(std::string("spots: --image: ") + e.what());
  }
  const int w = camera->model.width, h = camera->model.height;
  if (image.width != w || image.height != h)
    throw UsageError("spots: --image: " + file + " is " + size_text(image.width, image.height) +
                     " px, but camera '" + id + "' delivers " + size_text(w, h) +
                     " px (cameras[].resolution); is it that camera's image?");
  // A 16-bit file of an 8-bit camera (or the reverse) is still that camera's scene: the
  // detector's levels scale with the format (image.hpp), so say so but go on.
  if (image.format != camera->pixel_format)
    std::cerr << "spots: note: " << file << " is " << to_string(image.format) << ", camera '" << id
              << "' is configured " << to_string(camera->pixel_format)
              << "; the detector's levels are scaled to the file's format\n";

  std::string annotate;
  if (args.has("annotate")) {
    annotate = args.get("annotate");
    const fs::path parent = fs::path(annotate).parent_path();
    std::error_code ec;
    if (!parent.empty() && !fs::is_directory(parent, ec))
      throw UsageError("spots: --annotate: the folder " + parent.string() + " does not exist");
    if (fs::path(annotate).extension() != ".png")
      throw UsageError("spots: --annotate expects a .png file name, got '" + annotate + "'");
  }

  SpotDetector detector(config.detector);
  DetectionResult result;
  const DetectStatus status = detector.detect(image.view(), &result);
  if (status == DetectStatus::kBadImage)
    throw std::runtime_error("the detector refused the image (" + std::string(to_string(status)) +
                             ")");
  if (status == DetectStatus::kOverflow)
    std::cerr << "spots: warning: more than detector.max_spots = " << config.detector.max_spots
              << " candidates: the frame looks like glare; the results are partial\n";

  if (args.has("json"))
    print_json(id, file, image, status, result);
  else
    print_table(id, file, image, status, result);

  if (!annotate.empty()) {
    std::vector<ImageMark> marks;
    const double r_spot = 3.0 * config.detector.spot_sigma_px;
    for (size_t i = 0; i < result.spots.size(); ++i) {
      const Spot& s = result.spots[i];
      marks.push_back({s.pixel, std::max(r_spot, 3.0 * s.sigma_major_px), std::to_string(i),
                       ImageMark::Kind::kSpot});
    }
    for (const RejectedBlob& b : result.rejected) {
      // Too-small blobs (noise, hot pixels, plume texture) are many: a plain small circle.
      const bool small = b.reason == BlobReason::kTooSmall;
      marks.push_back({b.pixel, small ? 3.0 : std::max(r_spot, 3.0 * b.sigma_major_px),
                       small ? "" : to_string(b.reason), ImageMark::Kind::kRejected});
    }
    write_annotated_png(annotate, image.view(), marks,
                        id + "  " + fs::path(file).filename().string() + ": " +
                            std::to_string(result.spots.size()) + " spots (green, # as listed), " +
                            std::to_string(result.rejected.size()) +
                            " rejected (red, reason; small circles too-small)");
    if (!args.has("json")) std::printf("annotated picture: %s\n", annotate.c_str());
  }
  return kExitOk;
}

}  // namespace planepose::app
