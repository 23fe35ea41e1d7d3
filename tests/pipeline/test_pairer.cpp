// The pairing policy without threads (pairer.hpp): frames, lost flags and a clock in, decisions
// out, for every branch the solve stage takes: partners, late partners and deadlines, a replay
// that never drops, lost cameras, out-of-order arrival, duplicates, timestamp jumps, the live
// start, the stop, and rigs of 2 to 4 cameras.
#include <gtest/gtest.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "planepose/pairer.hpp"
#include "planepose/pipeline.hpp"
#include "support/rigs.hpp"

namespace planepose {
namespace {

constexpr int64_t kPeriod = 10'000'000;  // 100 Hz
constexpr int64_t kTol = 500'000;        // pairing.tolerance_us 500
constexpr int64_t kWait = 25'000'000;    // max_wait_periods 2.5
constexpr int64_t kT0 = 1'000'000'000;
constexpr int64_t kHost = 5'000'000;  // frame complete on the host this long after its trigger

// A rig of `n` cameras and what the solve thread would see of them.
class PairerTest : public ::testing::Test {
 protected:
  void make(int n, bool realtime = true) {
    pairer_ = std::make_unique<Pairer>(Pairer::Options{n, kTol, kWait, realtime});
    cams_.assign(static_cast<size_t>(n), Pairer::Camera{});
    // Every camera streams from before the instants the tests use (the start gate apart).
    for (Pairer::Camera& c : cams_) c.first_ns = 0;
  }
  void head(int c, int64_t t_ns, int32_t recorded = -1) {
    Pairer::Camera& k = cams_[static_cast<size_t>(c)];
    k.has_head = true;
    k.head_ns = t_ns;
    k.head_host_ns = t_ns + kHost;
    k.head_recorded = recorded;
  }
  void empty(int c) { cams_[static_cast<size_t>(c)].has_head = false; }
  Pairer::Camera& cam(int c) { return cams_[static_cast<size_t>(c)]; }
  PairDecision decide(int64_t now_ns) {
    view_.cameras = cams_;
    view_.now_ns = now_ns;
    return pairer_->decide(view_);
  }
  // Does what the decision says to the heads it names, as the pipeline does.
  void apply(const PairDecision& d) {
    if (d.action == PairAction::kSolve || d.action == PairAction::kDropLate ||
        d.action == PairAction::kDropAfterStop || d.action == PairAction::kDropBeforeStart)
      for (size_t c = 0; c < cams_.size(); ++c)
        if (d.cameras >> c & 1) cams_[c].has_head = false;
  }
  void expect(const PairDecision& d, PairAction action, uint32_t cameras, int64_t instant_ns) {
    EXPECT_EQ(to_string(d.action), std::string(to_string(action)));
    EXPECT_EQ(d.cameras, cameras);
    EXPECT_EQ(d.instant_ns, instant_ns);
  }

  std::unique_ptr<Pairer> pairer_;
  std::vector<Pairer::Camera> cams_;
  Pairer::View view_;
};

TEST_F(PairerTest, NothingQueuedIsIdle) {
  make(2);
  EXPECT_EQ(decide(kT0).action, PairAction::kIdle);
}

TEST_F(PairerTest, PartnersWithinToleranceSolveAsOneInstant) {
  make(2);
  head(0, kT0);
  head(1, kT0 + kTol);  // at the tolerance: still one instant
  const PairDecision d = decide(kT0 + kHost);
  expect(d, PairAction::kSolve, 0b11, kT0);
  EXPECT_EQ(pairer_->last_solved_ns(), kT0);
}

TEST_F(PairerTest, LatePartnerIsWaitedForUntilTheDeadlineThenDroppedAsLate) {
  make(2);
  head(0, kT0);
  const int64_t deadline = kT0 + kHost + kWait;
  PairDecision d = decide(kT0 + kHost);
  expect(d, PairAction::kWait, 0, kT0);
  EXPECT_EQ(d.wait_ns, kWait);
  EXPECT_EQ(d.replay_waiting_ns, INT64_MIN);
  d = decide(deadline - 1);
  expect(d, PairAction::kWait, 0, kT0);
  EXPECT_EQ(d.wait_ns, 1);
  d = decide(deadline);  // no time left: solved without camera 1
  expect(d, PairAction::kSolve, 0b01, kT0);
  apply(d);
  head(1, kT0 + 100);  // its frame of that instant comes after all
  d = decide(deadline + 1);
  expect(d, PairAction::kDropLate, 0b10, kT0 + 100);
  apply(d);
  EXPECT_EQ(decide(deadline + 1).action, PairAction::kIdle);
}

TEST_F(PairerTest, PartnerBeforeTheDeadlinePairs) {
  make(2);
  head(0, kT0);
  EXPECT_EQ(decide(kT0 + kHost).action, PairAction::kWait);
  head(1, kT0 - 200);  // the older head now sets the instant
  expect(decide(kT0 + kHost + kWait - 1), PairAction::kSolve, 0b11, kT0 - 200);
}

TEST_F(PairerTest, NewerHeadMeansNoFrameForTheInstant) {
  make(2);
  head(0, kT0);
  head(1, kT0 + kTol + 1);               // just outside: the next instant
  PairDecision d = decide(kT0 + kHost);  // no wait: camera 1 has moved on
  expect(d, PairAction::kSolve, 0b01, kT0);
  apply(d);
  expect(decide(kT0 + kHost), PairAction::kWait, 0, kT0 + kTol + 1);
}

TEST_F(PairerTest, OutOfOrderArrivalPairsByTimestamp) {
  make(3);
  // Camera 2's frame of the instant arrives first, camera 0's of the next instant already sits
  // behind its own frame of this one; camera 1 arrives last.
  head(2, kT0 + 30);
  EXPECT_EQ(decide(kT0 + kHost).action, PairAction::kWait);
  head(0, kT0);
  EXPECT_EQ(decide(kT0 + kHost).action, PairAction::kWait);
  head(1, kT0 - 40);
  PairDecision d = decide(kT0 + kHost);
  expect(d, PairAction::kSolve, 0b111, kT0 - 40);
  apply(d);
  head(1, kT0 + kPeriod);
  head(0, kT0 + kPeriod + 10);
  head(2, kT0 + kPeriod - 10);
  expect(decide(kT0 + kPeriod + kHost), PairAction::kSolve, 0b111, kT0 + kPeriod - 10);
}

TEST_F(PairerTest, TwoFramesOfOneInstantFromOneCamera) {
  make(2);
  head(0, kT0);
  head(1, kT0);
  PairDecision d = decide(kT0 + kHost);
  expect(d, PairAction::kSolve, 0b11, kT0);
  apply(d);
  head(0, kT0 + 300);  // a second frame for the instant solved: late, never an instant of its own
  d = decide(kT0 + kHost);
  expect(d, PairAction::kDropLate, 0b01, kT0 + 300);
  apply(d);
  head(0, kT0 + kPeriod);
  head(1, kT0 + kPeriod);
  expect(decide(kT0 + kPeriod + kHost), PairAction::kSolve, 0b11, kT0 + kPeriod);
}

TEST_F(PairerTest, LateDropTakesEveryHeadOfSolvedInstants) {
  make(3);
  head(0, kT0);
  head(1, kT0);
  head(2, kT0 + kPeriod);
  PairDecision d = decide(kT0 + kHost);
  expect(d, PairAction::kSolve, 0b011, kT0);
  apply(d);
  head(0, kT0 - kPeriod);  // older still: late too, and one drop takes both
  head(1, kT0 + kTol);
  expect(decide(kT0 + kHost), PairAction::kDropLate, 0b011, kT0 - kPeriod);
}

TEST_F(PairerTest, TimestampsThatJumpForwardPairAsNewInstants) {
  make(2);
  head(0, kT0);
  head(1, kT0);
  apply(decide(kT0 + kHost));
  const int64_t jump = kT0 + 1000 * kPeriod;  // no instant in between: no gap is invented
  head(0, jump);
  head(1, jump + 10);
  expect(decide(jump + kHost), PairAction::kSolve, 0b11, jump);
}

TEST_F(PairerTest, TimestampsThatJumpBackAreLateUntilTheyPassTheLastInstant) {
  make(2);
  head(0, kT0);
  head(1, kT0);
  apply(decide(kT0 + kHost));
  // A camera clock reset: every frame up to the last instant solved is late (the pairing keeps
  // instants in order), the first one past it pairs again.
  for (int64_t t = kT0 - 90 * kPeriod; t <= kT0; t += 45 * kPeriod) {
    head(0, t);
    head(1, t);
    const PairDecision d = decide(kT0 + kHost);
    expect(d, PairAction::kDropLate, 0b11, t);
    apply(d);
  }
  // Back before the instant the cameras started streaming at (first_ns 0 here).
  head(0, -kPeriod);
  head(1, -kPeriod);
  expect(decide(kT0 + kHost), PairAction::kDropBeforeStart, 0b11, -kPeriod);
  apply(decide(kT0 + kHost));
  head(0, kT0 + kTol + 1);
  head(1, kT0 + kTol + 1);
  expect(decide(kT0 + kHost), PairAction::kSolve, 0b11, kT0 + kTol + 1);
}

TEST_F(PairerTest, LostCameraIsNotWaitedFor) {
  make(2);
  head(0, kT0);
  EXPECT_EQ(decide(kT0 + kHost).action, PairAction::kWait);
  cam(1).lost = true;  // lost in the middle of the instant's wait
  PairDecision d = decide(kT0 + kHost + 1);
  expect(d, PairAction::kSolve, 0b01, kT0);
  apply(d);
  // Reconnected: waited for again.
  cam(1).lost = false;
  head(0, kT0 + kPeriod);
  EXPECT_EQ(decide(kT0 + kPeriod + kHost).action, PairAction::kWait);
}

TEST_F(PairerTest, LostCameraWithAQueuedFrameStillPairs) {
  make(2);
  head(0, kT0);
  head(1, kT0);
  cam(1).lost = true;  // its last frame was queued before the loss
  expect(decide(kT0 + kHost), PairAction::kSolve, 0b11, kT0);
}

TEST_F(PairerTest, FourCamerasOneMissingWaitsThenSolvesWithThree) {
  make(4);
  head(0, kT0);
  head(1, kT0 + 100);
  head(3, kT0 - 100);
  PairDecision d = decide(kT0 + kHost);
  expect(d, PairAction::kWait, 0, kT0 - 100);
  EXPECT_EQ(d.wait_ns, kWait - 100);  // the deadline runs from the oldest head's arrival
  d = decide(kT0 - 100 + kHost + kWait);
  expect(d, PairAction::kSolve, 0b1011, kT0 - 100);
  apply(d);
  head(2, kT0 + 50);
  expect(decide(kT0 + kWait), PairAction::kDropLate, 0b0100, kT0 + 50);
}

TEST_F(PairerTest, FourCamerasTwoLostSolveWithTheOthers) {
  make(4);
  cam(0).lost = true;
  cam(2).lost = true;
  head(1, kT0);
  head(3, kT0);
  expect(decide(kT0 + kHost), PairAction::kSolve, 0b1010, kT0);
}

TEST_F(PairerTest, DrainingSolvesWithoutWaiting) {
  make(3);
  head(0, kT0);
  view_.draining = true;
  expect(decide(kT0 + kHost), PairAction::kSolve, 0b001, kT0);
}

// --- the live start ---

TEST_F(PairerTest, LiveStartWaitsForACameraNotStreamingThenDropsBeforeStart) {
  make(2);
  cam(1).first_ns = INT64_MIN;  // not streaming yet
  head(0, kT0);
  PairDecision d = decide(kT0 + kHost);
  expect(d, PairAction::kWait, 0, kT0);
  EXPECT_EQ(d.wait_ns, kWait);
  d = decide(kT0 + kHost + kWait);
  expect(d, PairAction::kDropBeforeStart, 0b01, kT0);
  EXPECT_EQ(pairer_->start_ns(), INT64_MIN);
  apply(d);
  // Camera 1 starts one instant later than camera 0: the instants before it are left out.
  cam(0).first_ns = kT0;
  cam(1).first_ns = kT0 + 2 * kPeriod;
  head(0, kT0 + kPeriod);
  head(1, kT0 + 2 * kPeriod);
  d = decide(kT0 + 2 * kPeriod + kHost);
  EXPECT_EQ(pairer_->start_ns(), kT0 + 2 * kPeriod);
  expect(d, PairAction::kDropBeforeStart, 0b01, kT0 + kPeriod);
  apply(d);
  head(0, kT0 + 2 * kPeriod - kTol);  // at the start's tolerance: published
  expect(decide(kT0 + 2 * kPeriod + kHost), PairAction::kSolve, 0b11, kT0 + 2 * kPeriod - kTol);
}

TEST_F(PairerTest, LiveStartDropsEveryHeadUpToTheInstant) {
  make(3);
  cam(2).first_ns = INT64_MIN;
  head(0, kT0);
  head(1, kT0 + kTol);
  view_.draining = true;  // a stop before every camera streamed: no wait
  expect(decide(kT0), PairAction::kDropBeforeStart, 0b011, kT0);
}

TEST_F(PairerTest, ReplayHasNoStartGate) {
  make(2, false);
  cam(1).first_ns = INT64_MIN;
  head(0, kT0);
  head(1, kT0);
  expect(decide(0), PairAction::kSolve, 0b11, kT0);
}

// --- a replay: waited for, never dropped for time ---

TEST_F(PairerTest, ReplayWaitsForAPartnerWhateverTheClock) {
  make(2, false);
  head(0, kT0);
  for (const int64_t now : {int64_t{0}, kT0 + 100 * kWait, INT64_MAX / 2}) {
    const PairDecision d = decide(now);
    expect(d, PairAction::kWait, 0, kT0);
    EXPECT_EQ(d.replay_waiting_ns, kT0);
    EXPECT_EQ(d.wait_ns, 1'000'000);
  }
  // The source has finished, but camera 1's detection stage holds a frame of this instant (or
  // a later one): still waited for as a partner.
  view_.source_finished = true;
  cam(1).detecting_ns = kT0;
  EXPECT_EQ(decide(0).replay_waiting_ns, kT0);
  cam(1).detecting_ns = Pairer::kIdle;
  // A frame in its detection input, or published after the look, may be of an earlier
  // instant: waited for before anything else.
  for (bool* on : {&cam(1).queued, &cam(1).head_after}) {
    *on = true;
    const PairDecision d = decide(0);
    EXPECT_EQ(d.action, PairAction::kWait);
    EXPECT_EQ(d.replay_waiting_ns, INT64_MIN);
    *on = false;
  }
  // Nothing more can come: solved without it.
  expect(decide(0), PairAction::kSolve, 0b01, kT0);
}

// An image folder whose camera 1 has no frames for a stretch (it was missing from the live run
// those instants): the source blocks on camera 0's full queue, so "finished" never comes. The
// source's promise that every frame before a later timestamp was delivered ends the wait.
TEST_F(PairerTest, ReplayStopsWaitingOnceTheSourceHasDeliveredPastTheInstant) {
  make(2, false);
  head(0, kT0);
  for (const int64_t before : {INT64_MIN, kT0, kT0 + kTol}) {  // a partner may still come
    view_.delivered_before_ns = before;
    const PairDecision d = decide(0);
    expect(d, PairAction::kWait, 0, kT0);
    EXPECT_EQ(d.replay_waiting_ns, kT0) << before;
  }
  // Past the tolerance, but a frame is still on its way through camera 1's detection: waited.
  view_.delivered_before_ns = kT0 + kTol + 1;
  cam(1).detecting_ns = kT0;
  EXPECT_EQ(decide(0).replay_waiting_ns, kT0);
  cam(1).detecting_ns = Pairer::kIdle;
  expect(decide(0), PairAction::kSolve, 0b01, kT0);
  // The partner of the next instant is waited for again until the source has passed it.
  head(0, kT0 + kPeriod);
  EXPECT_EQ(decide(0).action, PairAction::kWait);
  view_.delivered_before_ns = kT0 + kPeriod + kTol + 1;
  expect(decide(0), PairAction::kSolve, 0b01, kT0 + kPeriod);
}

TEST_F(PairerTest, ReplayWaitsForAnEarlierFrameStillInDetection) {
  make(3, false);
  head(0, kT0);
  head(1, kT0);
  // Camera 2 has nothing at its head, but its detection stage holds a frame of an earlier
  // instant: solving this one first would make that frame late.
  cam(2).detecting_ns = kT0 - kPeriod;
  view_.source_finished = true;
  PairDecision d = decide(0);
  expect(d, PairAction::kWait, 0, kT0);
  EXPECT_EQ(d.replay_waiting_ns, INT64_MIN);  // not a partner wait
  // The live run solved this instant without camera 2 (recorded): the earlier frame is still
  // waited for, a frame of this instant is not.
  head(0, kT0, 0b011);
  head(1, kT0, 0b011);
  EXPECT_EQ(decide(0).action, PairAction::kWait);
  cam(2).detecting_ns = kT0 + kPeriod;  // a newer one
  expect(decide(0), PairAction::kSolve, 0b011, kT0);
}

TEST_F(PairerTest, ReplayFollowsTheLiveRunsPairing) {
  make(3, false);
  // Recorded: solved with cameras 0 and 2; camera 1 is not waited for although the source
  // still delivers.
  head(0, kT0, 0b101);
  head(2, kT0, 0b101);
  expect(decide(0), PairAction::kSolve, 0b101, kT0);
  // Recorded with camera 1: it is waited for.
  head(0, kT0 + kPeriod, 0b111);
  head(2, kT0 + kPeriod, 0b111);
  const PairDecision d = decide(0);
  expect(d, PairAction::kWait, 0, kT0 + kPeriod);
  EXPECT_EQ(d.replay_waiting_ns, kT0 + kPeriod);
}

TEST_F(PairerTest, ReplayLostCameraIsNotWaitedFor) {
  make(2, false);
  head(0, kT0);
  cam(1).lost = true;
  expect(decide(0), PairAction::kSolve, 0b01, kT0);
}

// --- the stop ---

TEST_F(PairerTest, StopLeavesTheHeadInstantAndLaterOutWhole) {
  make(3);
  head(0, kT0);
  head(1, kT0);
  head(2, kT0);
  apply(decide(kT0 + kHost));
  head(0, kT0 + kPeriod);
  head(1, kT0 + kPeriod + kTol);
  head(2, kT0 + 2 * kPeriod);
  view_.stop_requested = true;
  PairDecision d = decide(kT0 + kPeriod + kHost);
  EXPECT_EQ(pairer_->stop_boundary_ns(), kT0 + kPeriod);
  expect(d, PairAction::kDropAfterStop, 0b111, kT0 + kPeriod);
  EXPECT_TRUE(pairer_->not_before(kT0 + kPeriod - kTol, pairer_->stop_boundary_ns()));
  EXPECT_FALSE(pairer_->not_before(kT0 + kPeriod - kTol - 1, pairer_->stop_boundary_ns()));
  apply(d);
  // Chosen once.
  head(0, kT0 + 5 * kPeriod);
  d = decide(kT0 + 5 * kPeriod);
  EXPECT_EQ(pairer_->stop_boundary_ns(), kT0 + kPeriod);
  expect(d, PairAction::kDropAfterStop, 0b001, kT0 + 5 * kPeriod);
}

TEST_F(PairerTest, StopWithNothingQueuedEndsAfterTheLastInstant) {
  make(2);
  head(0, kT0);
  head(1, kT0);
  apply(decide(kT0 + kHost));
  view_.stop_requested = true;
  EXPECT_EQ(decide(kT0 + kHost).action, PairAction::kIdle);
  EXPECT_EQ(pairer_->stop_boundary_ns(), kT0 + 2 * kTol + 1);
  // A frame of the instant just solved is still late, one of the next is after the stop.
  head(0, kT0 + kTol);
  EXPECT_EQ(decide(kT0 + kHost).action, PairAction::kDropLate);
  apply(decide(kT0 + kHost));
  head(1, kT0 + kTol + 1);
  EXPECT_EQ(decide(kT0 + kHost).action, PairAction::kDropAfterStop);
}

TEST_F(PairerTest, StopBeforeAnyFrameTakesNone) {
  make(2);
  view_.stop_requested = true;
  EXPECT_EQ(decide(0).action, PairAction::kIdle);
  head(0, INT64_MIN / 2);
  expect(decide(0), PairAction::kDropAfterStop, 0b01, INT64_MIN / 2);
}

// --- the helpers the detection and source threads use ---

TEST_F(PairerTest, InstantChecks) {
  make(2);
  EXPECT_TRUE(pairer_->same_instant(kT0, kT0 + kTol));
  EXPECT_TRUE(pairer_->same_instant(kT0 + kTol, kT0));
  EXPECT_FALSE(pairer_->same_instant(kT0, kT0 - kTol - 1));
  // A detection stage that fell behind skips frames of instants already solved.
  EXPECT_TRUE(pairer_->solved(kT0 + kTol, kT0));
  EXPECT_FALSE(pairer_->solved(kT0 + kTol + 1, kT0));
  EXPECT_FALSE(pairer_->solved(kT0, INT64_MIN));      // nothing solved yet
  EXPECT_FALSE(pairer_->not_before(kT0, INT64_MAX));  // no stop yet
}

TEST(Pairer, CameraCountIsCheckedAtStartUp) {
  EXPECT_NO_THROW(Pairer({Pairer::kMaxCameras, kTol, kWait, true}));
  try {
    Pairer p({Pairer::kMaxCameras + 1, kTol, kWait, true});
    FAIL() << "32 cameras accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("32 cameras"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("at most 31"), std::string::npos) << e.what();
  }
}

TEST(Pairer, ThirtyOneCamerasPairInOneInstant) {
  Pairer p({Pairer::kMaxCameras, kTol, kWait, true});
  std::vector<Pairer::Camera> cams(Pairer::kMaxCameras);
  for (Pairer::Camera& c : cams) {
    c.has_head = true;
    c.head_ns = kT0;
    c.first_ns = 0;
  }
  Pairer::View v;
  v.cameras = cams;
  const PairDecision d = p.decide(v);
  EXPECT_EQ(d.action, PairAction::kSolve);
  EXPECT_EQ(d.cameras, 0x7fffffffu);
}

// The limit as a user meets it: a rig with more cameras is refused when the pipeline is made.
TEST(Pairer, PipelineRefusesARigBeyondTheLimit) {
  struct NoSink final : PoseSink {
    void on_pose(const PoseOutput&) override {}
    void on_health(const HealthSnapshot&) override {}
  } sink;
  Rig rig = testing::make_rig();
  while (static_cast<int>(rig.cameras.size()) <= Pairer::kMaxCameras)
    rig.cameras.push_back(rig.cameras[rig.cameras.size() % 2]);
  try {
    Pipeline p(rig, {}, {}, {}, {}, &sink);
    FAIL() << "a rig of 32 cameras accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the rig has 32 cameras"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace planepose
