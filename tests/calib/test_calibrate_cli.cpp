// planepose calibrate as a user runs it: files in, exit codes, messages, the report, and the rig
// YAML written only when the checks pass (or --force), with nothing but its section changed.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "calib_fixture.hpp"
#include "support/run_binary.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kRig = std::string(PLANEPOSE_SOURCE_DIR) + "/config/paper-rig.yaml";

fs::path work_dir() {
  const fs::path d = testing::scratch_dir() / "calibrate";
  fs::create_directories(d);
  return d;
}

std::string text_of(const fs::path& p) {
  return testing::slurp(p);
}

void put(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

using CliRun = testing::Outcome;

CliRun calibrate(const std::string& args) {
  return testing::run_planepose("calibrate " + args);
}

// Wall scan of the default rig by an instrument at world (2500, 1200, 3000), yawed 30 deg.
std::string wall_scan_csv(double noise_mm, double scale = 1.0) {
  const double a = deg_to_rad(30.0);
  Rigid3 world_from_inst;
  world_from_inst.rotation.col(0) = Vec3(std::cos(a), 0, std::sin(a));
  world_from_inst.rotation.col(1) = Vec3(std::sin(a), 0, -std::cos(a));
  world_from_inst.rotation.col(2) = Vec3(0, 1, 0);
  world_from_inst.translation = Vec3(2500, 1200, 3000);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(0, 6000), uy(0, 4000);
  std::normal_distribution<double> n(0, noise_mm);
  std::string csv = "wall,x_mm,y_mm,z_mm\n";
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 200; ++i) {
      const Vec3 p = world_from_inst.inverse() * Vec3(ux(rng), uy(rng), 8000.0 * k) +
                     Vec3(n(rng), n(rng), n(rng));
      char row[128];
      std::snprintf(row, sizeof row, "wall%d,%.4f,%.4f,%.4f\n", k + 1, scale * p.x(), scale * p.y(),
                    scale * p.z());
      csv += row;
    }
  return csv;
}

// The instrument-frame position of the world origin for that scan.
const char* kOrigin = "--origin=-2165.06351,-3799.03811,-1200";

std::vector<std::string> lines(const std::string& t) {
  std::vector<std::string> out;
  std::stringstream in(t);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(CalibrateCli, HelpDocumentsInputsFramesAndLayouts) {
  const CliRun all = calibrate("--help");
  EXPECT_EQ(all.code, 0);
  EXPECT_THAT(all.out, HasSubstr("walls"));
  const CliRun w = calibrate("walls --help");
  EXPECT_EQ(w.code, 0);
  EXPECT_THAT(w.out, HasSubstr("wall,x_mm,y_mm,z_mm"));
  EXPECT_THAT(w.out, HasSubstr("instrument frame"));
  const CliRun c = calibrate("camera --help");
  EXPECT_THAT(c.out, HasSubstr("id,x_mm,y_mm[,z_mm]"));
  EXPECT_THAT(c.out, HasSubstr("x right, y down, z forward"));
  const CliRun z = calibrate("zero --help");
  EXPECT_THAT(z.out, HasSubstr("seq,timestamp_ns,x_mm"));
  EXPECT_EQ(calibrate("frobnicate").code, 2);
  EXPECT_EQ(calibrate("walls").code, 2);  // --points missing
}

TEST(CalibrateCli, WallsUpdateChangesOnlyTheirSection) {
  const fs::path d = work_dir();
  put(d / "scan.csv", wall_scan_csv(0.5));
  fs::copy_file(kRig, d / "rig.yaml", fs::copy_options::overwrite_existing);
  const CliRun r =
      calibrate("walls --points " + (d / "scan.csv").string() + " " + kOrigin + " --config " +
                kRig + " --out " + (d / "walls.yaml").string() + " --update " +
                (d / "rig.yaml").string() + " --report " + (d / "walls.md").string());
  ASSERT_EQ(r.code, 0) << r.err;
  const Config updated = load_config((d / "rig.yaml").string());
  const Rigid3& w2 = updated.rig.walls[1].world_from_wall;
  EXPECT_LT((w2.translation - Vec3(0, 0, 8000)).norm(), 1.0);
  EXPECT_LT(rad_to_deg(log_so3(w2.rotation).norm()), 0.01);
  EXPECT_LT(rad_to_deg(log_so3(updated.rig.walls[0].world_from_wall.rotation).norm()), 1e-6);
  // Every line outside the walls' world_from_wall blocks is the original's.
  const auto before = lines(text_of(kRig)), after = lines(text_of(d / "rig.yaml"));
  auto outside = [](const std::vector<std::string>& l) {
    std::vector<std::string> keep;
    bool in_block = false;
    for (const std::string& s : l) {
      if (s.rfind("    world_from_wall:", 0) == 0)
        in_block = true;
      else if (in_block && s.rfind("      ", 0) != 0)
        in_block = false;
      if (!in_block) keep.push_back(s);
    }
    return keep;
  };
  EXPECT_EQ(outside(before), outside(after));
  EXPECT_THAT(text_of(d / "walls.yaml"), HasSubstr("walls:\n  - id: wall1\n    world_from_wall:"));
  const std::string report = text_of(d / "walls.md");
  EXPECT_THAT(report, HasSubstr("| wall1 | 200 | 0 |"));
  EXPECT_THAT(report, HasSubstr("from parallel"));
  EXPECT_THAT(report, HasSubstr("All checks passed."));
}

TEST(CalibrateCli, WallsBadInputAndFailedChecks) {
  const fs::path d = work_dir();
  // Metres instead of millimetres.
  put(d / "m.csv", wall_scan_csv(0.5, 1e-3));
  CliRun r = calibrate("walls --points " + (d / "m.csv").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("look like metres"));
  EXPECT_THAT(r.err, HasSubstr("multiply every coordinate by 1000"));
  // A wall-2 point labelled wall1.
  std::string csv = wall_scan_csv(0.5);
  const size_t row = csv.find("wall2,");
  csv.replace(row, 5, "wall1");
  put(d / "w.csv", csv);
  r = calibrate("walls --points " + (d / "w.csv").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("w.csv:202: point labelled wall 'wall1'"));
  EXPECT_THAT(r.err, HasSubstr("belongs to wall 'wall2'"));
  // A rough wall (5 mm) fails the flatness check: nothing written without --force.
  put(d / "rough.csv", wall_scan_csv(5.0));
  fs::copy_file(kRig, d / "rig.yaml", fs::copy_options::overwrite_existing);
  const std::string args = "walls --points " + (d / "rough.csv").string() + " " + kOrigin +
                           " --update " + (d / "rig.yaml").string() + " --out " +
                           (d / "o.yaml").string();
  fs::remove(d / "o.yaml");
  r = calibrate(args);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("flatness RMS"));
  EXPECT_THAT(r.err, HasSubstr("nothing written"));
  EXPECT_EQ(text_of(d / "rig.yaml"), text_of(kRig));
  EXPECT_FALSE(fs::exists(d / "o.yaml"));
  r = calibrate(args + " --force");
  EXPECT_EQ(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("WARNING: --force"));
  EXPECT_NE(text_of(d / "rig.yaml"), text_of(kRig));
  EXPECT_TRUE(fs::exists(d / "o.yaml"));
}

std::string marks_csv(const std::vector<SurveyedPoint>& s, double scale = 1.0) {
  std::string csv = "id,x_mm,y_mm,z_mm\n";
  for (const SurveyedPoint& p : s) {
    char row[128];
    std::snprintf(row, sizeof row, "%s,%.4f,%.4f,%.4f\n", p.id.c_str(), scale * p.position_mm.x(),
                  scale * p.position_mm.y(), scale * p.position_mm.z());
    csv += row;
  }
  return csv;
}

TEST(CalibrateCli, CameraFromAnImage) {
  const fs::path d = work_dir();
  const Config cfg = testing::paper_rig();
  const auto marks = testing::mark_grid(cfg.rig.walls[0], 0, 7, 5, 1);
  const auto surveyed = testing::survey(marks, 0.3, 2);
  put(d / "marks.csv", marks_csv(surveyed));
  Image img = testing::render_marks(cfg.rig, 0, marks, 3, cfg.simulation.render_options());
  write_image((d / "cam1.png").string(), img.view());
  fs::copy_file(kRig, d / "rig.yaml", fs::copy_options::overwrite_existing);
  const std::string base = "camera --config " + kRig + " --camera cam1 --marks ";
  CliRun r = calibrate(base + (d / "marks.csv").string() + " --images " +
                       (d / "cam1.png").string() + " --update " + (d / "rig.yaml").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("| 0 | M1 |"));
  EXPECT_THAT(r.out, HasSubstr("reprojection RMS"));
  const Config updated = load_config((d / "rig.yaml").string());
  const Rigid3& est = updated.rig.cameras[0].model.camera_from_wall;
  const Rigid3& truth = cfg.rig.cameras[0].model.camera_from_wall;
  EXPECT_LT((est.translation - truth.translation).norm(), 0.5);
  EXPECT_LT(testing::rotation_error_deg(est.rotation, truth.rotation), 0.01);
  // cam2 and everything else untouched.
  EXPECT_EQ(updated.rig.cameras[1].model.camera_from_wall.translation,
            cfg.rig.cameras[1].model.camera_from_wall.translation);

  // Bad input: exit 2 and what to fix.
  put(d / "metres.csv", marks_csv(surveyed, 1e-3));
  r = calibrate(base + (d / "metres.csv").string() + " --images " + (d / "cam1.png").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("look like metres"));
  Image blank = testing::render_marks(cfg.rig, 0, {}, 3, cfg.simulation.render_options());
  write_image((d / "blank.png").string(), blank.view());
  r = calibrate(base + (d / "marks.csv").string() + " --images " + (d / "blank.png").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("blank.png: no calibration marks found"));
  std::vector<SurveyedPoint> shuffled = surveyed;  // right ids, positions of another layout
  for (size_t i = 0; i < shuffled.size(); ++i)
    shuffled[i].position_mm =
        surveyed[(i * 7 + 3) % surveyed.size()].position_mm + Vec3(170, 230, 0);
  put(d / "other.csv", marks_csv(shuffled));
  r = calibrate(base + (d / "other.csv").string() + " --images " + (d / "cam1.png").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("does not match the image"));
  put(d / "bad.csv", "id,x,y\n");
  r = calibrate(base + (d / "bad.csv").string() + " --images " + (d / "cam1.png").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.csv:1: expected the header id,x_mm,y_mm[,z_mm]"));
  EXPECT_EQ(calibrate(base + (d / "marks.csv").string() + " --images /nonexistent.png").code, 2);
}

TEST(CalibrateCli, ZeroFromPosesAndPrisms) {
  const fs::path d = work_dir();
  std::string csv = pose_csv_header() + "\n";
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0, 0.05);
  for (int i = 0; i < 100; ++i) {
    PoseRecord p;
    p.seq = i;
    p.timestamp_ns = 10'000'000LL * i;
    p.ground_from_body.translation = Vec3(1.0 + n(rng), -2.0 + n(rng), 0.5 + n(rng));
    p.status = PoseStatus::kOk;
    csv += format_pose_csv_row(p) + "\n";
  }
  put(d / "poses.csv", csv);
  fs::copy_file(kRig, d / "rig.yaml", fs::copy_options::overwrite_existing);
  CliRun r = calibrate("zero --config " + kRig + " --poses " + (d / "poses.csv").string() +
                       " --update " + (d / "rig.yaml").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("100 poses"));
  const Vec3 t = load_config((d / "rig.yaml").string()).rig.world_from_ground.translation;
  EXPECT_LT((t - Vec3(3001.0, 1998.0, 4000.5)).norm(), 0.05);

  put(d / "body.csv",
      "id,x_mm,y_mm,z_mm\nP1,800,100,300\nP2,-700,150,250\nP3,0,400,-350\n"
      "P4,600,-200,-300\n");
  put(d / "meas.csv",
      "id,x_mm,y_mm,z_mm\nP1,3800,2100,4300\nP2,2300,2150,4250\n"
      "P3,3000,2400,3650\nP4,3600,1800,3700\n");
  r = calibrate("zero --prisms-body " + (d / "body.csv").string() + " --prisms " +
                (d / "meas.csv").string() + " --out " + (d / "zero.yaml").string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(text_of(d / "zero.yaml"), HasSubstr("frames:\n  world_from_ground:"));
  EXPECT_THAT(text_of(d / "zero.yaml"), HasSubstr("translation_mm: [3000, 2000, 4000]"));
  EXPECT_EQ(calibrate("zero --prisms " + (d / "meas.csv").string()).code, 2);
}

// Rendered frames of a target whose beams are tilted from the nominal by ~20 arcsec and
// whose centres are off by a millimetre, at 20 known attitudes and stage positions.
TEST(CalibrateCli, TargetFromRenderedFrames) {
  const fs::path d = work_dir();
  const Config cfg = testing::paper_rig();
  Rig truth = cfg.rig;
  testing::add_manufacturing_errors(&truth.target, 31);
  RenderOptions ro = cfg.simulation.render_options();
  ro.noise_bank_log2 = 21;
  Renderer renderer(truth, ro, 5);
  fs::remove_all(d / "frames");
  ImageFolderWriter writer((d / "frames").string(), false);
  std::string att = "seq,alpha_deg,beta_deg,gamma_deg,x_mm,y_mm,z_mm\n";
  for (int i = 0; i < 20; ++i) {
    const double ph = 2 * kPi * i / 20;
    const Vec3 e(10 * std::sin(ph), 20 * std::cos(ph), 10 * std::cos(2 * ph));
    const Vec3 p(300 * std::sin(3 * ph), 200 * std::cos(3 * ph), 1500 * std::sin(2 * ph));
    Rigid3 g;
    g.rotation = rotation_from_euler({deg_to_rad(e.x()), deg_to_rad(e.y()), deg_to_rad(e.z())});
    g.translation = p;
    char row[160];
    std::snprintf(row, sizeof row, "%d,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n", i, e.x(), e.y(),
                  e.z(), p.x(), p.y(), p.z());
    att += row;
    const Rigid3 wb = world_from_body(truth, g);
    for (size_t c = 0; c < truth.cameras.size(); ++c) {
      const CameraModel& m = truth.cameras[c].model;
      Image img(m.width, m.height, truth.cameras[c].pixel_format);
      renderer.render(
          static_cast<int>(c), 1'000'000'000LL * i, [&](int64_t) { return wb; }, img.view());
      const std::string file = truth.cameras[c].id + "_" + std::to_string(i) + ".png";
      writer.add_frame(i, truth.cameras[c].id, 1'000'000'000LL * i, file, img.view());
    }
  }
  writer.close();
  put(d / "attitudes.csv", att);
  fs::copy_file(kRig, d / "rig.yaml", fs::copy_options::overwrite_existing);
  const CliRun r = calibrate("target --config " + kRig + " --frames " + (d / "frames").string() +
                             " --attitudes " + (d / "attitudes.csv").string() + " --update " +
                             (d / "rig.yaml").string());
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_THAT(r.out, HasSubstr("| A1 |"));
  std::printf("%s", r.out.c_str());
  const Config updated = load_config((d / "rig.yaml").string());
  for (size_t k = 0; k < 2; ++k) {
    const Disk& est = updated.rig.target.disks[k];
    const Disk& tru = truth.target.disks[k];
    EXPECT_LT((est.center_in_body - tru.center_in_body).norm(), 0.5) << "disk " << k;
    for (size_t b = 0; b < tru.beam_directions_in_body.size(); ++b) {
      const double err = std::acos(
          std::min(1.0, est.beam_directions_in_body[b].dot(tru.beam_directions_in_body[b])));
      EXPECT_LT(err * 180 / kPi * 3600, 5.0) << "disk " << k << " beam " << b;
    }
  }
  // Everything outside target.disks is as it was.
  EXPECT_EQ(updated.rig.cameras[0].model.camera_from_wall.translation,
            cfg.rig.cameras[0].model.camera_from_wall.translation);
  EXPECT_EQ(calibrate("target --config " + kRig + " --frames " + (d / "frames").string() +
                      " --attitudes " + (d / "scan.csv").string())
                .code,
            2);
}

}  // namespace
}  // namespace planepose
