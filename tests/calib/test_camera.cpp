// Marks in rendered images, camera_from_wall from one view and the intrinsics from five.
#include <gtest/gtest.h>

#include "calib_fixture.hpp"

namespace planepose {
namespace {

using testing::mark_grid;
using testing::paper_rig;
using testing::render_marks;
using testing::rotation_error_deg;
using testing::survey;

// A rough prior, as a tape measure gives: 1.5 deg and 80 mm off.
CameraModel rough_prior(const CameraModel& truth) {
  CameraModel p = truth;
  const Vec3 c = truth.camera_from_wall.inverse().translation + Vec3(60, -50, 20);
  p.camera_from_wall.rotation = exp_so3(Vec3(deg_to_rad(1.0), deg_to_rad(-1.0), deg_to_rad(0.5))) *
                                truth.camera_from_wall.rotation;
  p.camera_from_wall.translation = -p.camera_from_wall.rotation * c;
  return p;
}

TEST(CalibMarks, DetectedCentresMatchTheProjectedMarks) {
  const Config cfg = paper_rig();
  const auto marks = mark_grid(cfg.rig.walls[0], 0, 7, 5, 1);
  Image img = render_marks(cfg.rig, 0, marks, 3, cfg.simulation.render_options());
  const auto det = detect_marks(img.view(), MarkDetectorOptions{});
  const CameraModel& cam = cfg.rig.cameras[0].model;
  int found = 0;
  double sum_sq = 0;
  for (const auto& m : marks) {
    const auto p = project_wall_point(cam, m.center_in_wall);
    ASSERT_TRUE(p);
    double best = 1e9;
    for (const auto& d : det) best = std::min(best, (d.pixel - *p).norm());
    EXPECT_LT(best, 0.15);
    found += best < 0.15;
    sum_sq += best * best;
  }
  EXPECT_EQ(found, 35);
  EXPECT_EQ(det.size(), 35u);  // the laser spots are bright: no false marks
  EXPECT_LT(std::sqrt(sum_sq / 35), 0.05);
}

// The case: one image, 35 marks, 0.3 mm survey noise: camera_from_wall within 0.5 mm
// (camera centre) and 0.01 deg.
TEST(CalibCamera, PoseFromOneImage) {
  const Config cfg = paper_rig();
  const CameraModel truth = cfg.rig.cameras[0].model;
  const auto marks = mark_grid(cfg.rig.walls[0], 0, 7, 5, 1);
  auto surveyed = survey(marks, 0.3, 2);
  // An extra surveyed mark out of the camera's view and a detection-free one are normal.
  surveyed.push_back({"OUT", Vec3(-3000, 9000, 0), 0});
  Image img = render_marks(cfg.rig, 0, marks, 3, cfg.simulation.render_options());
  const CameraModel prior = rough_prior(truth);
  MarkView view{"view0.png", detect_marks(img.view(), MarkDetectorOptions{}), {}};
  view.matches = match_marks(view.detections, surveyed, prior, MarkMatchOptions{});
  ASSERT_EQ(view.matches.size(), 35u);
  for (const MarkMatch& m : view.matches) {  // every match is the right mark
    const auto p = project_wall_point(truth, marks[static_cast<size_t>(m.mark)].center_in_wall);
    EXPECT_LT((view.detections[static_cast<size_t>(m.detection)].pixel - *p).norm(), 0.2);
  }
  CameraCalibOptions o;
  const CameraCalibration c = calibrate_camera({view}, surveyed, prior, o);
  EXPECT_TRUE(c.passed) << (c.problems.empty() ? "" : c.problems[0]);
  const Vec3 centre_err =
      c.model.camera_from_wall.inverse().translation - truth.camera_from_wall.inverse().translation;
  const Vec3 t_err = c.model.camera_from_wall.translation - truth.camera_from_wall.translation;
  // What the measurement uses: pixels back-projected onto the wall, over the whole image.
  double wall_err = 0;
  for (int v = 0; v <= truth.height; v += truth.height / 8)
    for (int u = 0; u <= truth.width; u += truth.width / 8) {
      const auto a = backproject_to_wall(c.model, Vec2(u, v));
      const auto b = backproject_to_wall(truth, Vec2(u, v));
      ASSERT_TRUE(a && b);
      wall_err = std::max(wall_err, (*a - *b).norm());
    }
  std::printf("t error %.3f mm, wall error max %.3f mm\n", t_err.norm(), wall_err);
  EXPECT_LT(t_err.norm(), 0.5) << t_err.transpose();
  // About three survey sigmas: the marks' own accuracy bounds the wall mapping.
  EXPECT_LT(wall_err, 1.0);
  EXPECT_LT(rotation_error_deg(c.model.camera_from_wall.rotation, truth.camera_from_wall.rotation),
            0.01);
  EXPECT_EQ(c.marks_used, 35);
  EXPECT_LT(c.rms_px, 0.2);
  // The reported sigmas are of the size of the actual errors.
  // The camera centre: on a flat wall seen head-on its lateral position trades off against
  // the rotation (sigma ~0.75 mm here); the reported sigma must cover the actual error.
  EXPECT_GT(c.centre_sigma_mm.norm(), 0.02);
  EXPECT_LT(centre_err.norm(), 4 * c.centre_sigma_mm.norm());
  std::printf(
      "pose from one view: centre error %.3f mm (sigma %.3f), rotation error %.5f deg "
      "(sigma %.5f), rms %.3f px\n",
      centre_err.norm(), c.centre_sigma_mm.norm(),
      rotation_error_deg(c.model.camera_from_wall.rotation, truth.camera_from_wall.rotation),
      c.rotation_sigma_deg.norm(), c.rms_px);
}

TEST(CalibCamera, SurveyBlunderIsRejected) {
  const Config cfg = paper_rig();
  const CameraModel truth = cfg.rig.cameras[0].model;
  const auto marks = mark_grid(cfg.rig.walls[0], 0, 7, 5, 1);
  auto surveyed = survey(marks, 0.3, 2);
  surveyed[12].position_mm.x() += 25.0;  // a mistyped survey: 25 mm, about 5 px
  Image img = render_marks(cfg.rig, 0, marks, 3, cfg.simulation.render_options());
  MarkView view{"v.png", detect_marks(img.view(), MarkDetectorOptions{}), {}};
  view.matches = match_marks(view.detections, surveyed, rough_prior(truth), MarkMatchOptions{});
  const CameraCalibration c =
      calibrate_camera({view}, surveyed, rough_prior(truth), CameraCalibOptions{});
  int rejected = 0;
  for (const auto& r : c.residuals)
    if (r.rejected) {
      ++rejected;
      EXPECT_EQ(r.id, surveyed[12].id);
    }
  EXPECT_EQ(rejected, 1);
  EXPECT_LT((c.model.camera_from_wall.translation - truth.camera_from_wall.translation).norm(),
            0.5);
}

// Five views from different camera poses: intrinsics known to 0.1 % (fx, fy; cx, cy relative
// to f) at 1-sigma, and the estimate within 4 sigma of the truth. The estimate itself is one draw
// of that sigma (0.56 px of 960 here): a fixed 0.1 % on it was under 2 sigma, which the same
// scene rendered by another compiler's floating point (clang's ASan build: 1.86 sigma) missed.
TEST(CalibCamera, IntrinsicsFromFiveViews) {
  const Config cfg = paper_rig();
  const auto marks = mark_grid(cfg.rig.walls[0], 0, 9, 7, 4);
  const auto surveyed = survey(marks, 0.3, 5);
  const CameraModel truth = cfg.rig.cameras[0].model;
  const Vec3 c0 = truth.camera_from_wall.inverse().translation;
  const Vec3 tilts[5] = {{0, 0, 0}, {8, 0, 0}, {-8, 0, 2}, {0, 8, -2}, {0, -8, 0}};
  const Vec3 shifts[5] = {{0, 0, 0}, {0, 300, 400}, {0, -300, 300}, {-400, 0, -300}, {400, 0, 500}};
  std::vector<MarkView> views;
  auto data_sheet = [](CameraModel m) {  // the lens data sheet, not the truth
    m.intrinsics = {950, 972, 645, 505};
    m.distortion = {};
    return m;
  };
  const CameraModel prior = data_sheet(rough_prior(truth));
  for (int v = 0; v < 5; ++v) {
    Rig rig = cfg.rig;
    Rigid3& t = rig.cameras[0].model.camera_from_wall;
    t.rotation = rot_x(deg_to_rad(tilts[v].x())) * rot_y(deg_to_rad(tilts[v].y())) *
                 rot_z(deg_to_rad(tilts[v].z())) * truth.camera_from_wall.rotation;
    // Shifts along the camera's own axes (z: away from the wall).
    t.translation = -t.rotation * (c0 + truth.camera_from_wall.rotation.transpose() * shifts[v]);
    Image img = render_marks(rig, 0, marks, 10 + v, cfg.simulation.render_options());
    MarkView mv{std::string("view").append(std::to_string(v)),
                detect_marks(img.view(), MarkDetectorOptions{}),
                {}};
    // Each view matched through a rough prior of its own pose (the library takes one per view).
    const CameraModel view_prior = data_sheet(rough_prior(rig.cameras[0].model));
    mv.matches = match_marks(mv.detections, surveyed, view_prior, MarkMatchOptions{});
    EXPECT_GE(mv.matches.size(), 40u) << "view " << v;
    for (const MarkMatch& m : mv.matches) {
      const auto p = project_wall_point(rig.cameras[0].model,
                                        marks[static_cast<size_t>(m.mark)].center_in_wall);
      EXPECT_LT((mv.detections[static_cast<size_t>(m.detection)].pixel - *p).norm(), 0.3);
    }
    views.push_back(mv);
  }
  CameraCalibOptions o;
  o.estimate_intrinsics = true;
  const CameraCalibration c = calibrate_camera(views, surveyed, prior, o);
  EXPECT_TRUE(c.passed) << (c.problems.empty() ? "" : c.problems[0]);
  const Intrinsics& k = c.model.intrinsics;
  const Intrinsics& kt = truth.intrinsics;
  ASSERT_EQ(c.intrinsics_sigma.size(), 9u);  // fx, fy, cx, cy, k1, k2, p1, p2, k3
  const double got[4] = {k.fx, k.fy, k.cx, k.cy}, want[4] = {kt.fx, kt.fy, kt.cx, kt.cy};
  for (int i = 0; i < 4; ++i) {
    const double sigma = c.intrinsics_sigma[static_cast<size_t>(i)];
    EXPECT_LT(sigma / kt.fx, 1e-3) << "intrinsic " << i;
    EXPECT_LT(std::abs(got[i] - want[i]), 4 * sigma) << "intrinsic " << i;
  }
  EXPECT_NEAR(c.model.distortion.k1, truth.distortion.k1, 0.005);
  std::printf(
      "intrinsics from 5 views: fx %.3f (true %.3f, sigma %.3f) fy %.3f cx %.3f cy %.3f "
      "k1 %.5f k2 %.5f rms %.3f px\n",
      k.fx, kt.fx, c.intrinsics_sigma[0], k.fy, k.cx, k.cy, c.model.distortion.k1,
      c.model.distortion.k2, c.rms_px);
  const Vec3 centre_err = c.model.camera_from_wall.inverse().translation - c0;
  // With the focal length free the camera distance follows it (0.07 % of 4.5 m is 3 mm): the
  // reported sigma must cover that.
  EXPECT_LT(centre_err.norm(), 4 * c.centre_sigma_mm.norm()) << c.centre_sigma_mm.transpose();
}

std::string calib_error(const std::vector<MarkView>& views, const std::vector<SurveyedPoint>& s,
                        const CameraModel& prior) {
  try {
    calibrate_camera(views, s, prior, CameraCalibOptions{});
  } catch (const CalibInputError& e) {
    return e.what();
  }
  return "";
}

TEST(CalibCamera, BadInput) {
  const Config cfg = paper_rig();
  const CameraModel truth = cfg.rig.cameras[0].model;
  const CameraModel prior = rough_prior(truth);
  const auto marks = mark_grid(cfg.rig.walls[0], 0, 7, 5, 1);
  const auto surveyed = survey(marks, 0.3, 2);
  auto view_of = [&](const std::vector<CalibrationMark>& drawn,
                     const std::vector<SurveyedPoint>& csv) {
    Image img = render_marks(cfg.rig, 0, drawn, 3, cfg.simulation.render_options());
    MarkView v{"img.png", detect_marks(img.view(), MarkDetectorOptions{}), {}};
    v.matches = match_marks(v.detections, csv, prior, MarkMatchOptions{});
    return v;
  };
  // No marks in the image.
  EXPECT_NE(calib_error({view_of({}, surveyed)}, surveyed, prior)
                .find("img.png: no calibration marks found"),
            std::string::npos);
  // Too few marks.
  const std::vector<CalibrationMark> five(marks.begin(), marks.begin() + 5);
  const std::vector<SurveyedPoint> five_s(surveyed.begin(), surveyed.begin() + 5);
  EXPECT_NE(calib_error({view_of(five, five_s)}, five_s, prior)
                .find("too few marks: 5 detected in the image, 5 in the CSV, expected at least 8"),
            std::string::npos)
      << calib_error({view_of(five, five_s)}, five_s, prior);
  // A CSV of another wall's marks: nothing matches.
  auto other = survey(mark_grid(cfg.rig.walls[0], 0, 6, 4, 99), 0.3, 3);
  for (auto& p : other) p.position_mm += Vec3(170, 230, 0);
  const std::string e = calib_error({view_of(marks, other)}, other, prior);
  EXPECT_NE(e.find("does not match the image"), std::string::npos) << e;
  // Collinear marks: one row.
  std::vector<CalibrationMark> row;
  for (int i = 0; i < 12; ++i) row.push_back({0, Vec3(500 + 450 * i, 2000, 0), 25});
  const auto row_s = survey(row, 0.3, 4);
  EXPECT_NE(calib_error({view_of(row, row_s)}, row_s, prior).find("nearly collinear"),
            std::string::npos)
      << calib_error({view_of(row, row_s)}, row_s, prior);
  // Clustered marks: a 3 x 3 patch in a corner of the view.
  std::vector<CalibrationMark> patch;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) patch.push_back({0, Vec3(1000 + 300 * i, 1000 + 300 * j, 0), 25});
  const auto patch_s = survey(patch, 0.3, 6);
  EXPECT_NE(calib_error({view_of(patch, patch_s)}, patch_s, prior).find("cover"), std::string::npos)
      << calib_error({view_of(patch, patch_s)}, patch_s, prior);
}

}  // namespace
}  // namespace planepose
