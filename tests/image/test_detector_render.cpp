// The detector on the renderer's frames of the default rig (config/paper-rig.yaml) during the
// paper's 5.2 motion, with flames, glints, reflections and hot pixels: every visible spot is
// found and centred near the Cramér-Rao bound of its own footprint; no glint, hot pixel or
// plume becomes a spot.
#include <gtest/gtest.h>

#include <cstdio>

#include "planepose/config.hpp"
#include "planepose/image.hpp"
#include "planepose/render.hpp"
#include "planepose/trajectory.hpp"

namespace planepose {
namespace {

TEST(RenderedFrames, SpotsFoundAndCentredNearTheBound) {
  const Config cfg = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  RenderOptions ro = cfg.simulation.render_options();
  ro.noise_bank_log2 = 20;
  ro.plumes.count = 2;
  ro.glints.count = 4;
  ro.glints.probability = 0.5;
  ro.reflections.fraction = 0.15;
  ro.hot_pixel_fraction = 1e-4;
  Renderer renderer(cfg.rig, ro, 3);
  const Trajectory traj(TrajectoryKind::kPaper52);
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(cfg.rig, traj.ground_from_body(t * 1e-9));
  };
  SpotDetector det(cfg.detector);
  DetectionResult res;
  FrameTruth truth;
  double se = 0, bound = 0;
  int visible = 0, found = 0, false_spots = 0, reflections = 0, glints_accepted = 0;
  const int frames = 100;
  int in_saturation = 0, saturated_found = 0;
  double smin_lo = 1e9, smin_hi = 0, smaj_hi = 0, blur_hi = 0;
  for (int k = 0; k < frames; ++k)
    for (int c = 0; c < static_cast<int>(cfg.rig.cameras.size()); ++c) {
      const Camera& cam = cfg.rig.cameras[c];
      std::vector<uint8_t> buf(static_cast<size_t>(cam.model.width) * cam.model.height);
      const ImageView view{buf.data(), cam.model.width, cam.model.height, cam.model.width,
                           PixelFormat::kMono8};
      // Frames 0.1 s apart over the 10 s motion.
      ASSERT_EQ(renderer.render(c, static_cast<int64_t>(k) * 100'000'000, pose, view, &truth),
                RenderStatus::kOk);
      ASSERT_EQ(det.detect(view, &res), DetectStatus::kOk);
      std::vector<char> matched(res.spots.size(), 0);
      for (const SpotTruth& t : truth.spots) {
        if (t.camera != c || t.state != SpotState::kVisible || t.visible_fraction < 1) continue;
        // Spots within a window of the image edge are not measured (kEdge).
        if (t.pixel.x() < 9 || t.pixel.y() < 9 || t.pixel.x() > cam.model.width - 10 ||
            t.pixel.y() > cam.model.height - 10)
          continue;
        // A spot on a flame that saturates around it cannot be measured: counted apart.
        int top = 0;
        for (int y = -7; y <= 7; ++y)
          for (int x = -7; x <= 7; ++x)
            top = std::max(
                top, view.at(static_cast<int>(t.pixel.x()) + x, static_cast<int>(t.pixel.y()) + y));
        if (top >= 255) {
          ++in_saturation;
          for (size_t i = 0; i < res.spots.size(); ++i)
            if ((res.spots[i].pixel - t.centroid).norm() < 0.5) {
              matched[i] = 1;
              ++saturated_found;
            }
          continue;
        }
        ++visible;
        smin_lo = std::min(smin_lo, t.sigma_minor_px);
        smin_hi = std::max(smin_hi, t.sigma_minor_px);
        smaj_hi = std::max(smaj_hi, t.sigma_major_px);
        blur_hi = std::max(blur_hi, t.blur_px);
        int best = -1;
        for (size_t i = 0; i < res.spots.size(); ++i)
          if ((res.spots[i].pixel - t.centroid).norm() < 0.5) best = static_cast<int>(i);
        if (best < 0) {
          const RejectedBlob* why = nullptr;
          for (const RejectedBlob& b : res.rejected)
            if ((b.pixel - t.centroid).norm() < 4 &&
                (!why || (b.pixel - t.centroid).norm() < (why->pixel - t.centroid).norm()))
              why = &b;
          ADD_FAILURE() << "frame " << k << " camera " << c << ": missed spot at "
                        << t.centroid.transpose() << " (peak " << t.peak_dn
                        << " DN): " << (why ? to_string(why->reason) : "not detected")
                        << (why ? " sigma " + std::to_string(why->sigma_minor_px) + "/" +
                                      std::to_string(why->sigma_major_px) + " area " +
                                      std::to_string(why->area_px)
                                : std::string())
                        << " max level nearby " << [&] {
                             int mx = 0;
                             for (int y = -4; y <= 4; ++y)
                               for (int x = -4; x <= 4; ++x)
                                 mx = std::max(mx, view.at(static_cast<int>(t.pixel.x()) + x,
                                                           static_cast<int>(t.pixel.y()) + y));
                             return mx;
                           }();
          continue;
        }
        matched[best] = 1;
        ++found;
        se += 0.5 * (res.spots[best].pixel - t.centroid).squaredNorm();
        // The bound for this spot: its footprint's flux and geometric-mean sigma, the sensor
        // of the render (background under it from the detector's local estimate).
        const double s = std::sqrt(t.sigma_major_px * t.sigma_minor_px);
        const double peak = t.flux_dn / (2 * M_PI * t.sigma_major_px * t.sigma_minor_px);
        const double b = centroid_crlb_px(s, peak, res.spots[best].background_dn, ro.read_noise_dn,
                                          ro.gain_dn_per_e);
        bound += b * b;
      }
      for (size_t i = 0; i < res.spots.size(); ++i) {
        if (matched[i]) continue;
        bool is_reflection = false, is_glint = false;
        for (const DistractorTruth& d : truth.distractors) {
          if (d.camera != c || (d.pixel - res.spots[i].pixel).norm() > 1.5) continue;
          is_reflection = is_reflection || d.kind == DistractorKind::kReflection;
          is_glint = is_glint || d.kind == DistractorKind::kGlint;
        }
        // A reflection is spot-shaped by design (association rejects it); anything else is
        // a false spot.
        if (is_reflection) {
          ++reflections;
        } else {
          ++false_spots;
          ADD_FAILURE() << "frame " << k << " camera " << c << ": false spot at "
                        << res.spots[i].pixel.transpose() << " peak " << res.spots[i].peak_dn
                        << " sigma " << res.spots[i].sigma_minor_px << "/"
                        << res.spots[i].sigma_major_px << " saturated " << res.spots[i].saturated
                        << " bg " << res.spots[i].background_dn;
        }
        glints_accepted += is_glint;
      }
    }
  const double rms = std::sqrt(se / found), crlb = std::sqrt(bound / found);
  std::printf(
      "[rendered paper-rig, distractors] %d frames x 2 cameras: found %d/%d visible spots, "
      "rms %.4f px per axis, CRLB %.4f px, ratio %.3f; spot-shaped reflections accepted %d, "
      "false spots %d (glints %d); spots in saturated flames (not counted) %d, of them found %d\n",
      frames, found, visible, rms, crlb, rms / crlb, reflections, false_spots, glints_accepted,
      in_saturation, saturated_found);
  std::printf(
      "truth footprints: minor sigma %.3f..%.3f px, major up to %.3f px, blur up to %.3f px\n",
      smin_lo, smin_hi, smaj_hi, blur_hi);
  EXPECT_EQ(found, visible);
  EXPECT_LE(rms, 1.3 * crlb);
  EXPECT_EQ(false_spots, 0);
  EXPECT_EQ(glints_accepted, 0);
}

}  // namespace
}  // namespace planepose
