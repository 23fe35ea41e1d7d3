// Tracking a frame allocates nothing once the associator has seen its first frames
// (docs/architecture.md: no allocation per frame on the live path). Its own binary: it counts every
// allocation.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>

#include "planepose/associate.hpp"
#include "planepose/config.hpp"
#include "planepose/render.hpp"
#include "synthetic.hpp"

#include "support/count_allocations.hpp"

using planepose::testing::g_allocations;

namespace planepose {
namespace {

using testing::synthetic_frame;
using testing::SyntheticFrame;

TEST(AssociateAllocation, TrackAllocatesNothingAfterWarmUp) {
  const Config cfg = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  const Rig& rig = cfg.rig;
  std::mt19937_64 rng(41);
  // Frames of a moving vehicle, with distractors and a missing spot now and then, prepared
  // before counting; the predictions are the previous frame's truth.
  const Trajectory traj = *Trajectory::named("paper-5.2");
  std::vector<SyntheticFrame> frames;
  std::vector<Rigid3> truth;
  for (int k = 0; k < 120; ++k) {
    truth.push_back(world_from_body(rig, traj.ground_from_body(0.01 * k)));
    int n = 0;
    frames.push_back(synthetic_frame(rig, truth.back(), 0.02, rng, [&](const PredictedPixel&) {
      return !(k % 7 == 3 && n++ == 5);
    }));
    testing::add_random_distractors(rig, &frames.back(), 3, rng);
    testing::shuffle(&frames.back(), rng);
  }
  Associator assoc(rig, cfg.solver, cfg.association);
  AssociationResult r;
  for (int k = 1; k < 20; ++k)  // warm-up
    ASSERT_EQ(assoc.track(frames[static_cast<size_t>(k)].per_camera,
                          truth[static_cast<size_t>(k - 1)], &r),
              AssociationStatus::kTracked);

  // The solver's own promise first: if a PM solve allocates, tracking cannot be free of it.
  PmSolver pm(rig.target, cfg.solver);
  std::vector<WorldSpot> spots;
  for (const AssignedSpot& a : r.assigned)
    spots.push_back({a.label, a.wall, *pixel_to_world(rig, a.camera, a.pixel)});
  pm.solve(spots);
  const long before_solve = g_allocations.load();
  for (int k = 0; k < 10; ++k) pm.solve(spots);
  const long per_solve = (g_allocations.load() - before_solve) / 10;
  std::printf("PmSolver::solve: %ld allocations per call\n", per_solve);

  const long before = g_allocations.load();
  int tracked = 0;
  for (int k = 20; k < 120; ++k)
    tracked += assoc.track(frames[static_cast<size_t>(k)].per_camera,
                           truth[static_cast<size_t>(k - 1)], &r) == AssociationStatus::kTracked;
  const long allocations = g_allocations.load() - before;
  std::printf("track(): %ld allocations over 100 frames (%d tracked)\n", allocations, tracked);
  EXPECT_EQ(tracked, 100);
  // A broken precondition fails the test (a skip would read as passed).
  EXPECT_EQ(per_solve, 0) << "PmSolver::solve allocates " << per_solve
                          << " times per call, so track() cannot be allocation-free";
  EXPECT_EQ(allocations, 0);
}

long solver_allocations_per_call(const Rig& rig, const SolverOptions& solver) {
  PmSolver pm(rig.target, solver);
  std::vector<WorldSpot> spots;
  for (const PredictedSpot& s : predict_spots(rig, rig.world_from_ground))
    spots.push_back({s.label, s.wall, s.point_in_world});
  pm.solve(spots);
  const long before = g_allocations.load();
  pm.solve(spots);
  return g_allocations.load() - before;
}

TEST(AssociateAllocation, FrameTrackerProcessAllocatesNothingAfterWarmUp) {
  // Rendered frames of the paper-5.2 motion with laser flicker, so that the tracking windows,
  // the full-frame fallback and the tracking step all run; only process() is counted.
  const Config cfg = load_config(PLANEPOSE_SOURCE_DIR "/config/paper-rig.yaml");
  const Rig& rig = cfg.rig;
  RenderOptions ro = cfg.simulation.render_options();
  ro.noise_bank_log2 = 18;
  ro.drop_probability = 0.05;
  ro.glints.count = 4;
  ro.glints.probability = 0.5;
  Renderer renderer(rig, ro, 3);
  const Trajectory traj = *Trajectory::named("paper-5.2");
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(rig, traj.ground_from_body(static_cast<double>(t) * 1e-9));
  };
  std::vector<std::vector<uint8_t>> bytes;
  std::vector<ImageView> views;
  for (const Camera& c : rig.cameras) {
    bytes.emplace_back(static_cast<size_t>(c.model.width) * c.model.height);
    views.push_back(
        {bytes.back().data(), c.model.width, c.model.height, c.model.width, PixelFormat::kMono8});
  }
  FrameTracker tracker(rig, cfg.detector, cfg.solver, cfg.association);
  const int64_t period = frame_period_ns(rig.cameras.front().rate_hz);
  long allocations = 0;
  int full_frames = 0, tracked = 0;
  for (int k = 0; k < 160; ++k) {
    for (size_t c = 0; c < rig.cameras.size(); ++c)
      ASSERT_EQ(renderer.render(static_cast<int>(c), k * period, pose, views[c]),
                RenderStatus::kOk);
    const long before = g_allocations.load();
    const TrackResult& r = tracker.process(views, k * period + period / 4);
    if (k >= 60) {  // warm-up: the first frames size every buffer
      allocations += g_allocations.load() - before;
      for (char f : r.full_frame) full_frames += f;
      tracked += r.association.status == AssociationStatus::kTracked;
    }
  }
  std::printf(
      "FrameTracker::process: %ld allocations over 100 frames (%d tracked, %d full-frame "
      "fallbacks)\n",
      allocations, tracked, full_frames);
  EXPECT_EQ(tracked, 100);
  EXPECT_GT(full_frames, 0);
  const long per_solve = solver_allocations_per_call(rig, cfg.solver);
  EXPECT_EQ(per_solve, 0) << "PmSolver::solve allocates " << per_solve
                          << " times per call, so process() cannot be allocation-free";
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace planepose
