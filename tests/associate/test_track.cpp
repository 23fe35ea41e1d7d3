// Tracking association on synthetic detections: the spots predicted at the true pose with
// 0.02 px of centroid noise, offered to track() with a prediction a few pixels off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "paper_rig.hpp"
#include "planepose/associate.hpp"
#include "planepose/config.hpp"
#include "support/rigs.hpp"
#include "synthetic.hpp"

// In the namespace of the synthetic frames and the fixture, whose helpers the tests call.
namespace planepose::testing {
namespace {

constexpr double kNoisePx = 0.02;

// A prediction off the truth by a small rotation and shift, and how far it moves the spots.
Rigid3 perturbed(const Rigid3& world_from_body, std::mt19937_64& rng, double rot_deg,
                 double shift_mm) {
  std::normal_distribution<double> g(0.0, 1.0);
  const Vec3 axis = Vec3(g(rng), g(rng), g(rng)).normalized();
  const Vec3 dir = Vec3(g(rng), g(rng), g(rng)).normalized();
  Rigid3 p = world_from_body;
  p.rotation = exp_so3(deg_to_rad(rot_deg) * axis) * p.rotation;
  p.translation += shift_mm * dir;
  return p;
}

double max_pixel_offset(const Rig& rig, const Rigid3& a, const Rigid3& b) {
  const auto pa = predict_pixels(rig, a);
  const auto pb = predict_pixels(rig, b);
  double worst = 0.0;
  for (const PredictedPixel& x : pa)
    for (const PredictedPixel& y : pb)
      if (x.camera == y.camera && x.spot.label == y.spot.label)
        worst = std::max(worst, (x.pixel - y.pixel).norm());
  return worst;
}

// The association is right when the pose is the one the PM gives for the truly labelled spots;
// the pose error against the truth is the solver's, checked loosely here.
void expect_pose_near(const Rig& rig, const SolverOptions& solver, const SyntheticFrame& f,
                      const AssociationResult& r, const Rigid3& truth) {
  ASSERT_NE(r.pose.status, PoseStatus::kInvalid);
  std::vector<WorldSpot> spots;
  for (const AssignedSpot& a : r.assigned) {
    const SpotLabel& l = f.truth[static_cast<size_t>(a.camera)][static_cast<size_t>(a.index)];
    if (l.disk < 0) continue;
    spots.push_back({l, a.wall, *pixel_to_world(rig, a.camera, a.pixel)});
  }
  PmSolver pm(rig.target, solver);
  const PoseSolution want = pm.solve(spots, &truth);
  ASSERT_NE(want.status, PoseStatus::kInvalid);
  EXPECT_LT((r.pose.world_from_body.translation - want.world_from_body.translation).norm(), 1e-6);
  EXPECT_LT(rotation_error_deg(r.pose.world_from_body, want.world_from_body), 1e-7);
  EXPECT_LT((r.pose.world_from_body.translation - truth.translation).norm(), 3.0);
  EXPECT_LT(rotation_error_deg(r.pose.world_from_body, truth), 0.03);
}

class Track : public testing::PaperRigAssociation {};

TEST_F(Track, PredictionAFewPixelsOffLabelsEverySpotRight) {
  std::mt19937_64 rng(21);
  double min_off = 1e9, max_off = 0.0, worst_mm = 0.0, worst_deg = 0.0, worst_rms = 0.0;
  for (int i = 0; i < 200; ++i) {
    const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 100.0));
    SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng);
    testing::shuffle(&f, rng);
    const Rigid3 predicted = perturbed(truth, rng, 0.1, 10.0);
    const double off = max_pixel_offset(rig, truth, predicted);
    min_off = std::min(min_off, off);
    max_off = std::max(max_off, off);
    ASSERT_EQ(assoc.track(f.per_camera, predicted, &r), AssociationStatus::kTracked) << i;
    EXPECT_EQ(r.status, AssociationStatus::kTracked);
    const auto c = check_labels(f, r);
    EXPECT_EQ(c.wrong + c.distractor, 0) << c.first_problem;
    EXPECT_EQ(c.right, f.true_spots) << "pose " << i;
    EXPECT_EQ(r.detections, f.true_spots);
    EXPECT_EQ(r.dropped, 0);
    EXPECT_LE(r.max_px, cfg.association.verify_max_px);
    expect_pose_near(rig, cfg.solver, f, r, truth);
    worst_mm = std::max(worst_mm, (r.pose.world_from_body.translation - truth.translation).norm());
    worst_deg = std::max(worst_deg, rotation_error_deg(r.pose.world_from_body, truth));
    worst_rms = std::max(worst_rms, r.rms_px);
    for (const AssignedSpot& a : r.assigned) {
      EXPECT_NEAR(a.residual_px, (a.pixel - a.predicted_pixel).norm(), 1e-9);
      EXPECT_EQ(a.wall, rig.cameras[static_cast<size_t>(a.camera)].wall);
    }
  }
  std::printf("prediction offset %.2f..%.2f px; worst pose error %.4f mm %.5f deg, rms %.4f px\n",
              min_off, max_off, worst_mm, worst_deg, worst_rms);
  // The test is about predictions a few pixels off: make sure they were.
  EXPECT_GT(max_off, 3.0);
  EXPECT_LT(max_off, 0.8 * cfg.association.gate_px);
}

TEST_F(Track, DistractorsNearThePredictionsAndAnywhereAreNeverAssigned) {
  std::mt19937_64 rng(22);
  int near_total = 0;
  for (int i = 0; i < 200; ++i) {
    const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 100.0));
    SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng);
    const Rigid3 predicted = perturbed(truth, rng, 0.05, 5.0);
    // Near the predicted spots: 2..6 px from a prediction, at least 2.5 px from every true
    // spot (closer than that a blob is the spot, for any detector).
    std::uniform_real_distribution<double> radius(2.0, 6.0), angle(-kPi, kPi);
    const auto pred = predict_pixels(rig, predicted);
    for (int k = 0; k < 6; ++k) {
      const PredictedPixel& p =
          pred[std::uniform_int_distribution<size_t>(0, pred.size() - 1)(rng)];
      const double a = angle(rng), rr = radius(rng);
      const Vec2 at = p.pixel + rr * Vec2(std::cos(a), std::sin(a));
      bool clear = true;
      for (size_t s = 0; s < f.per_camera[static_cast<size_t>(p.camera)].spots.size(); ++s)
        clear = clear &&
                (f.per_camera[static_cast<size_t>(p.camera)].spots[s].pixel - at).norm() >= 2.5;
      if (!clear) continue;
      testing::add_distractor(&f, p.camera, at);
      ++near_total;
    }
    testing::add_random_distractors(rig, &f, 20, rng);
    testing::shuffle(&f, rng);
    ASSERT_EQ(assoc.track(f.per_camera, predicted, &r), AssociationStatus::kTracked) << i;
    const auto c = check_labels(f, r);
    EXPECT_EQ(c.wrong, 0) << c.first_problem;
    EXPECT_EQ(c.distractor, 0) << c.first_problem;
    EXPECT_EQ(c.right, f.true_spots) << "pose " << i;
    expect_pose_near(rig, cfg.solver, f, r, truth);
  }
  std::printf("%d distractors placed near predicted spots in 200 frames\n", near_total);
  EXPECT_GT(near_total, 800);
}

TEST_F(Track, AFalseSpotWhereAMissingSpotShouldBeIsDroppedByTheVerification) {
  std::mt19937_64 rng(23);
  int dropped = 0;
  for (int i = 0; i < 200; ++i) {
    const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 100.0));
    const auto all = predict_pixels(rig, truth);
    const PredictedPixel gone = all[std::uniform_int_distribution<size_t>(0, all.size() - 1)(rng)];
    SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng, [&](const PredictedPixel& p) {
      return !(p.camera == gone.camera && p.spot.label == gone.spot.label);
    });
    const double a = std::uniform_real_distribution<double>(-kPi, kPi)(rng);
    testing::add_distractor(&f, gone.camera, gone.pixel + 3.0 * Vec2(std::cos(a), std::sin(a)));
    testing::shuffle(&f, rng);
    // Off by about 2 px: the false spot is well inside the gate of the missing one's prediction.
    const Rigid3 predicted = perturbed(truth, rng, 0.04, 4.0);
    ASSERT_EQ(assoc.track(f.per_camera, predicted, &r), AssociationStatus::kTracked) << i;
    const auto c = check_labels(f, r);
    EXPECT_EQ(c.wrong, 0) << c.first_problem;
    EXPECT_EQ(c.distractor, 0) << c.first_problem;
    EXPECT_EQ(c.right, f.true_spots);
    EXPECT_EQ(r.dropped, 1) << "pose " << i;
    dropped += r.dropped;
    expect_pose_near(rig, cfg.solver, f, r, truth);
  }
  EXPECT_EQ(dropped, 200);
}

TEST_F(Track, APredictionFarOffOrOneWallAloneGivesNoPose) {
  std::mt19937_64 rng(24);
  const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 100.0));
  SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng);
  // 3 degrees off moves every spot by about 200 px: nothing inside the gate.
  Rigid3 far = truth;
  far.rotation = rot_y(deg_to_rad(3.0)) * far.rotation;
  EXPECT_EQ(assoc.track(f.per_camera, far, &r), AssociationStatus::kLost);
  EXPECT_EQ(r.pose.status, PoseStatus::kInvalid);
  EXPECT_TRUE(r.assigned.empty());
  EXPECT_EQ(r.detections, f.true_spots);
  // One camera's frame missing: each fan is a line on the other wall, no plane.
  f.per_camera[1].spots.clear();
  EXPECT_EQ(assoc.track(f.per_camera, truth, &r), AssociationStatus::kLost);
  EXPECT_TRUE(r.assigned.empty());
  // Nothing at all.
  std::vector<DetectionResult> none(rig.cameras.size());
  EXPECT_EQ(assoc.track(none, truth, &r), AssociationStatus::kLost);
  EXPECT_EQ(r.detections, 0);
}

TEST_F(Track, SpotsThePredictionMissedArePickedUpFromTheVerifiedPose) {
  // A gate of 2.5 px and a prediction rolled by 1.5 deg about the body z axis: the outer beams'
  // spots (7.5 deg from the axis) move by about 3 px, out of the gate; the inner ones by about
  // 1 px. The first pass verifies a pose from the inner beams alone, the second pass from that
  // pose finds the outer spots.
  AssociationOptions o = cfg.association;
  o.gate_px = 2.5;
  Associator tight(rig, cfg.solver, o);
  std::mt19937_64 rng(25);
  for (int i = 0; i < 50; ++i) {
    const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 50.0));
    SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng);
    testing::shuffle(&f, rng);
    Rigid3 predicted = truth;
    predicted.rotation = truth.rotation * rot_z(deg_to_rad(1.5));  // about the body z axis
    const auto pred = predict_pixels(rig, predicted);
    const auto real = predict_pixels(rig, truth);
    ASSERT_EQ(pred.size(), real.size());
    int outside = 0;
    for (size_t k = 0; k < pred.size(); ++k)
      outside += (pred[k].pixel - real[k].pixel).norm() > o.gate_px + 3 * kNoisePx;
    ASSERT_GT(outside, 0);
    ASSERT_LE(outside, static_cast<int>(pred.size()) - o.min_spots);
    ASSERT_EQ(tight.track(f.per_camera, predicted, &r), AssociationStatus::kTracked);
    const auto c = check_labels(f, r);
    EXPECT_EQ(c.wrong + c.distractor, 0) << c.first_problem;
    EXPECT_EQ(c.right, f.true_spots) << outside << " spots were outside the first gate";
    expect_pose_near(rig, cfg.solver, f, r, truth);
  }
}

TEST_F(Track, RejectsBadOptionsAtConstruction) {
  const Rig rig = testing::make_rig();
  AssociationOptions o;
  o.min_spots = 2;
  EXPECT_THROW(Associator(rig, SolverOptions{}, o), std::invalid_argument);
  SolverOptions s;
  s.min_spots_per_disk = 1;
  EXPECT_THROW(Associator(rig, s, AssociationOptions{}), std::invalid_argument);
  Rig one = rig;
  one.target.disks.pop_back();
  EXPECT_THROW(Associator(one, SolverOptions{}, AssociationOptions{}), std::invalid_argument);
}

}  // namespace
}  // namespace planepose::testing
