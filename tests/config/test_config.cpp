// Tests of the YAML loader: the shipped configs, the effective-config round trip, and one
// malformed config per mistake a user makes, each checked for file, line, key and wording.
#include "planepose/config.hpp"
#include "support/scratch.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace planepose {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::string shipped(const std::string& name) {
  return std::string(PLANEPOSE_SOURCE_DIR) + "/config/" + name;
}

// A small valid rig; each malformed case below changes one piece of it. Keep every line that a
// case edits unique, so that the edit and the expected line are unambiguous.
const char* const kBase = R"(walls:
  - id: wall1
    world_from_wall:
      translation_mm: [0, 0, 0]
      rotation:
        - [1, 0, 0]
        - [0, 1, 0]
        - [0, 0, 1]
    x_range_mm: [0, 6000]
    y_range_mm: [0, 4000]
  - id: wall2
    world_from_wall: {translation_mm: [0, 0, 8000], euler_deg: [0, 0, 0]}
    x_range_mm: [0, 6000]
    y_range_mm: [0, 4000]
cameras:
  - id: cam1
    wall: wall1
    address: 127.0.0.1
    resolution: [1280, 1024]
    pixel_format: Mono8
    rate_hz: 100
    exposure_us: 5000
    trigger: free-run
    link_speed_mbps: 10000
    packet_size: 8000
    intrinsics:
      fx: 960
      fy: 960
      cx: 639.5
      cy: 511.5
    distortion: [-0.05, 0.01, 0, 0, 0]
    camera_from_wall:
      translation_mm: [3000, 2000, 4500]
      rotation:
        - [-1, 0, 0]
        - [0, -1, 0]
        - [0, 0, 1]
  - id: cam2
    wall: wall2
    serial: "40123457"
    resolution: [640, 512]
    pixel_format: Mono16
    rate_hz: 50
    exposure_us: 2000
    trigger: line0
    link_speed_mbps: 1000
    intrinsics: {fx: 480, fy: 480, cx: 319.5, cy: 255.5}
    distortion: [0, 0, 0, 0, 0]
    camera_from_wall: {translation_mm: [-3000, 2000, 4500], euler_deg: [0, 0, 180]}
target:
  disks:
    - id: A
      center_mm: [0, 0, 100]
      fan:
        normal: [0, 1, 0]
        axis: [0, 0, 1]
        angles_deg: [-7.5, -2.5, 2.5, 7.5]
    - id: B
      center_mm: [0, 0, -100]
      beams:
        - [0, -0.1305262, 0.9914449]
        - [0, 0, 1]
        - [0, 0.1305262, 0.9914449]
frames:
  world_from_ground:
    translation_mm: [3000, 2000, 4000]
    euler_deg: [0, 0, 0]
solver:
  center: paper
rates:
  adapt_gain: 0.05
lcm:
  pose_channel: MY_POSE
  source_id: VEHICLE-7
)";

std::string edited(const std::string& from, const std::string& to) {
  std::string text = kBase;
  if (from.empty()) return text + to;
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "the base config has no '" << from << "'";
  EXPECT_EQ(text.find(from, at + 1), std::string::npos) << "'" << from << "' is not unique";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// 1-based line of the first occurrence of `marker`.
int line_of(const std::string& text, const std::string& marker) {
  const auto at = text.find(marker);
  EXPECT_NE(at, std::string::npos) << "no '" << marker << "' in the edited config";
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

// Writes `text` to a file of its own, so that load_config is what the cases exercise.
std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = testing::scratch_path(name + ".yaml");
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

TEST(Config, BaseIsValid) {
  const Config c = parse_config(kBase, "base.yaml");
  EXPECT_EQ(c.source, "base.yaml");
  ASSERT_EQ(c.rig.walls.size(), 2u);
  ASSERT_EQ(c.rig.cameras.size(), 2u);
  EXPECT_EQ(c.rig.cameras[1].wall, 1);
  EXPECT_EQ(c.rig.cameras[1].serial, "40123457");
  EXPECT_EQ(c.rig.cameras[1].pixel_format, PixelFormat::kMono16);
  EXPECT_EQ(c.rig.cameras[1].trigger, TriggerMode::kLine0);
  EXPECT_EQ(c.rig.cameras[1].packet_size, 1500);  // default
  EXPECT_EQ(c.rig.cameras[1].buffers, 64);        // default
  EXPECT_EQ(c.rig.cameras[1].binning, 1);         // default
  EXPECT_EQ(c.solver.center, CenterMethod::kPaper);
  EXPECT_EQ(c.lcm.pose_channel, "MY_POSE");
  EXPECT_EQ(c.lcm.spots_channel, "PLANEPOSE_SPOTS");
  EXPECT_EQ(c.lcm.source_id, "VEHICLE-7");
  EXPECT_EQ(c.pipeline.rates.adapt_gain, 0.05);
  EXPECT_EQ(c.pipeline.rates.max_gap_periods, 5.0);  // default
}

TEST(Config, EulerMatchesTheDesignConvention) {
  const Config c = parse_config(kBase, "base.yaml");
  // euler [0, 0, 180]: Rx(180) = diag(1, -1, -1), a camera looking -z_wall.
  const Mat3 r = c.rig.cameras[1].model.camera_from_wall.rotation;
  EXPECT_TRUE(r.isApprox(Vec3(1, -1, -1).asDiagonal().toDenseMatrix(), 1e-12)) << r;
  const std::string tilted = edited("euler_deg: [0, 0, 180]", "euler_deg: [10, 20, 30]");
  const Mat3 t = parse_config(tilted, "t.yaml").rig.cameras[1].model.camera_from_wall.rotation;
  const Mat3 expected = rot_z(deg_to_rad(10)) * rot_y(deg_to_rad(20)) * rot_x(deg_to_rad(30));
  EXPECT_TRUE(t.isApprox(expected, 1e-12));
}

TEST(Config, BeamsAreNormalisedAndTheNormalFollowsTheFirstPair) {
  const Config c = parse_config(kBase, "base.yaml");
  const Disk& b = c.rig.target.disks[1];
  ASSERT_EQ(b.beam_directions_in_body.size(), 3u);
  for (const Vec3& d : b.beam_directions_in_body) EXPECT_NEAR(d.norm(), 1.0, 1e-15);
  // d0 x d1 with d0 = (0, -s, c), d1 = z: (-s, 0, 0) normalised.
  EXPECT_TRUE(b.normal_in_body.isApprox(Vec3(-1, 0, 0), 1e-12)) << b.normal_in_body;
  // A fan: beam i = cos(phi) axis + sin(phi) (normal x axis) = cos(phi) z + sin(phi) x.
  const Disk& a = c.rig.target.disks[0];
  const double phi = deg_to_rad(-7.5);
  EXPECT_TRUE(a.beam_directions_in_body[0].isApprox(Vec3(std::sin(phi), 0, std::cos(phi)), 1e-12));
  EXPECT_TRUE(a.normal_in_body.isApprox(Vec3(0, 1, 0), 1e-15));
  // Default TM points: the corners of a 1 m cube.
  ASSERT_EQ(c.rig.target.tm_points_in_body.size(), 8u);
  for (const Vec3& p : c.rig.target.tm_points_in_body) EXPECT_EQ(p.cwiseAbs(), Vec3(500, 500, 500));
}

TEST(Config, ExplicitNormalSetsTheSign) {
  const std::string text = edited("        - [0, 0.1305262, 0.9914449]\n",
                                  "        - [0, 0.1305262, 0.9914449]\n      normal: [2, 0, 0]\n");
  const Config c = parse_config(text, "n.yaml");
  EXPECT_TRUE(c.rig.target.disks[1].normal_in_body.isApprox(Vec3(1, 0, 0), 1e-15));
}

TEST(Config, EmptySectionMeansDefaults) {
  const Config c = parse_config(edited("solver:\n  center: paper\n", "solver:\n"), "e.yaml");
  EXPECT_EQ(c.solver.center, SolverOptions{}.center);
  EXPECT_EQ(c.solver.min_spots_per_disk, SolverOptions{}.min_spots_per_disk);
}

TEST(Config, LinkCheckAcceptsAFastEnoughLink) {
  // 131 MB/s needs more than 1 GbE (115 MB/s of payload) but fits 2.5 GbE (287.5 MB/s).
  const Config c =
      parse_config(edited("link_speed_mbps: 10000", "link_speed_mbps: 2500"), "l.yaml");
  EXPECT_NEAR(c.rig.cameras[0].payload_mb_per_s(), 131.072, 1e-9);
}

TEST(Config, AwkwardValuesRoundTrip) {
  std::string text = edited("  - id: cam1\n", "  - id: \"cam \\\"one\\\": #1\"\n    binning: 2\n");
  text += "detector:\n  spot_sigma_px: 0.30000000000000004\n";
  text += "simulation:\n  noise_px: 1.5e-30\n  duration_s: 1e+22\n";
  const Config a = parse_config(text, "awkward.yaml");
  EXPECT_EQ(a.rig.cameras[0].id, "cam \"one\": #1");
  const Config b = parse_config(effective_config_yaml(a), "effective.yaml");
  EXPECT_EQ(b.rig.cameras[0].id, a.rig.cameras[0].id);
  EXPECT_EQ(a.rig.cameras[0].binning, 2);
  EXPECT_EQ(b.rig.cameras[0].binning, 2);
  EXPECT_EQ(b.detector.spot_sigma_px, 0.1 + 0.2);
  EXPECT_EQ(b.simulation.noise_px, 1.5e-30);
  EXPECT_EQ(b.simulation.duration_s, 1e22);
}

// The hall survey: optional, kept through the effective configuration, and absent by default.
TEST(Config, SiteFrameIsOptionalAndRoundTrips) {
  const Config none = parse_config(edited("frames:\n", "frames:\n"), "base.yaml");
  EXPECT_FALSE(none.rig.site_from_world.has_value());
  EXPECT_TRUE(std::isnan(none.rig.site_north_azimuth_deg));
  const std::string survey =
      "frames:\n  site_from_world:\n    translation_mm: [-1000, 250, 30]\n"
      "    euler_deg: [30, 0, 90]\n  site_north_azimuth_deg: -12.5\n";
  const Config a = parse_config(edited("frames:\n", survey), "survey.yaml");
  ASSERT_TRUE(a.rig.site_from_world.has_value());
  EXPECT_TRUE(a.rig.site_from_world->rotation.isApprox(
      rotation_from_euler({deg_to_rad(30.0), 0.0, deg_to_rad(90.0)}), 1e-15));
  EXPECT_EQ(a.rig.site_from_world->translation, Vec3(-1000, 250, 30));
  EXPECT_EQ(a.rig.site_north_azimuth_deg, -12.5);
  const Config b = parse_config(effective_config_yaml(a), "effective.yaml");
  ASSERT_TRUE(b.rig.site_from_world.has_value());
  EXPECT_TRUE(b.rig.site_from_world->rotation.isApprox(a.rig.site_from_world->rotation, 1e-15));
  EXPECT_EQ(b.rig.site_from_world->translation, a.rig.site_from_world->translation);
  EXPECT_EQ(b.rig.site_north_azimuth_deg, -12.5);
  // A survey without north stays without it.
  const Config c =
      parse_config(edited("frames:\n",
                          "frames:\n  site_from_world:\n    translation_mm: [0, 0, 0]\n"
                          "    euler_deg: [0, 0, 90]\n"),
                   "survey-without-north.yaml");
  EXPECT_TRUE(c.rig.site_from_world.has_value());
  EXPECT_TRUE(
      std::isnan(parse_config(effective_config_yaml(c), "e.yaml").rig.site_north_azimuth_deg));
}

TEST(Config, DetectorAndAssociationKeysReachTheOptions) {
  const Config defaults = parse_config(kBase, "base.yaml");
  EXPECT_EQ(defaults.detector.window_radius_px, 0);  // 0 = ceil(4 sigma)
  EXPECT_EQ(defaults.detector.effective_window_radius(), 6);
  EXPECT_EQ(defaults.association.gate_px, AssociationOptions{}.gate_px);
  // Independent of simulation.gain_dn_per_e: the detector's noise model is the real camera's.
  std::string text = kBase;
  text +=
      "detector:\n  spot_sigma_px: 1.8\n  threshold_sigma: 6\n  min_area_px: 4\n"
      "  max_area_px: 300\n  window_radius_px: 7\n  tile_px: 32\n  gain_dn_per_e: 0.1\n"
      "  saturation_dn: 250\n  min_sigma_ratio: 0.5\n  max_sigma_ratio: 3\n"
      "  max_elongation: 5\n  peak_flux_tolerance: 3\n  track_radius_px: 12\n"
      "  max_spots: 64\n  tolerance_px: 0.001\n  max_iterations: 30\n"
      "association:\n  gate_px: 10\n  verify_max_px: 1.5\n  verify_rms_px: 0.6\n"
      "  min_spots: 8\n  fan_tolerance_mm: 30\n  fan_angle_tolerance_deg: 0.75\n"
      "  max_hypotheses: 128\n  lost_frames_before_reacquire: 3\n"
      "simulation:\n  gain_dn_per_e: 0.3\n";
  const Config c = parse_config(text, "keys.yaml");
  const DetectorOptions& d = c.detector;
  EXPECT_EQ(d.spot_sigma_px, 1.8);
  EXPECT_EQ(d.threshold_sigma, 6);
  EXPECT_EQ(d.min_area_px, 4);
  EXPECT_EQ(d.max_area_px, 300);
  EXPECT_EQ(d.window_radius_px, 7);
  EXPECT_EQ(d.tile_px, 32);
  EXPECT_EQ(d.gain_dn_per_e, 0.1);
  EXPECT_EQ(d.saturation_dn, 250);
  EXPECT_EQ(d.min_sigma_ratio, 0.5);
  EXPECT_EQ(d.max_sigma_ratio, 3);
  EXPECT_EQ(d.max_elongation, 5);
  EXPECT_EQ(d.peak_flux_tolerance, 3);
  EXPECT_EQ(d.track_radius_px, 12);
  EXPECT_EQ(d.max_spots, 64);
  EXPECT_EQ(d.tolerance_px, 0.001);
  EXPECT_EQ(d.max_iterations, 30);
  const AssociationOptions& a = c.association;
  EXPECT_EQ(a.gate_px, 10);
  EXPECT_EQ(a.verify_max_px, 1.5);
  EXPECT_EQ(a.verify_rms_px, 0.6);
  EXPECT_EQ(a.min_spots, 8);
  EXPECT_EQ(a.fan_tolerance_mm, 30);
  EXPECT_EQ(a.fan_angle_tolerance_deg, 0.75);
  EXPECT_EQ(a.max_hypotheses, 128);
  EXPECT_EQ(a.lost_frames_before_reacquire, 3);
  EXPECT_EQ(c.simulation.gain_dn_per_e, 0.3);
  // Written out and read back, every one of them survives.
  const std::string yaml = effective_config_yaml(c);
  EXPECT_THAT(yaml, HasSubstr("  saturation_dn: 250\n"));
  EXPECT_THAT(yaml, HasSubstr("  fan_angle_tolerance_deg: 0.75\n"));
  const Config b = parse_config(yaml, "effective.yaml");
  EXPECT_EQ(b.detector.tolerance_px, 0.001);
  EXPECT_EQ(b.detector.max_spots, 64);
  EXPECT_EQ(b.association.lost_frames_before_reacquire, 3);
  EXPECT_EQ(b.association.verify_rms_px, 0.6);
}

TEST(Config, EmptyAssociationSectionMeansDefaults) {
  const Config c = parse_config(std::string(kBase) + "association:\n", "empty.yaml");
  EXPECT_EQ(c.association.min_spots, AssociationOptions{}.min_spots);
  EXPECT_EQ(c.association.max_hypotheses, AssociationOptions{}.max_hypotheses);
}

TEST(Config, PaperRig) {
  const Config c = load_config(shipped("paper-rig.yaml"));
  const Rig& rig = c.rig;
  ASSERT_EQ(rig.walls.size(), 2u);
  EXPECT_EQ(rig.walls[1].world_from_wall.translation, Vec3(0, 0, 8000));
  EXPECT_EQ(rig.walls[0].x_max_mm, 6000);
  EXPECT_EQ(rig.walls[0].y_max_mm, 4000);
  ASSERT_EQ(rig.cameras.size(), 2u);
  ASSERT_EQ(rig.target.disks.size(), 2u);
  EXPECT_EQ(rig.spots_expected(), 16);
  EXPECT_TRUE(rig.world_from_ground.rotation.isApprox(Mat3::Identity(), 1e-15));
  EXPECT_EQ(rig.world_from_ground.translation, Vec3(3000, 2000, 4000));
  const Camera& cam1 = rig.cameras[0];
  EXPECT_EQ(cam1.address, "127.0.0.1");
  EXPECT_EQ(cam1.serial, "SIM-CAM1");
  EXPECT_EQ(cam1.model.width, 1280);
  EXPECT_EQ(cam1.model.height, 1024);
  EXPECT_EQ(cam1.model.intrinsics.fx, 960);
  EXPECT_EQ(cam1.model.intrinsics.cx, 639.5);
  EXPECT_EQ(cam1.model.intrinsics.cy, 511.5);
  EXPECT_EQ(cam1.trigger, TriggerMode::kFreeRun);
  EXPECT_EQ(cam1.packet_size, 8000);
  EXPECT_EQ(cam1.model.distortion.k1, -0.05);
  EXPECT_LT(orthonormality_error(cam1.model.camera_from_wall.rotation), 1e-14);
  // The camera centre is 4500 mm behind wall 1, facing its centre.
  const Rigid3 wall_from_camera = cam1.model.camera_from_wall.inverse();
  EXPECT_TRUE(wall_from_camera.translation.isApprox(Vec3(3000, 2000, -4500), 1e-6));
  EXPECT_EQ(c.solver.center, CenterMethod::kLeastSquares);
  EXPECT_EQ(c.simulation.spot_sigma_px, 1.5);
  EXPECT_EQ(c.simulation.spot_peak_dn, 200);
  EXPECT_EQ(c.simulation.background_dn, 10);
  EXPECT_EQ(c.simulation.read_noise_dn, 3);
}

TEST(Config, PaperSim) {
  const Config c = load_config(shipped("paper-sim.yaml"));
  const Rig& rig = c.rig;
  ASSERT_EQ(rig.walls.size(), 2u);
  EXPECT_EQ(rig.walls[1].world_from_wall.translation.z(), 11000);
  EXPECT_EQ(rig.world_from_ground.translation, Vec3(6000, 4000, 5500));
  ASSERT_EQ(rig.cameras.size(), 2u);
  EXPECT_EQ(rig.cameras[1].model.intrinsics.fx, 700);
  EXPECT_EQ(rig.cameras[1].model.width, 2048);
  EXPECT_TRUE(rig.cameras[1].model.distortion.is_zero());
  EXPECT_EQ(rig.target.tm_points_in_body.size(), 8u);
  const Disk& a = rig.target.disks[0];
  ASSERT_EQ(a.beam_directions_in_body.size(), 4u);
  // Beams 15 deg apart.
  EXPECT_NEAR(rad_to_deg(std::acos(a.beam_directions_in_body[0].dot(a.beam_directions_in_body[1]))),
              15.0, 1e-9);
  EXPECT_EQ(c.simulation.noise_3d_mm, 2);
}

TEST(Config, HallExample) {
  const Config c = load_config(shipped("hall-example.yaml"));
  ASSERT_EQ(c.rig.cameras.size(), 2u);
  for (const Camera& cam : c.rig.cameras) {
    EXPECT_TRUE(cam.address.empty());
    EXPECT_FALSE(cam.serial.empty());
    EXPECT_EQ(cam.trigger, TriggerMode::kLine0);
    EXPECT_EQ(cam.link_speed_mbps, 5000);
    EXPECT_EQ(cam.packet_size, 9000);
  }
  EXPECT_EQ(c.rig.cameras[0].serial, "40123456");
  EXPECT_EQ(c.rig.world_from_ground.translation, Vec3(3000, 2000, 4000));
  EXPECT_EQ(c.pipeline.tolerance_us, 200);
  EXPECT_THAT(c.lcm.url, HasSubstr("ttl=1"));
}

void expect_same_transform(const Rigid3& a, const Rigid3& b, const std::string& what) {
  EXPECT_TRUE((a.rotation - b.rotation).cwiseAbs().maxCoeff() < 1e-12) << what;
  EXPECT_TRUE((a.translation - b.translation).cwiseAbs().maxCoeff() < 1e-9) << what;
}

void expect_same_vec(const Vec3& a, const Vec3& b, const std::string& what) {
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12)
      << what << ": " << a.transpose() << " vs " << b.transpose();
}

template <class T>
void expect_same_options(const OptionSection<T>& section, const T& a, const T& b) {
  for (const OptionField<T>& f : section.fields)
    EXPECT_EQ(option_value_text(f, a), option_value_text(f, b)) << section.name << "." << f.key;
}

void expect_same_config(const Config& a, const Config& b) {
  ASSERT_EQ(a.rig.walls.size(), b.rig.walls.size());
  for (size_t i = 0; i < a.rig.walls.size(); ++i) {
    const Wall &x = a.rig.walls[i], &y = b.rig.walls[i];
    EXPECT_EQ(x.id, y.id);
    expect_same_transform(x.world_from_wall, y.world_from_wall, "wall " + x.id);
    EXPECT_EQ(x.x_min_mm, y.x_min_mm);
    EXPECT_EQ(x.x_max_mm, y.x_max_mm);
    EXPECT_EQ(x.y_min_mm, y.y_min_mm);
    EXPECT_EQ(x.y_max_mm, y.y_max_mm);
  }
  ASSERT_EQ(a.rig.cameras.size(), b.rig.cameras.size());
  for (size_t i = 0; i < a.rig.cameras.size(); ++i) {
    const Camera &x = a.rig.cameras[i], &y = b.rig.cameras[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.wall, y.wall);
    EXPECT_EQ(x.address, y.address);
    EXPECT_EQ(x.serial, y.serial);
    EXPECT_EQ(x.user_id, y.user_id);
    EXPECT_EQ(x.pixel_format, y.pixel_format);
    EXPECT_EQ(x.rate_hz, y.rate_hz);
    EXPECT_EQ(x.exposure_us, y.exposure_us);
    EXPECT_EQ(x.gain_db, y.gain_db);
    EXPECT_EQ(x.trigger, y.trigger);
    EXPECT_EQ(x.link_speed_mbps, y.link_speed_mbps);
    EXPECT_EQ(x.packet_size, y.packet_size);
    EXPECT_EQ(x.buffers, y.buffers);
    EXPECT_EQ(x.binning, y.binning);
    EXPECT_EQ(x.model.width, y.model.width);
    EXPECT_EQ(x.model.height, y.model.height);
    EXPECT_EQ(x.model.intrinsics.fx, y.model.intrinsics.fx);
    EXPECT_EQ(x.model.intrinsics.fy, y.model.intrinsics.fy);
    EXPECT_EQ(x.model.intrinsics.cx, y.model.intrinsics.cx);
    EXPECT_EQ(x.model.intrinsics.cy, y.model.intrinsics.cy);
    const Distortion &dx = x.model.distortion, &dy = y.model.distortion;
    EXPECT_EQ(dx.k1, dy.k1);
    EXPECT_EQ(dx.k2, dy.k2);
    EXPECT_EQ(dx.p1, dy.p1);
    EXPECT_EQ(dx.p2, dy.p2);
    EXPECT_EQ(dx.k3, dy.k3);
    expect_same_transform(x.model.camera_from_wall, y.model.camera_from_wall, "camera " + x.id);
  }
  const Target &ta = a.rig.target, &tb = b.rig.target;
  ASSERT_EQ(ta.disks.size(), tb.disks.size());
  for (size_t i = 0; i < ta.disks.size(); ++i) {
    const Disk &x = ta.disks[i], &y = tb.disks[i];
    EXPECT_EQ(x.id, y.id);
    expect_same_vec(x.center_in_body, y.center_in_body, "centre of " + x.id);
    expect_same_vec(x.normal_in_body, y.normal_in_body, "normal of " + x.id);
    ASSERT_EQ(x.beam_directions_in_body.size(), y.beam_directions_in_body.size());
    for (size_t k = 0; k < x.beam_directions_in_body.size(); ++k)
      expect_same_vec(x.beam_directions_in_body[k], y.beam_directions_in_body[k],
                      "beam of " + x.id);
  }
  ASSERT_EQ(ta.tm_points_in_body.size(), tb.tm_points_in_body.size());
  for (size_t k = 0; k < ta.tm_points_in_body.size(); ++k)
    expect_same_vec(ta.tm_points_in_body[k], tb.tm_points_in_body[k], "tm point");
  expect_same_transform(a.rig.world_from_ground, b.rig.world_from_ground, "world_from_ground");
  // Every key of every section its module declares, by its printed value (shortest round-trip
  // numbers: the same text is the same double).
  expect_same_options(solver_options_section(), a.solver, b.solver);
  expect_same_options(detector_options_section(), a.detector, b.detector);
  expect_same_options(association_options_section(), a.association, b.association);
  expect_same_options(pairing_options_section(), a.pipeline, b.pipeline);
  expect_same_options(pipeline_options_section(), a.pipeline, b.pipeline);
  expect_same_options(rate_options_section(), a.pipeline.rates, b.pipeline.rates);
  expect_same_options(acquisition_options_section(), a.acquisition, b.acquisition);
  expect_same_options(lcm_options_section(), a.lcm, b.lcm);
  expect_same_options(record_options_section(), a.record, b.record);
  expect_same_options(simulation_options_section(), a.simulation, b.simulation);
  expect_same_options(plume_options_section(), a.simulation.plumes, b.simulation.plumes);
  expect_same_options(glint_options_section(), a.simulation.glints, b.simulation.glints);
  expect_same_options(reflection_options_section(), a.simulation.reflections,
                      b.simulation.reflections);
  EXPECT_EQ(a.coplanarity_tolerance_deg, b.coplanarity_tolerance_deg);
  EXPECT_EQ(a.min_disk_angle_deg, b.min_disk_angle_deg);
}

class RoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(RoundTrip, EffectiveConfigLoadsBackToTheSameConfig) {
  const std::string name = GetParam();
  const Config first =
      name == "base" ? parse_config(kBase, "base.yaml") : load_config(shipped(name));
  const std::string yaml = effective_config_yaml(first);
  EXPECT_THAT(yaml, HasSubstr("rotation:"));
  EXPECT_THAT(yaml, Not(HasSubstr("euler_deg")));  // rotations are written as matrices
  EXPECT_THAT(yaml, HasSubstr("tm_points_mm:"));   // defaults are written out
  EXPECT_THAT(yaml, HasSubstr("window_radius_px:"));
  EXPECT_THAT(yaml, HasSubstr("\ndetector:\n"));
  EXPECT_THAT(yaml, HasSubstr("  max_iterations:"));
  EXPECT_THAT(yaml, HasSubstr("\nassociation:\n"));
  EXPECT_THAT(yaml, HasSubstr("  lost_frames_before_reacquire:"));
  const Config second = parse_config(yaml, "effective.yaml");
  expect_same_config(first, second);
  // Written again, it reads back the same once more (no drift through repeated prints).
  expect_same_config(first, parse_config(effective_config_yaml(second), "again.yaml"));
}

INSTANTIATE_TEST_SUITE_P(Configs, RoundTrip,
                         ::testing::Values("base", "paper-rig.yaml", "paper-sim.yaml",
                                           "hall-example.yaml"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           std::string n = info.param.substr(0, info.param.find('.'));
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

TEST(Config, ErrorMessageFormat) {
  const ConfigError e("rig.yaml", 12, "cameras[1].intrinsics.fx", "expected a number > 0");
  EXPECT_STREQ(e.what(), "rig.yaml:12: key 'cameras[1].intrinsics.fx': expected a number > 0");
  EXPECT_EQ(e.file(), "rig.yaml");
  EXPECT_EQ(e.line(), 12);
  EXPECT_EQ(e.key(), "cameras[1].intrinsics.fx");
  EXPECT_STREQ(ConfigError("rig.yaml", 0, "", "no such file").what(), "rig.yaml: no such file");
}

// One malformed config: `from` in the base replaced by `to` (appended when `from` is empty);
// the error must name `key` on the line where `line_marker` first occurs in the edited text.
struct BadCase {
  const char* name;
  const char* from;
  const char* to;
  const char* key;
  const char* line_marker;
  const char* phrase;
};

std::ostream& operator<<(std::ostream& os, const BadCase& c) {
  return os << c.name;
}

const BadCase kBadCases[] = {
    {"unknown_top_level_key", "", "colour: red\n", "colour", "colour:", "unknown key"},
    {"unknown_nested_key", "      cy: 511.5\n", "      cy: 511.5\n      fz: 1\n",
     "cameras[0].intrinsics.fz", "fz:", "expected one of fx, fy, cx, cy"},
    {"unknown_key_in_flow_map", "{fx: 480, fy: 480,", "{fx: 480, fy: 480, skew: 0,",
     "cameras[1].intrinsics.skew", "skew:", "unknown key"},
    {"unknown_key_in_disk", "      center_mm: [0, 0, -100]\n",
     "      center_mm: [0, 0, -100]\n      colour: green\n", "target.disks[1].colour",
     "colour:", "unknown key"},
    {"string_for_number", "rate_hz: 100", "rate_hz: fast", "cameras[0].rate_hz", "rate_hz: fast",
     "expected a number, found 'fast'"},
    {"quoted_number", "exposure_us: 5000", "exposure_us: \"5000\"", "cameras[0].exposure_us",
     "exposure_us:", "expected a number"},
    {"float_for_integer", "packet_size: 8000", "packet_size: 8000.5", "cameras[0].packet_size",
     "packet_size:", "expected an integer, found '8000.5'"},
    {"list_for_scalar", "pixel_format: Mono16", "pixel_format: [Mono16]", "cameras[1].pixel_format",
     "pixel_format: [", "expected one of Mono8, Mono16"},
    {"scalar_for_list", "x_range_mm: [0, 6000]\n    y_range_mm: [0, 4000]\n  - id: wall2",
     "x_range_mm: 6000\n    y_range_mm: [0, 4000]\n  - id: wall2", "walls[0].x_range_mm",
     "x_range_mm: 6000", "expected [min, max] (2 numbers), found '6000'"},
    {"missing_required_key", "    trigger: line0\n", "", "cameras[1].trigger", "  - id: cam2",
     "required key is missing"},
    {"misspelt_section", "frames:\n  world_from_ground:\n", "frame:\n  world_from_ground:\n",
     "frame", "frame:", "unknown key; expected one of walls, cameras, target, frames"},
    {"missing_intrinsics", "    intrinsics: {fx: 480, fy: 480, cx: 319.5, cy: 255.5}\n", "",
     "cameras[1].intrinsics", "  - id: cam2", "required key is missing"},
    {"missing_translation", "    translation_mm: [3000, 2000, 4000]\n", "",
     "frames.world_from_ground.translation_mm", "  world_from_ground:", "required key is missing"},
    {"non_orthonormal_rotation", "        - [0, -1, 0]\n", "        - [0.1, -1, 0]\n",
     "cameras[0].camera_from_wall.rotation", "      rotation:\n        - [-1", "orthonormal"},
    {"reflection_rotation", "        - [0, 0, 1]\n    x_range_mm",
     "        - [0, 0, -1]\n    x_range_mm", "walls[0].world_from_wall.rotation",
     "rotation:", "determinant -1"},
    {"rotation_and_euler", "    euler_deg: [0, 0, 0]\nsolver",
     "    euler_deg: [0, 0, 0]\n    rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nsolver",
     "frames.world_from_ground", "  world_from_ground:", "both 'rotation' and 'euler_deg'"},
    {"no_rotation", "{translation_mm: [0, 0, 8000], euler_deg: [0, 0, 0]}",
     "{translation_mm: [0, 0, 8000]}", "walls[1].world_from_wall", "{translation_mm: [0, 0, 8000]}",
     "needs a rotation"},
    {"short_euler", "euler_deg: [0, 0, 180]", "euler_deg: [0, 0]",
     "cameras[1].camera_from_wall.euler_deg", "euler_deg: [0, 0]", "3 numbers"},
    {"non_coplanar_beams", "        - [0, 0.1305262, 0.9914449]\n",
     "        - [0.02, 0.1305262, 0.9914449]\n", "target.disks[1].beams[2]", "- [0.02,",
     "out of the disk plane"},
    {"one_beam", "angles_deg: [-7.5, -2.5, 2.5, 7.5]", "angles_deg: [5]",
     "target.disks[0].fan.angles_deg", "angles_deg:", "at least 2 beams"},
    {"parallel_beams", "        - [0, 0, 1]\n        - [0, 0.13",
     "        - [0, 0, 1]\n        - [0, 0, -1]\n        - [0, 0.13", "target.disks[1].beams[2]",
     "- [0, 0, -1]", "parallel to beam 1"},
    {"zero_beam", "        - [0, 0, 1]\n        - [0, 0.13",
     "        - [0, 0, 0]\n        - [0, 0.13", "target.disks[1].beams[1]", "- [0, 0, 0]",
     "non-zero direction"},
    {"fan_axis_not_perpendicular", "axis: [0, 0, 1]", "axis: [0, 0.1, 1]",
     "target.disks[0].fan.axis", "axis:", "perpendicular to the fan normal"},
    {"parallel_disks", "normal: [0, 1, 0]", "normal: [-1, 0.05, 0]", "target.disks[1]",
     "    - id: B", "disks 'A' and 'B' are nearly parallel"},
    {"too_few_disks",
     "    - id: B\n      center_mm: [0, 0, -100]\n      beams:\n        - [0, -0.1305262, "
     "0.9914449]\n        - [0, 0, 1]\n        - [0, 0.1305262, 0.9914449]\n",
     "", "target.disks", "  disks:", "at least 2 disks"},
    {"camera_on_missing_wall", "    wall: wall2\n", "    wall: wall3\n", "cameras[1].wall",
     "wall: wall3", "no wall has id 'wall3'"},
    {"link_too_slow", "link_speed_mbps: 10000", "link_speed_mbps: 1000", "cameras[0]",
     "  - id: cam1", "131.1 MB/s"},
    {"duplicate_wall_id", "  - id: wall2\n", "  - id: wall1\n", "walls[1].id",
     "  - id: wall1\n    world_from_wall: {", "duplicate wall id 'wall1'"},
    {"duplicate_camera_id", "  - id: cam2\n", "  - id: cam1\n", "cameras[1].id",
     "  - id: cam1\n    wall: wall2", "duplicate camera id 'cam1'"},
    {"duplicate_disk_id", "    - id: B\n", "    - id: A\n", "target.disks[1].id",
     "    - id: A\n      center_mm: [0, 0, -100]", "duplicate disk id 'A'"},
    {"duplicate_yaml_key", "    rate_hz: 50\n", "    rate_hz: 50\n    rate_hz: 60\n",
     "cameras[1].rate_hz", "rate_hz: 60", "duplicate key (first given at line"},
    {"distortion_length", "distortion: [-0.05, 0.01, 0, 0, 0]", "distortion: [-0.05, 0.01, 0, 0]",
     "cameras[0].distortion", "distortion: [-0.05", "5 coefficients [k1, k2, p1, p2, k3]"},
    {"bad_pixel_format", "pixel_format: Mono8", "pixel_format: Mono12", "cameras[0].pixel_format",
     "Mono12", "expected one of Mono8, Mono16, found 'Mono12'"},
    {"bad_trigger", "trigger: line0", "trigger: Line1", "cameras[1].trigger", "Line1",
     "expected one of free-run, line0, line1, line2, line3, software"},
    {"negative_fx", "      fx: 960\n", "      fx: -960\n", "cameras[0].intrinsics.fx", "fx: -960",
     "expected a number > 0, found -960"},
    {"exposure_longer_than_frame", "exposure_us: 2000", "exposure_us: 25000",
     "cameras[1].exposure_us", "exposure_us: 25000", "frame period 20000 us"},
    {"packet_size_out_of_range", "packet_size: 8000", "packet_size: 100", "cameras[0].packet_size",
     "packet_size:", "[576, 16384]"},
    {"too_few_buffers", "    link_speed_mbps: 1000\n",
     "    link_speed_mbps: 1000\n    buffers: 2\n", "cameras[1].buffers", "buffers: 2",
     "[4, 65536]"},
    {"binning_zero", "    link_speed_mbps: 1000\n", "    link_speed_mbps: 1000\n    binning: 0\n",
     "cameras[1].binning", "binning: 0", "[1, 64]"},
    {"feature_owned", "    link_speed_mbps: 1000\n",
     "    link_speed_mbps: 1000\n    features: [\"GevSCBWR=10\", \"ExposureTime=3000\"]\n",
     "cameras[1].features[1]", "features: [", "sets ExposureTime itself, from exposure_us"},
    {"feature_bad_name", "    link_speed_mbps: 1000\n",
     "    link_speed_mbps: 1000\n    features: [\"Gev SCBWR=10\"]\n", "cameras[1].features[0]",
     "features: [", "a GenICam feature name"},
    {"feature_empty_value", "    link_speed_mbps: 1000\n",
     "    link_speed_mbps: 1000\n    features:\n      - GevSCBWR=\n", "cameras[1].features[0]",
     "- GevSCBWR=", "a value after 'GevSCBWR='"},
    {"features_not_a_list", "    link_speed_mbps: 1000\n",
     "    link_speed_mbps: 1000\n    features: GevSCBWR=10\n", "cameras[1].features",
     "features: GevSCBWR", "a list of \"NAME=VALUE\" strings"},
    {"bad_resolution", "resolution: [640, 512]", "resolution: [640, -512]",
     "cameras[1].resolution[1]", "resolution: [640", "found -512"},
    {"bad_address", "address: 127.0.0.1", "address: 127.0.0.300", "cameras[0].address",
     "address:", "IPv4"},
    {"no_camera_identity", "    serial: \"40123457\"\n", "", "cameras[1]", "  - id: cam2",
     "'address', 'serial' or 'user_id'"},
    {"empty_range", "x_range_mm: [0, 6000]\n    y_range_mm: [0, 4000]\ncameras",
     "x_range_mm: [6000, 6000]\n    y_range_mm: [0, 4000]\ncameras", "walls[1].x_range_mm",
     "[6000, 6000]", "min < max"},
    {"lower_case_channel", "pose_channel: MY_POSE", "pose_channel: my_pose", "lcm.pose_channel",
     "pose_channel", "upper-case channel name"},
    {"north_without_site", "frames:\n", "frames:\n  site_north_azimuth_deg: 10\n",
     "frames.site_north_azimuth_deg", "site_north_azimuth_deg", "needs frames.site_from_world"},
    {"north_out_of_range", "frames:\n",
     "frames:\n  site_from_world:\n    translation_mm: [0, 0, 0]\n    euler_deg: [0, 0, 90]\n"
     "  site_north_azimuth_deg: 400\n",
     "frames.site_north_azimuth_deg", "site_north_azimuth_deg", "within [-360, 360], found 400"},
    {"site_without_rotation", "frames:\n",
     "frames:\n  site_from_world:\n    translation_mm: [0, 0, 0]\n", "frames.site_from_world",
     "site_from_world", "needs a rotation"},
    {"rates_gain_zero", "adapt_gain: 0.05", "adapt_gain: 0", "rates.adapt_gain", "adapt_gain: 0",
     "expected a number in (0, 1], found 0"},
    {"rates_unknown_key", "adapt_gain: 0.05", "adapt_gian: 0.05", "rates.adapt_gian", "adapt_gian",
     "unknown key"},
    {"source_id_with_a_space", "source_id: VEHICLE-7", "source_id: my car", "lcm.source_id",
     "source_id: my car", "expected up to 32 of A-Z a-z 0-9 . _ -"},
    {"source_id_too_long", "source_id: VEHICLE-7", "source_id: vvvvvvvvvvvvvvvvvvvvvvvvvvvvvvvvv",
     "lcm.source_id", "source_id:", "expected up to 32 of"},
    {"bad_center_enum", "center: paper", "center: mean", "solver.center", "center: mean",
     "expected one of paper, least-squares"},
    {"solver_check", "center: paper", "center: paper\n  min_spots_per_disk: 2",
     "solver.min_spots_per_disk", "min_spots_per_disk", "at least 3"},
    {"solver_needs_more_spots_than_beams", "center: paper",
     "center: paper\n  min_spots_per_disk: 7", "solver.min_spots_per_disk", "min_spots_per_disk",
     "disk 'B' has 3 beams"},
    {"detector_check", "", "detector:\n  min_area_px: 10\n  max_area_px: 5\n",
     "detector.max_area_px", "max_area_px", ">= min_area_px = 10, found 5"},
    {"detector_negative_window", "", "detector:\n  window_radius_px: -1\n",
     "detector.window_radius_px", "window_radius_px", "an integer >= 0 (0: 4 sigma), found -1"},
    {"detector_tiny_tile", "", "detector:\n  spot_sigma_px: 1.5\n  tile_px: 2\n",
     "detector.tile_px", "tile_px", "an integer >= 4, found 2"},
    {"detector_sigma_ratios_crossed", "",
     "detector:\n  min_sigma_ratio: 1.5\n  max_sigma_ratio: 1.2\n", "detector.max_sigma_ratio",
     "max_sigma_ratio", ">= min_sigma_ratio"},
    {"detector_elongation_below_one", "", "detector:\n  max_elongation: 0.5\n",
     "detector.max_elongation", "max_elongation", "a number >= 1, found 0.5"},
    {"detector_float_max_spots", "", "detector:\n  max_spots: 12.5\n", "detector.max_spots",
     "max_spots", "expected an integer, found '12.5'"},
    {"detector_string_gain", "", "detector:\n  gain_dn_per_e: high\n", "detector.gain_dn_per_e",
     "gain_dn_per_e", "expected a number, found 'high'"},
    {"detector_unknown_key", "", "detector:\n  threshold: 5\n", "detector.threshold",
     "threshold:", "unknown key; expected one of spot_sigma_px, threshold_sigma"},
    {"association_unknown_key", "", "association:\n  gate: 8\n", "association.gate",
     "gate:", "unknown key; expected one of gate_px, verify_max_px"},
    {"association_negative_gate", "", "association:\n  gate_px: -2\n", "association.gate_px",
     "gate_px", "found -2"},
    {"association_float_min_spots", "", "association:\n  min_spots: 6.5\n", "association.min_spots",
     "min_spots", "expected an integer, found '6.5'"},
    {"association_more_spots_than_beam_ends", "", "association:\n  min_spots: 15\n",
     "association.min_spots", "min_spots", "at most 14"},
    {"association_verify_beyond_gate", "", "association:\n  gate_px: 2\n  verify_max_px: 3\n",
     "association.verify_max_px", "verify_max_px", "at most gate_px = 2"},
    {"association_not_a_map", "", "association: 8\n", "association",
     "association:", "expected a map with keys gate_px"},
    {"pairing_tolerance_too_wide", "", "pairing:\n  tolerance_us: 12000\n", "pairing.tolerance_us",
     "tolerance_us", "half the frame period of camera 'cam1'"},
    {"simulation_check", "", "simulation:\n  spot_sigma_px: 0\n", "simulation.spot_sigma_px",
     "spot_sigma_px", "expected a number > 0"},
    {"beams_and_fan", "      beams:\n",
     "      fan: {normal: [1, 0, 0], axis: [0, 0, 1], angles_deg: [0, 5]}\n      beams:\n",
     "target.disks[1]", "    - id: B", "both 'beams' and 'fan'"},
    {"normal_beside_fan", "      fan:\n", "      normal: [0, 1, 0]\n      fan:\n",
     "target.disks[0].normal", "      normal: [0, 1, 0]\n      fan:", "inside 'fan'"},
    {"explicit_normal_off_the_beams", "      beams:\n", "      normal: [0, 1, 0]\n      beams:\n",
     "target.disks[1].beams[0]", "- [0, -0.1305262", "beam 0 of disk 'B' is 7.5"},
    {"tm_points_collinear", "  disks:\n",
     "  tm_points_mm: [[0, 0, 0], [1, 1, 1], [2, 2, 2]]\n  disks:\n", "target.tm_points_mm",
     "tm_points_mm", "not all on one line"},
};

class BadConfig : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadConfig, FailsWithFileLineKeyAndExpectation) {
  const BadCase& c = GetParam();
  const std::string text = edited(c.from, c.to);
  const int line = line_of(text, c.line_marker);
  const std::string path = write_temp(c.name, text);
  try {
    load_config(path);
    ADD_FAILURE() << "loaded without error:\n" << text;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), c.key) << e.what();
    const std::string what = e.what();
    EXPECT_THAT(what, HasSubstr(path + ":" + std::to_string(line) + ": key '" + c.key + "': "));
    EXPECT_THAT(what, HasSubstr(c.phrase));
  }
  std::remove(path.c_str());
}

INSTANTIATE_TEST_SUITE_P(Cases, BadConfig, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) {
                           return std::string(info.param.name);
                         });

ConfigError error_of(const std::string& text, const std::string& name = "bad.yaml") {
  try {
    parse_config(text, name);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "parsed without error:\n" << text;
  return ConfigError(name, 0, "", "");
}

TEST(BadConfigFile, NotFound) {
  const std::string path = testing::scratch_path("no_such_config.yaml");
  try {
    load_config(path);
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.line(), 0);
    EXPECT_THAT(std::string(e.what()), HasSubstr(path + ": cannot open"));
    EXPECT_THAT(std::string(e.what()), HasSubstr("no such file"));
  }
}

TEST(BadConfigFile, Directory) {
  EXPECT_THROW(
      {
        try {
          load_config(testing::scratch_dir().string());
        } catch (const ConfigError& e) {
          EXPECT_THAT(std::string(e.what()), HasSubstr("directory"));
          throw;
        }
      },
      ConfigError);
}

TEST(BadConfigFile, Empty) {
  for (const char* text : {"", "\n\n", "# only a comment\n"}) {
    const ConfigError e = error_of(text, "empty.yaml");
    EXPECT_EQ(e.line(), 0);
    EXPECT_THAT(std::string(e.what()), HasSubstr("empty.yaml: the configuration is empty"));
  }
}

TEST(BadConfigFile, GarbageYaml) {
  const ConfigError e = error_of("walls: [1, 2\ncameras: {\n", "garbage.yaml");
  EXPECT_GT(e.line(), 0);
  EXPECT_THAT(std::string(e.what()),
              HasSubstr("garbage.yaml:" + std::to_string(e.line()) + ": invalid YAML"));
  const ConfigError indent = error_of("walls: 1\n  cameras: 2\n", "indent.yaml");
  EXPECT_EQ(indent.line(), 2);
  EXPECT_THAT(std::string(indent.what()), HasSubstr("indent.yaml:2: invalid YAML"));
}

// Bytes that are not UTF-8 text, and control characters, are named by line, byte offset and
// column before YAML sees them (yaml-cpp would take them into strings).
TEST(BadConfigFile, BytesThatAreNotText) {
  const struct {
    std::string bad;
    const char* what;
  } cases[] = {{"\xff", "byte 0xFF is not UTF-8"},
               {"\xc0\x80", "byte 0xC0 is not UTF-8"},          // overlong NUL
               {"\xed\xa0\x80", "byte 0xED is not UTF-8"},      // a surrogate
               {"\xf4\x90\x80\x80", "byte 0xF4 is not UTF-8"},  // above U+10FFFF
               {std::string(1, '\0'), "byte 0x00 is a control character"},
               {"\x7f", "byte 0x7F is a control character"}};
  const std::string base = kBase;
  ASSERT_EQ(base.find("walls:\n  - id: wall1"), 0u);
  const size_t at = base.find("id: wall1") + 4;  // inside the value, line 2
  const std::string column = std::to_string(at - base.find('\n'));
  for (const auto& c : cases) {
    const ConfigError e = error_of(base.substr(0, at) + c.bad + base.substr(at), "bytes.yaml");
    EXPECT_EQ(e.line(), 2) << c.what;
    EXPECT_THAT(std::string(e.what()),
                HasSubstr("bytes.yaml:2: byte offset " + std::to_string(at) + " (column " + column +
                          "): " + c.what + "; expected UTF-8 text"));
  }
  // Multi-byte UTF-8 (the shipped files' comments hold a few) and tabs are text.
  EXPECT_NO_THROW(parse_config("# \xe2\x80\x94 \xf0\x9f\x93\xb7\t\n" + base, "utf8.yaml"));
}

// Structures yaml-cpp 0.7 mishandles are refused first: a runaway nesting (its own limit says
// only "bad file"), and a document whose value begins with ',' (it loops forever on one).
TEST(BadConfigFile, RunawayNestingAndALeadingComma) {
  const std::string deep = "walls: " + std::string(65, '[') + std::string(65, ']') + "\n";
  const ConfigError d = error_of(deep, "deep.yaml");
  EXPECT_EQ(d.line(), 1);
  EXPECT_THAT(std::string(d.what()),
              HasSubstr("deep.yaml:1: byte offset 71 (column 72): lists and maps nested more "
                        "than 64 deep"));
  for (const char* text : {",a\n", "# comment\n,a\n", "--- ,a\n", "---\n,a\n", "&x ,a\n", "!t ,a\n",
                           "walls: ,a\n", "walls:\n  - ,a\n"}) {
    const ConfigError e = error_of(text, "comma.yaml");
    EXPECT_THAT(std::string(e.what()), HasSubstr("a value begins with ','")) << text;
  }
  // Commas inside values, quotes, comments and flow collections are not that.
  std::string fine = kBase;
  fine.replace(fine.find("id: wall1"), 9, "id: wall1  # a, b\n  # ,c");
  EXPECT_NO_THROW(parse_config(fine + "pipeline: {queue_capacity: 16\n  , tracking: true}\n# ,d\n",
                               "fine.yaml"));
}

TEST(BadConfigFile, NotAMap) {
  const ConfigError e = error_of("\n- just\n- a list\n", "list.yaml");
  EXPECT_EQ(e.line(), 2);
  EXPECT_THAT(std::string(e.what()), HasSubstr("list.yaml:2: expected a map"));
  EXPECT_THAT(std::string(error_of("hello\n").what()), HasSubstr("found 'hello'"));
}

TEST(BadConfigFile, TwoDocuments) {
  const std::string text = std::string(kBase) + "---\nwalls: []\n";
  const ConfigError e = error_of(text, "two.yaml");
  const auto second_line = 1 + std::count(text.begin(), text.begin() + text.find("---"), '\n');
  EXPECT_EQ(e.line(), second_line);
  EXPECT_THAT(std::string(e.what()), HasSubstr("expected one YAML document, but a second begins"));
}

// Inputs on which yaml-cpp 0.7's LoadAll looped forever, found by fuzz_config: after a complete
// root node, a token no node begins with made it push empty documents without end. Each must
// end in an error that names the file and the place.
TEST(BadConfigFile, InputsThatHungTheYamlParserEndInAnError) {
  const auto quotes = [](size_t n) { return std::string(n, '\''); };
  for (const std::string& text :
       {std::string("'a','b'\n"), std::string("\"a\",\n"), std::string("[1],2\n"),
        std::string("{a: 1},\n"), std::string("'a'\n\n,b\n"), std::string("'a' !t ,\n"),
        std::string("walls: 1\n...\n'a',\n"),
        // the 76 bytes fuzz_config found
        quotes(18) + "!" + quotes(31) + "," + quotes(7) + "rate_hz" + quotes(9) + "=a"}) {
    const ConfigError e = error_of(text, "hang.yaml");
    EXPECT_THAT(std::string(e.what()), HasSubstr("hang.yaml:")) << text;
    EXPECT_GT(e.line(), 0) << text;
  }
}

TEST(BadConfigFile, MissingTopLevelKey) {
  // The missing key is blamed on the map that should hold it: the document, line 1.
  std::string text = kBase;
  text = text.substr(0, text.find("frames:"));
  const ConfigError e = error_of(text, "noframes.yaml");
  EXPECT_EQ(e.key(), "frames");
  EXPECT_EQ(e.line(), 1);
  EXPECT_THAT(std::string(e.what()), HasSubstr("required key is missing"));
}

}  // namespace
}  // namespace planepose
