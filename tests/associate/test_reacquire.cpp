// Re-acquisition from the spot pattern alone, on synthetic detections at random poses of the
// paper's motion envelope, with distractors and missing spots, for the default rig and for a
// rig with three beams per disk at unequal angles.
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
#if PLANEPOSE_ASAN || PLANEPOSE_TSAN
constexpr int kPoses = 100;  // sanitized builds run several times slower
#else
constexpr int kPoses = 300;
#endif

struct Stats {
  int frames = 0, reacquired = 0, right = 0, wrong = 0, distractors = 0, missed = 0;
  int hypotheses_max = 0;
  long hypotheses_sum = 0;
  double worst_mm = 0.0, worst_deg = 0.0;
};

// `frames` random poses: every true spot but 1 or 2, plus `distractors` random points per
// camera and one reflection-like point 10..20 px beside a random spot per camera.
Stats run_random_poses(const Rig& rig, const SolverOptions& solver,
                       const AssociationOptions& options, int frames, int distractors,
                       uint64_t seed) {
  Associator assoc(rig, solver, options);
  std::mt19937_64 rng(seed);
  AssociationResult r;
  Stats st;
  for (int i = 0; i < frames; ++i) {
    const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 100.0));
    const auto all = predict_pixels(rig, truth);
    const int missing = std::uniform_int_distribution<int>(1, 2)(rng);
    std::vector<size_t> gone;
    while (static_cast<int>(gone.size()) < missing) {
      const size_t k = std::uniform_int_distribution<size_t>(0, all.size() - 1)(rng);
      if (std::find(gone.begin(), gone.end(), k) == gone.end()) gone.push_back(k);
    }
    size_t k = 0;
    SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng, [&](const PredictedPixel&) {
      return std::find(gone.begin(), gone.end(), k++) == gone.end();
    });
    testing::add_random_distractors(rig, &f, distractors, rng);
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const auto& spots = f.per_camera[c].spots;
      const Vec2 at =
          spots[std::uniform_int_distribution<size_t>(0, f.truth[c].size() - 1 - distractors)(rng)]
              .pixel;
      const double a = std::uniform_real_distribution<double>(-kPi, kPi)(rng);
      const double d = std::uniform_real_distribution<double>(10, 20)(rng);
      testing::add_distractor(&f, static_cast<int>(c), at + d * Vec2(std::cos(a), std::sin(a)));
    }
    testing::shuffle(&f, rng);

    ++st.frames;
    const AssociationStatus s = assoc.reacquire(f.per_camera, rig.world_from_ground, &r);
    st.hypotheses_max = std::max(st.hypotheses_max, r.hypotheses);
    st.hypotheses_sum += r.hypotheses;
    EXPECT_EQ(s, AssociationStatus::kReacquired) << "pose " << i;
    if (s != AssociationStatus::kReacquired) continue;
    ++st.reacquired;
    EXPECT_EQ(r.status, AssociationStatus::kReacquired);
    EXPECT_GT(r.hypotheses, 0);
    const auto c = check_labels(f, r);
    EXPECT_EQ(c.wrong, 0) << "pose " << i << ": " << c.first_problem;
    EXPECT_EQ(c.distractor, 0) << "pose " << i << ": " << c.first_problem;
    EXPECT_EQ(c.right, f.true_spots) << "pose " << i;
    st.right += c.right;
    st.wrong += c.wrong;
    st.distractors += c.distractor;
    st.missed += f.true_spots - c.right;
    const double mm = (r.pose.world_from_body.translation - truth.translation).norm();
    const double deg = rotation_error_deg(r.pose.world_from_body, truth);
    EXPECT_LT(mm, 3.0) << "pose " << i;
    EXPECT_LT(deg, 0.03) << "pose " << i;
    st.worst_mm = std::max(st.worst_mm, mm);
    st.worst_deg = std::max(st.worst_deg, deg);
  }
  return st;
}

void print(const char* name, const Stats& s) {
  std::printf(
      "%s: %d frames, %d reacquired; spots right %d, wrong %d, distractors labelled %d, "
      "missed %d; hypotheses mean %.1f max %d; worst pose error %.3f mm %.4f deg\n",
      name, s.frames, s.reacquired, s.right, s.wrong, s.distractors, s.missed,
      static_cast<double>(s.hypotheses_sum) / std::max(1, s.frames), s.hypotheses_max, s.worst_mm,
      s.worst_deg);
}

class Reacquire : public testing::PaperRigAssociation {};

TEST_F(Reacquire, DefaultRigRandomPosesWithDistractorsAndMissingSpots) {
  const Stats s = run_random_poses(cfg.rig, cfg.solver, cfg.association, kPoses, 4, 31);
  print("paper-rig", s);
  EXPECT_EQ(s.reacquired, s.frames);
}

TEST_F(Reacquire, ThreeBeamsPerDiskAtUnequalAngles) {
  testing::RigSpec spec;
  spec.angles_a_deg = {-6.0, 1.0, 7.5};
  spec.angles_b_deg = {-5.0, 1.5, 8.0};
  const Rig rig = testing::make_rig(spec);
  const Stats s = run_random_poses(rig, SolverOptions{}, AssociationOptions{}, kPoses, 4, 32);
  print("three-beams", s);
  EXPECT_EQ(s.reacquired, s.frames);
}

TEST_F(Reacquire, ASymmetricPatternResolvesToThePoseNearestThePrior) {
  // The default rig's fans are symmetric about the body z axis: the vehicle turned 180 deg
  // about it leaves exactly the same spots. Which pose is reported follows the prior.
  std::mt19937_64 rng(33);
  for (int i = 0; i < 20; ++i) {
    const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 100.0));
    Rigid3 turned = truth;
    turned.rotation = truth.rotation * rot_z(kPi);
    // The same spots, beam for beam (labels permuted).
    const auto a = predict_pixels(rig, truth);
    const auto b = predict_pixels(rig, turned);
    ASSERT_EQ(a.size(), b.size());
    for (const PredictedPixel& p : a) {
      double nearest = 1e9;
      for (const PredictedPixel& q : b)
        if (q.camera == p.camera) nearest = std::min(nearest, (q.pixel - p.pixel).norm());
      ASSERT_LT(nearest, 1e-6);
    }
    SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng);
    testing::add_random_distractors(rig, &f, 3, rng);
    testing::shuffle(&f, rng);

    ASSERT_EQ(assoc.reacquire(f.per_camera, rig.world_from_ground, &r),
              AssociationStatus::kReacquired);
    EXPECT_LT(rotation_error_deg(r.pose.world_from_body, truth), 0.03);
    EXPECT_EQ(check_labels(f, r).right, f.true_spots);

    // A prior near the turned pose (the last good pose of a vehicle that was turned around).
    Rigid3 prior = turned;
    prior.rotation = exp_so3(deg_to_rad(15.0) * Vec3(0.3, 0.9, -0.3).normalized()) * prior.rotation;
    ASSERT_EQ(assoc.reacquire(f.per_camera, prior, &r), AssociationStatus::kReacquired);
    EXPECT_LT(rotation_error_deg(r.pose.world_from_body, turned), 0.03);
    EXPECT_EQ(static_cast<int>(r.assigned.size()), f.true_spots);
    for (const AssignedSpot& s : r.assigned) {
      const SpotLabel& t = f.truth[static_cast<size_t>(s.camera)][static_cast<size_t>(s.index)];
      // Turned about z, beam i of a symmetric fan is beam B-1-i, pointing the same way.
      const int beams = static_cast<int>(
          rig.target.disks[static_cast<size_t>(t.disk)].beam_directions_in_body.size());
      EXPECT_EQ(s.label, (SpotLabel{t.disk, beams - 1 - t.beam, t.end}));
    }
  }
}

TEST_F(Reacquire, AGlareFrameWithHundredsOfBlobsKeepsTheStrongestSpots) {
  // 300 weaker blobs per camera beside the 16 spots: the search keeps the spots with the best
  // signal-to-noise ratio per wall and stays bounded.
  std::mt19937_64 rng(35);
  for (int i = 0; i < 3; ++i) {
    const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 100.0));
    SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng);
    for (auto& d : f.per_camera)
      for (Spot& s : d.spots) s.snr = 40.0;
    testing::add_random_distractors(rig, &f, 300, rng);
    std::uniform_real_distribution<double> snr(5.0, 35.0);
    for (size_t c = 0; c < f.per_camera.size(); ++c)
      for (size_t k = 0; k < f.per_camera[c].spots.size(); ++k)
        if (f.truth[c][k].disk < 0) f.per_camera[c].spots[k].snr = snr(rng);
    testing::shuffle(&f, rng);
    ASSERT_EQ(assoc.reacquire(f.per_camera, rig.world_from_ground, &r),
              AssociationStatus::kReacquired);
    const auto c = check_labels(f, r);
    EXPECT_EQ(c.wrong + c.distractor, 0) << c.first_problem;
    EXPECT_EQ(c.right, f.true_spots);
  }
}

TEST_F(Reacquire, TooFewSpotsOrOneWallGiveNoPose) {
  std::mt19937_64 rng(34);
  const Rigid3 truth = world_from_body(rig, random_envelope_pose(rng, 100.0));
  SyntheticFrame f = synthetic_frame(rig, truth, kNoisePx, rng);
  f.per_camera[0].spots.clear();
  testing::add_random_distractors(rig, &f, 5, rng);
  EXPECT_EQ(assoc.reacquire(f.per_camera, rig.world_from_ground, &r), AssociationStatus::kLost);
  EXPECT_TRUE(r.assigned.empty());
  EXPECT_EQ(r.pose.status, PoseStatus::kInvalid);
  std::vector<DetectionResult> none(rig.cameras.size());
  EXPECT_EQ(assoc.reacquire(none, rig.world_from_ground, &r), AssociationStatus::kLost);
  // Distractors only.
  SyntheticFrame g;
  g.per_camera.resize(rig.cameras.size());
  g.truth.resize(rig.cameras.size());
  testing::add_random_distractors(rig, &g, 12, rng);
  EXPECT_EQ(assoc.reacquire(g.per_camera, rig.world_from_ground, &r), AssociationStatus::kLost);
}

}  // namespace
}  // namespace planepose::testing
