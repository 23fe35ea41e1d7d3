// `planepose spots` as a user runs it on frames that `planepose render` wrote: its JSON
// (docs/cli.md) against the render's truth, 8- and 16-bit PNG and TIFF, and exit code 2 with a
// clear message for each wrong input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "planepose/imageio.hpp"
#include "support/json.hpp"
#include "support/run_binary.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kSource = PLANEPOSE_SOURCE_DIR;
const std::string kBinary = PLANEPOSE_BINARY;
const std::string kRig = kSource + "/config/paper-rig.yaml";

using testing::Json;

// --- running the binary ---

using testing::Outcome;
using testing::slurp;

Outcome run(const std::string& args) {
  return testing::run_planepose(args);
}

// Truth of the rendered spots of one camera: spots.csv columns u_px, v_px (mid-exposure) and
// the centroid of the rendered footprint.
struct TruthSpot {
  std::string camera, state;
  double u = 0, v = 0;
};

std::vector<TruthSpot> truth_spots(const fs::path& folder) {
  std::istringstream in(slurp(folder / "spots.csv"));
  std::string line;
  std::getline(in, line);  // header
  std::vector<TruthSpot> out;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) f.push_back(cell);
    // seq,camera,timestamp_ns,disk,beam,end,wall,state,u_px,v_px,centroid_u_px,centroid_v_px
    if (f.size() < 12) continue;
    TruthSpot t{f[1], f[7], 0, 0};
    if (t.state == "visible") {
      t.u = std::stod(f[10]);
      t.v = std::stod(f[11]);
    }
    out.push_back(t);
  }
  return out;
}

class SpotsCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(testing::scratch_dir() / "spots_cli");
    fs::remove_all(*root_);
    fs::create_directories(*root_);
    // The default rig at the zero pose: 16 spots, 8 per camera.
    ASSERT_EQ(run("render --config " + kRig + " --out " + (*root_ / "plain").string() +
                  " --trajectory static --frames 1")
                  .code,
              0);
    // The same rig on Mono16 cameras, written as 16-bit TIFF.
    std::string rig16 = slurp(kRig);
    for (size_t at = rig16.find("pixel_format: Mono8"); at != std::string::npos;
         at = rig16.find("pixel_format: Mono8", at))
      rig16.replace(at, 19, "pixel_format: Mono16");
    std::ofstream(*root_ / "rig16.yaml") << rig16;
    ASSERT_EQ(run("render --config " + (*root_ / "rig16.yaml").string() + " --out " +
                  (*root_ / "tiff16").string() + " --trajectory static --frames 1 --format tiff")
                  .code,
              0);
    // With the distractors of a ground test.
    ASSERT_EQ(run("render --config " + kRig + " --out " + (*root_ / "distractors").string() +
                  " --trajectory static --frames 1 --plumes 2 --glints 40 --reflections 0.5")
                  .code,
              0);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static fs::path root() { return *root_; }
  static fs::path frame(const std::string& set, const std::string& camera,
                        const std::string& ext = ".png") {
    return *root_ / set / camera / ("000000" + ext);
  }
  static Json spots_json(const std::string& config, const std::string& camera,
                         const fs::path& image) {
    const Outcome r = run("spots --config " + config + " --camera " + camera + " --image " +
                          image.string() + " --json");
    EXPECT_EQ(r.code, 0) << r.err;
    // One JSON object on stdout and nothing else.
    EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << r.out;
    try {
      return testing::parse_json(r.out);
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what() << "\n" << r.out;
      return {};
    }
  }

 private:
  static fs::path* root_;
};

fs::path* SpotsCli::root_ = nullptr;

// How many truth spots of `camera` have a detected spot within `tol` px.
int matched(const Json& doc, const std::vector<TruthSpot>& truth, const std::string& camera,
            double tol, int* visible) {
  int found = 0;
  *visible = 0;
  for (const TruthSpot& t : truth) {
    if (t.camera != camera || t.state != "visible") continue;
    ++*visible;
    for (const Json& s : doc.at("spots"))
      if (std::hypot(s.at("u").get<double>() - t.u, s.at("v").get<double>() - t.v) < tol) {
        ++found;
        break;
      }
  }
  return found;
}

TEST_F(SpotsCli, JsonHasTheDocumentedShapeAndEveryTruthSpot) {
  const std::vector<TruthSpot> truth = truth_spots(root() / "plain");
  int total = 0;
  for (const std::string camera : {"cam1", "cam2"}) {
    const Json doc = spots_json(kRig, camera, frame("plain", camera));
    ASSERT_TRUE(doc.is_object());
    ASSERT_TRUE(doc.at("spots").is_array());
    ASSERT_TRUE(doc.at("rejected").is_array());
    EXPECT_TRUE(doc.at("background").is_number());
    EXPECT_TRUE(doc.at("noise").is_number());
    EXPECT_NEAR(doc.at("background").get<double>(), 10.0, 1.5);  // simulation.background_dn
    EXPECT_NEAR(doc.at("noise").get<double>(), 3.0, 1.0);        // simulation.read_noise_dn
    for (const Json& s : doc.at("spots")) {
      for (const char* key :
           {"u", "v", "sigma_u", "sigma_v", "flux", "peak", "background", "snr", "area"})
        EXPECT_TRUE(s.at(key).is_number()) << key;
      EXPECT_TRUE(s.at("saturated").is_boolean());
      EXPECT_FALSE(s.at("saturated").get<bool>());
      EXPECT_GT(s.at("sigma_u").get<double>(), 0.0);
      EXPECT_LT(s.at("sigma_u").get<double>(), 0.1);  // SNR ~ 60: a few hundredths of a pixel
      EXPECT_GT(s.at("snr").get<double>(), 20.0);
    }
    for (const Json& b : doc.at("rejected")) {
      for (const char* key : {"u", "v", "area", "peak", "flux"})
        EXPECT_TRUE(b.at(key).is_number()) << key;
      EXPECT_TRUE(b.at("reason").is_string());
      EXPECT_FALSE(b.at("reason").get<std::string>().empty());
    }
    int visible = 0;
    EXPECT_EQ(matched(doc, truth, camera, 0.1, &visible), 8) << camera;
    EXPECT_EQ(visible, 8) << camera;
    EXPECT_EQ(doc.at("spots").size(), 8u) << camera;
    total += static_cast<int>(doc.at("spots").size());
  }
  EXPECT_EQ(total, 16);  // every beam end of the default rig at the zero pose
}

TEST_F(SpotsCli, TableListsSpotsRejectedAndSummary) {
  const Outcome r =
      run("spots --config " + kRig + " --camera cam1 --image " + frame("plain", "cam1").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("sigma_u"));
  EXPECT_THAT(r.out, HasSubstr("8 spots,"));
  EXPECT_THAT(r.out, HasSubstr("frame background"));
}

TEST_F(SpotsCli, SixteenBitTiffWorks) {
  const std::vector<TruthSpot> truth = truth_spots(root() / "tiff16");
  const fs::path tif = frame("tiff16", "cam2", ".tif");
  ASSERT_EQ(read_image(tif.string()).format, PixelFormat::kMono16);
  const Json doc = spots_json((root() / "rig16.yaml").string(), "cam2", tif);
  int visible = 0;
  EXPECT_EQ(matched(doc, truth, "cam2", 0.1, &visible), 8);
  EXPECT_EQ(doc.at("spots").size(), 8u);
  // Levels in the file's DN: the 8-bit background of 10 DN is 2560 on 16 bits.
  EXPECT_NEAR(doc.at("background").get<double>(), 2560.0, 400.0);
  // A 16-bit file checked against the 8-bit camera of the same rig: a note, same spots.
  const Outcome r = run("spots --config " + kRig + " --camera cam2 --image " + tif.string());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("Mono16"));
  EXPECT_THAT(r.out, HasSubstr("8 spots,"));
}

TEST_F(SpotsCli, DistractorsAreRejectedWithAReason) {
  const fs::path folder = root() / "distractors";
  const std::vector<TruthSpot> truth = truth_spots(folder);
  // Glint sites from distractors.csv: none of them may come back as a spot.
  std::vector<std::pair<double, double>> glints;
  {
    std::istringstream in(slurp(folder / "distractors.csv"));
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::vector<std::string> f;
      std::stringstream row(line);
      for (std::string cell; std::getline(row, cell, ',');) f.push_back(cell);
      if (f.size() > 5 && f[1] == "cam1" && f[3] == "glint")
        glints.emplace_back(std::stod(f[4]), std::stod(f[5]));
    }
  }
  ASSERT_FALSE(glints.empty());
  const Json doc = spots_json(kRig, "cam1", frame("distractors", "cam1"));
  for (const Json& s : doc.at("spots"))
    for (const auto& [u, v] : glints)
      EXPECT_GT(std::hypot(s.at("u").get<double>() - u, s.at("v").get<double>() - v), 1.0)
          << "a glint reported as a spot";
  int visible = 0;
  EXPECT_GE(matched(doc, truth, "cam1", 0.5, &visible), visible - 2);
  int shaped = 0;  // rejected for their shape, not just for being a noise pixel
  for (const Json& b : doc.at("rejected"))
    shaped += b.at("reason").get<std::string>() != "too-small";
  EXPECT_GT(shaped, 0);
}

TEST_F(SpotsCli, AnnotateWritesAPicture) {
  const fs::path png = root() / "annotated.png";
  const Outcome r =
      run("spots --config " + kRig + " --camera cam1 --image " +
          frame("distractors", "cam1").string() + " --json --annotate " + png.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NO_THROW(testing::parse_json(r.out));
  ASSERT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 10000u);
  const Outcome bad =
      run("spots --config " + kRig + " --camera cam1 --image " + frame("plain", "cam1").string() +
          " --annotate " + (root() / "no-such-folder" / "a.png").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_THAT(bad.err, HasSubstr("no-such-folder"));
}

TEST_F(SpotsCli, UnknownCameraIsExit2ListingTheCameras) {
  const Outcome r =
      run("spots --config " + kRig + " --camera cam3 --image " + frame("plain", "cam1").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("'cam3'"));
  EXPECT_THAT(r.err, HasSubstr("cam1, cam2"));
  EXPECT_TRUE(r.out.empty());
}

TEST_F(SpotsCli, MissingOrUnreadableImageIsExit2NamingTheFile) {
  const std::string missing = (root() / "nope.png").string();
  Outcome r = run("spots --config " + kRig + " --camera cam1 --image " + missing + " --json");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr(missing));
  EXPECT_TRUE(r.out.empty());
  const fs::path text = root() / "text.png";
  std::ofstream(text) << "not an image\n";
  r = run("spots --config " + kRig + " --camera cam1 --image " + text.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr(text.string()));
}

TEST_F(SpotsCli, WrongSizeIsExit2WithBothSizes) {
  Image small(640, 512, PixelFormat::kMono8);
  const fs::path png = root() / "small.png";
  write_image(png.string(), small.view());
  const Outcome r = run("spots --config " + kRig + " --camera cam1 --image " + png.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("640 x 512"));
  EXPECT_THAT(r.err, HasSubstr("1280 x 1024"));
}

TEST_F(SpotsCli, BadConfigAndUsageAreExit2) {
  const fs::path bad = root() / "bad.yaml";
  std::ofstream(bad) << slurp(kRig) << "detector:\n  tile_px: 2\n";
  Outcome r = run("spots --config " + bad.string() + " --camera cam1 --image " +
                  frame("plain", "cam1").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr(bad.string() + ":"));
  // The shipped file has a detector section already: the appended one is a duplicate key.
  EXPECT_THAT(r.err, HasSubstr("detector"));
  const fs::path worse = root() / "worse.yaml";
  std::string text = slurp(kRig);
  text.replace(text.find("threshold_sigma: 5"), 18, "threshold_sigma: -5");
  std::ofstream(worse) << text;
  r = run("spots --config " + worse.string() + " --camera cam1 --image " +
          frame("plain", "cam1").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("detector.threshold_sigma"));
  EXPECT_EQ(run("spots --config " + kRig + " --image " + frame("plain", "cam1").string()).code,
            2);                                                         // no --camera
  EXPECT_EQ(run("spots --config " + kRig + " --camera cam1").code, 2);  // no --image
  EXPECT_EQ(run("spots --camera cam1 --image x.png").code, 2);          // no --config
}

}  // namespace
}  // namespace planepose
