// The LCM edge over real multicast, in a private network namespace (docs/network.md):
// LcmPublisher -> udpm -> PoseListener with the simulator's truth, the spots and health
// channels, lcm-logger recording our channels, and `planepose listen` end to end.
#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "expect_errors.hpp"
#include "lcmio_test_util.hpp"
#include "planepose/imageio.hpp"
#include "planepose/lcmio.hpp"
#include "planepose/report.hpp"
#include "support/json.hpp"
#include "support/live_test.hpp"
#include "support/scratch.hpp"

extern char** environ;

namespace planepose {
namespace {

using Clock = std::chrono::steady_clock;
constexpr int64_t kPeriodNs = 10'000'000;  // 100 Hz

// Every message on the channels matching `regex`, raw, recorded on a thread of its own.
class ChannelRecorder {
 public:
  ChannelRecorder(const std::string& url, const std::string& regex) {
    lcm_ = lcm_create(url.c_str());
    if (lcm_ == nullptr) throw std::runtime_error("lcm_create failed for " + url);
    lcm_subscription_t* s = lcm_subscribe(lcm_, regex.c_str(), &ChannelRecorder::on_message, this);
    lcm_subscription_set_queue_capacity(s, 4096);
    thread_ = std::thread([this] {
      while (running_) lcm_handle_timeout(lcm_, 20);
    });
  }
  ~ChannelRecorder() {
    running_ = false;
    thread_.join();
    lcm_destroy(lcm_);
  }
  std::vector<std::vector<uint8_t>> messages(const std::string& channel) const {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = messages_.find(channel);
    return it == messages_.end() ? std::vector<std::vector<uint8_t>>{} : it->second;
  }
  size_t count(const std::string& channel) const { return messages(channel).size(); }

 private:
  static void on_message(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
    auto* self = static_cast<ChannelRecorder*>(user);
    const auto* p = static_cast<const uint8_t*>(rbuf->data);
    std::lock_guard<std::mutex> lock(self->mu_);
    self->messages_[channel].emplace_back(p, p + rbuf->data_size);
  }
  lcm_t* lcm_ = nullptr;
  std::atomic<bool> running_{true};
  std::thread thread_;
  mutable std::mutex mu_;
  std::map<std::string, std::vector<std::vector<uint8_t>>> messages_;
};

template <class Msg>
Msg decode(const std::vector<uint8_t>& b) {
  Msg m{};
  EXPECT_EQ(m.decode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()))
      << Msg::getTypeName();
  return m;
}

template <class Msg>
void publish_raw(lcm_t* lcm, const std::string& channel, const Msg& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  ASSERT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  ASSERT_EQ(lcm_publish(lcm, channel.c_str(), buf.data(), static_cast<unsigned>(buf.size())), 0);
}

template <class Pred>
bool wait_for(Pred pred, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

// The run every live test replays: `instants` instants at 100 Hz, the truth of each (as
// `planepose sim` publishes it) and the pose of each but the `lost` ones, whose mid-exposure is
// 2 ms before its publication; a health snapshot every 50 instants.
struct RunPlan {
  int64_t instants = 205;
  int64_t lost_first = 120, lost_count = 5;  // instants without a pose (an injected seq gap)
  int64_t seq_offset = 1000;                 // pose seq = instant + offset (truth seq = instant)
  bool truth = true;
  bool health = true;
  bool is_lost(int64_t k) const { return k >= lost_first && k < lost_first + lost_count; }
};

struct RunResult {
  std::vector<int64_t> t_ns;  // mid-exposure of each instant
  int64_t poses = 0, ok = 0, degraded = 0, invalid = 0, spots = 0, health = 0;
  ErrorAccumulator errors;  // the injected errors of the OK poses
  std::vector<HealthSnapshot> snapshots;
};

RunResult publish_run(const RunPlan& plan, LcmPublisher* pub, lcm_t* truth_lcm,
                      const std::string& truth_channel) {
  RunResult r;
  const int64_t t0 = testing::now_realtime_ns() - 2'000'000 + 123;  // not on a microsecond
  const auto start = Clock::now();
  for (int64_t k = 0; k < plan.instants; ++k) {
    std::this_thread::sleep_until(start + std::chrono::nanoseconds(k * kPeriodNs));
    const int64_t t_ns = t0 + k * kPeriodNs;
    r.t_ns.push_back(t_ns);
    if (plan.truth) publish_raw(truth_lcm, truth_channel, testing::make_truth(k, t_ns));
    if (plan.health && k % 50 == 0) {
      r.snapshots.push_back(testing::make_health(2, 3, testing::now_realtime_ns()));
      r.snapshots.back().message = "snapshot " + std::to_string(k);
      pub->on_health(r.snapshots.back());
      ++r.health;
    }
    if (plan.is_lost(k)) continue;
    const PoseOutput p = testing::make_pose(k + plan.seq_offset, k, t_ns);
    pub->on_pose(p);
    ++r.poses;
    for (const CameraSpots& c : p.cameras) r.spots += c.present ? 1 : 0;
    switch (p.status) {
      case PoseStatus::kOk:
        ++r.ok;
        r.errors.add(testing::injected_error(k));
        break;
      case PoseStatus::kDegraded:
        ++r.degraded;
        break;
      case PoseStatus::kInvalid:
        ++r.invalid;
        break;
    }
  }
  return r;
}

// publish_run with a publisher and a truth LCM of its own (what a CLI test publishes to the
// listen process it spawned).
RunResult publish_run(const RunPlan& plan, const LcmOptions& lcm, const Rig& rig) {
  LcmPublisher pub(lcm, rig);
  lcm_t* truth_lcm = lcm_create(lcm.url.c_str());
  if (!truth_lcm) {
    ADD_FAILURE() << "lcm_create(" << lcm.url << ") failed";
    return {};
  }
  RunResult run = publish_run(plan, &pub, truth_lcm, lcm.truth_channel);
  lcm_destroy(truth_lcm);
  return run;
}

TEST(LcmLive, PublisherToListenerWithTruth) {
  REQUIRE_NETNS();
  const Rig rig = testing::make_rig();
  const LcmOptions lcm;  // udpm://239.255.76.67:7667?ttl=0, PLANEPOSE_*
  PoseListener listener(lcm, "", true);
  listener.start();
  ChannelRecorder recorder(lcm.url, "PLANEPOSE_(SPOTS|HEALTH)");
  LcmPublisher pub(lcm, rig);
  lcm_t* truth_lcm = lcm_create(lcm.url.c_str());
  ASSERT_NE(truth_lcm, nullptr);

  const RunPlan plan;
  const RunResult run = publish_run(plan, &pub, truth_lcm, lcm.truth_channel);
  lcm_destroy(truth_lcm);

  ASSERT_TRUE(wait_for(
      [&] {
        const ListenSummary s = listener.summary();
        return s.poses == run.poses && s.truths == plan.instants &&
               recorder.count(lcm.spots_channel) == static_cast<size_t>(run.spots);
      },
      5.0))
      << "poses " << listener.summary().poses << "/" << run.poses << ", truths "
      << listener.summary().truths << "/" << plan.instants << ", spots "
      << recorder.count(lcm.spots_channel) << "/" << run.spots;
  listener.stop();
  const ListenSummary s = listener.summary();

  // Everything arrived, nothing failed.
  const LcmPublisher::Counters c = pub.counters();
  EXPECT_EQ(c.poses, 200);
  EXPECT_EQ(c.spots, run.spots);
  EXPECT_EQ(c.health, 5);
  EXPECT_EQ(c.failures, 0);
  EXPECT_EQ(s.poses, 200);
  EXPECT_EQ(s.ok, run.ok);
  EXPECT_EQ(s.degraded, run.degraded);
  EXPECT_EQ(s.invalid, run.invalid);
  EXPECT_GT(s.degraded, 0);
  EXPECT_GT(s.invalid, 0);
  EXPECT_EQ(s.decode_errors, 0);

  // The injected seq gap, found once, and the rate from the utimes: 200 poses over 2.04 s of
  // instants spaced 10 ms (100 Hz with 5 missing).
  EXPECT_EQ(s.gaps, 1);
  EXPECT_EQ(s.missing, 5);
  const int64_t u_first = run.t_ns.front() / 1000, u_last = run.t_ns.back() / 1000;
  EXPECT_EQ(s.first_utime, u_first);
  EXPECT_EQ(s.last_utime, u_last);
  EXPECT_NEAR(s.rate_hz, 199.0 * 1e6 / static_cast<double>(u_last - u_first), 1e-9);
  EXPECT_NEAR(s.rate_hz * 204.0 / 199.0, 100.0, 0.01);

  // Latency: mid-exposure 2 ms before the publication was due, plus the sleep's lateness. No
  // upper bound: that lateness is the machine's (this test runs beside others; under TSan a
  // p50 of 10.9 ms and a p99 of 243 ms were seen), not the publisher's or the listener's.
  EXPECT_GE(s.latency_p50_ms, 1.99);
  EXPECT_GE(s.latency_p99_ms, s.latency_p50_ms);
  EXPECT_GE(s.latency_max_ms, s.latency_p99_ms);
  std::printf("live: %lld poses, rate %.4f Hz, latency p50 %.3f p99 %.3f max %.3f ms\n",
              static_cast<long long>(s.poses), s.rate_hz, s.latency_p50_ms, s.latency_p99_ms,
              s.latency_max_ms);

  // Truth: every pose met the truth of its utime; the errors are the injected ones.
  EXPECT_EQ(s.truths, plan.instants);
  EXPECT_EQ(s.truth_matched, 200);
  EXPECT_EQ(s.errors.samples, run.ok);
  testing::expect_error_stats_near(s.errors, run.errors.stats(), 1e-9);
  EXPECT_NEAR(s.errors.max[kXmm], 0.5, 1e-9);

  // Health: counted by the listener, and every field decodes as sent.
  EXPECT_EQ(s.health_messages, 5);
  EXPECT_EQ(s.health_state, health_t::DEGRADED);
  EXPECT_EQ(s.health_message, "snapshot 200");
  const auto health = recorder.messages(lcm.health_channel);
  ASSERT_EQ(health.size(), 5u);
  for (size_t i = 0; i < health.size(); ++i) {
    const health_t got = decode<health_t>(health[i]);
    health_t want_h{};
    to_lcm(run.snapshots[i], &want_h);
    EXPECT_EQ(got.utime, want_h.utime);
    EXPECT_EQ(got.num_cameras, 2);
    EXPECT_EQ(got.num_stages, 3);
    EXPECT_EQ(got.camera_id[1], "cam2");
    EXPECT_EQ(got.drops[1], want_h.drops[1]);
    EXPECT_EQ(got.stage_name[2], "stage2");
    EXPECT_EQ(got.message, want_h.message);
  }

  // Spots: one message per present camera of each pose, named by the rig's camera ids.
  const auto spots = recorder.messages(lcm.spots_channel);
  std::map<std::string, int> per_camera;
  for (const auto& b : spots) {
    const spots_t m = decode<spots_t>(b);
    ++per_camera[m.camera_id];
    EXPECT_EQ(m.num_spots, 16);
    const int64_t k = m.seq - plan.seq_offset;
    ASSERT_GE(k, 0);
    ASSERT_LT(k, plan.instants);
    EXPECT_EQ(m.utime, run.t_ns[static_cast<size_t>(k)] / 1000);
    EXPECT_EQ(m.frame_timestamp_ns, run.t_ns[static_cast<size_t>(k)] - 2'500'000);
  }
  EXPECT_EQ(per_camera["cam1"], 200);
  EXPECT_EQ(per_camera["cam2"], run.spots - 200);
}

TEST(LcmLive, ListenerOnAnotherChannelIgnoresThePoseChannel) {
  REQUIRE_NETNS();
  const Rig rig = testing::make_rig();
  LcmOptions lcm;
  PoseListener other(lcm, "PLANEPOSE_POSE_B", false);
  other.start();
  PoseListener main_channel(lcm, "", false);
  main_channel.start();
  LcmPublisher pub(lcm, rig);
  LcmOptions b = lcm;
  b.pose_channel = "PLANEPOSE_POSE_B";
  b.spots_channel = "PLANEPOSE_SPOTS_B";
  b.health_channel = "PLANEPOSE_HEALTH_B";
  LcmPublisher pub_b(b, rig);
  RunPlan plan;
  plan.instants = 30;
  plan.lost_count = 0;
  plan.truth = false;
  plan.health = false;
  publish_run(plan, &pub, nullptr, "");
  plan.instants = 10;
  publish_run(plan, &pub_b, nullptr, "");
  ASSERT_TRUE(wait_for([&] { return main_channel.summary().poses == 30; }, 5.0));
  ASSERT_TRUE(wait_for([&] { return other.summary().poses == 10; }, 5.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(main_channel.summary().poses, 30);
  EXPECT_EQ(other.summary().poses, 10);
  EXPECT_EQ(other.summary().decode_errors, 0);
  EXPECT_EQ(other.summary().truth_matched, 0);
}

// The rig message: out at the publisher's start, then before every health message, with the
// rig's walls, cameras, disks and frames, the daemon's version and its config's hash; and the
// version in every health_t. The listener keeps the last one.
TEST(LcmLive, RigMessageAtStartAndWithEveryHealth) {
  REQUIRE_NETNS();
  Rig rig = testing::make_rig();
  rig.site_from_world = Rigid3{rot_x(deg_to_rad(90.0)), Vec3(-1000, 250, 30)};
  rig.site_north_azimuth_deg = 20.0;
  LcmOptions lcm;
  lcm.source_id = "VEHICLE-R";
  PoseListener listener(lcm, "", false);
  listener.start();
  const rig_t description = rig_message(rig, lcm, "planepose 9.8.7 (commit test)", "a: 1\n");
  LcmPublisher pub(lcm, rig, &description);
  ASSERT_TRUE(wait_for([&] { return listener.summary().rig_messages == 1; }, 5.0));
  for (int i = 0; i < 2; ++i) pub.on_health(testing::make_health(2, 3, testing::now_realtime_ns()));
  ASSERT_TRUE(wait_for([&] { return listener.summary().health_messages == 2; }, 5.0));
  const ListenSummary s = listener.summary();
  EXPECT_EQ(s.rig_messages, 3);
  EXPECT_EQ(pub.counters().rigs, 3);
  const rig_t& r = s.rig;
  EXPECT_EQ(r.source_id, "VEHICLE-R");
  EXPECT_EQ(r.version, "planepose 9.8.7 (commit test)");
  EXPECT_EQ(r.config_hash, description.config_hash);
  EXPECT_EQ(r.config_hash.size(), 16u);
  EXPECT_NE(r.config_hash, rig_message(rig, lcm, "v", "a: 2\n").config_hash);
  EXPECT_GT(r.utime, 0);
  ASSERT_EQ(r.num_walls, static_cast<int8_t>(rig.walls.size()));
  for (int w = 0; w < r.num_walls; ++w) {
    EXPECT_EQ(r.wall_id[w], rig.walls[w].id);
    const Quat q(r.world_from_wall_rotation[w][0], r.world_from_wall_rotation[w][1],
                 r.world_from_wall_rotation[w][2], r.world_from_wall_rotation[w][3]);
    EXPECT_TRUE(q.toRotationMatrix().isApprox(rig.walls[w].world_from_wall.rotation, 1e-12));
    for (int i = 0; i < 3; ++i)
      EXPECT_EQ(r.world_from_wall_translation_mm[w][i],
                rig.walls[w].world_from_wall.translation[i]);
  }
  ASSERT_EQ(r.num_cameras, static_cast<int8_t>(rig.cameras.size()));
  for (int c = 0; c < r.num_cameras; ++c) {
    EXPECT_EQ(r.camera_id[c], rig.cameras[c].id);
    EXPECT_EQ(r.camera_wall[c], rig.cameras[c].wall);
    EXPECT_EQ(r.camera_time_source[c], "latch");
  }
  ASSERT_EQ(r.num_targets, static_cast<int8_t>(rig.target.disks.size()));
  for (int d = 0; d < r.num_targets; ++d) EXPECT_EQ(r.target_id[d], rig.target.disks[d].id);
  EXPECT_TRUE(r.has_site);
  const Quat site(r.site_from_world_rotation[0], r.site_from_world_rotation[1],
                  r.site_from_world_rotation[2], r.site_from_world_rotation[3]);
  EXPECT_TRUE(site.toRotationMatrix().isApprox(rig.site_from_world->rotation, 1e-12));
  EXPECT_EQ(r.site_from_world_translation_mm[1], 250.0);
  EXPECT_EQ(r.north_azimuth_deg, 20.0);
  // Without a survey: identity, no north.
  const rig_t plain = rig_message(testing::make_rig(), lcm, "v", "");
  EXPECT_FALSE(plain.has_site);
  EXPECT_EQ(plain.site_from_world_rotation[0], 1.0);
  EXPECT_TRUE(std::isnan(plain.north_azimuth_deg));
}

// Two daemons (two vehicles) on the same group and channels, apart by lcm.source_id: every pose
// and health carries its publisher's id; a listener by source takes one vehicle's messages and
// counts the other's; one without names both sources.
TEST(LcmLive, TwoSourcesOnOneChannelStayApartBySourceId) {
  REQUIRE_NETNS();
  const Rig rig = testing::make_rig();
  LcmOptions a;
  a.source_id = "VEHICLE-A";
  LcmOptions b = a;
  b.source_id = "vehicle_b.2";
  ASSERT_EQ(a.check(), "");
  ASSERT_EQ(b.check(), "");
  ChannelRecorder recorder(a.url, "PLANEPOSE_(POSE|HEALTH)");
  ListenOptions only_b;
  only_b.by_source = true;
  only_b.source = b.source_id;
  PoseListener listen_b(a, "", false, only_b);
  listen_b.start();
  PoseListener listen_all(a, "", false);
  listen_all.start();
  LcmPublisher pub_a(a, rig);
  LcmPublisher pub_b(b, rig);
  RunPlan plan;
  plan.instants = 51;  // health at instants 0 and 50
  plan.lost_count = 0;
  plan.truth = false;
  publish_run(plan, &pub_a, nullptr, "");
  plan.instants = 20;  // health at instant 0
  publish_run(plan, &pub_b, nullptr, "");
  ASSERT_TRUE(wait_for([&] { return listen_all.summary().poses == 71; }, 5.0));
  ASSERT_TRUE(wait_for([&] { return recorder.count(a.pose_channel) == 71; }, 5.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));

  const ListenSummary sb = listen_b.summary();
  EXPECT_EQ(sb.poses, 20);
  EXPECT_EQ(sb.health_messages, 1);
  EXPECT_EQ(sb.other_source_messages, 51 + 2);
  EXPECT_EQ(sb.gaps, 0) << "the other vehicle's seqs are not this one's gaps";
  EXPECT_EQ(sb.sources, (std::vector<std::string>{"VEHICLE-A", "vehicle_b.2"}));
  const ListenSummary all = listen_all.summary();
  EXPECT_EQ(all.poses, 71);
  EXPECT_EQ(all.health_messages, 3);
  EXPECT_EQ(all.other_source_messages, 0);
  EXPECT_EQ(all.sources, (std::vector<std::string>{"VEHICLE-A", "vehicle_b.2"}));

  std::map<std::string, int> poses_by_source, health_by_source;
  for (const auto& m : recorder.messages(a.pose_channel))
    ++poses_by_source[decode<pose_t>(m).source_id];
  for (const auto& m : recorder.messages(a.health_channel))
    ++health_by_source[decode<health_t>(m).source_id];
  EXPECT_EQ(poses_by_source, (std::map<std::string, int>{{"VEHICLE-A", 51}, {"vehicle_b.2", 20}}));
  EXPECT_EQ(health_by_source, (std::map<std::string, int>{{"VEHICLE-A", 2}, {"vehicle_b.2", 1}}));
}

TEST(LcmLive, ThrowsNamingTheUrlForAnUnknownProvider) {
  const Rig rig = testing::make_rig();
  LcmOptions lcm;
  lcm.url = "bogus://nowhere";
  try {
    LcmPublisher pub(lcm, rig);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bogus://nowhere"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PoseListener(lcm, "", true), std::runtime_error);
}

// In a network namespace of its own without the multicast route, lcm_create fails: the
// publisher says so with the URL and the route to add. A death test: the namespace change must
// not leak into the other tests (threadsafe style: a fresh process runs the statement).
TEST(LcmLiveDeathTest, NoMulticastRouteNamesTheUrlAndTheRoute) {
  REQUIRE_NETNS();
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const Rig rig = testing::make_rig();
  EXPECT_EXIT(
      {
        if (unshare(CLONE_NEWNET) != 0) {
          std::fprintf(stderr, "unshare(CLONE_NEWNET): %s\n", std::strerror(errno));
          std::_Exit(3);
        }
        try {
          LcmPublisher pub(LcmOptions{}, rig);
          std::_Exit(4);
        } catch (const std::runtime_error& e) {
          std::fprintf(stderr, "caught: %s\n", e.what());
          std::_Exit(0);
        }
      },
      ::testing::ExitedWithCode(0),
      "caught: LCM publisher: cannot create LCM for 'udpm://239.255.76.67:7667\\?ttl=0': LCM "
      "requires a valid multicast route.*ip route add 224.0.0.0/4 dev lo");
}

// --- child processes ---

struct Child {
  pid_t pid = -1;
  int out = -1, err = -1;  // read ends of its stdout and stderr
};

Child spawn(const std::vector<std::string>& args) {
  int out[2], err[2];
  EXPECT_EQ(pipe(out), 0);
  EXPECT_EQ(pipe(err), 0);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, out[1], 1);
  posix_spawn_file_actions_adddup2(&fa, err[1], 2);
  posix_spawn_file_actions_addclose(&fa, out[0]);
  posix_spawn_file_actions_addclose(&fa, err[0]);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  Child c;
  const int rc = posix_spawn(&c.pid, argv[0], &fa, nullptr, argv.data(), environ);
  EXPECT_EQ(rc, 0) << args[0] << ": " << std::strerror(rc);
  posix_spawn_file_actions_destroy(&fa);
  close(out[1]);
  close(err[1]);
  c.out = out[0];
  c.err = err[0];
  return c;
}

// Reads fd until `needle` appears (true) or timeout / EOF (false); what was read goes to *text.
bool read_until(int fd, const std::string& needle, double timeout_s, std::string* text) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (text->find(needle) == std::string::npos) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
    char buf[4096];
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) return false;
    text->append(buf, static_cast<size_t>(n));
  }
  return true;
}

std::string read_all(int fd) {
  std::string s;
  char buf[4096];
  ssize_t n;
  while ((n = read(fd, buf, sizeof buf)) > 0) s.append(buf, static_cast<size_t>(n));
  return s;
}

int wait_exit(pid_t pid, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (Clock::now() < end) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

// The number after "key": in a JSON text, starting the search at `from` (NaN when absent).
TEST(LcmLive, ListenCommandJsonWithTruthUntilSigint) {
  REQUIRE_NETNS();
  const Rig rig = testing::make_rig();
  const LcmOptions lcm;
  Child c = spawn({PLANEPOSE_BINARY, "listen", "--truth", "--json"});
  std::string err;
  ASSERT_TRUE(read_until(c.err, "planepose listen: PLANEPOSE_POSE on", 20.0, &err)) << err;

  RunPlan plan;
  plan.instants = 120;
  plan.lost_first = 60;
  plan.lost_count = 3;
  const RunResult run = publish_run(plan, lcm, rig);
  // A per-second line on stderr (stdout holds the JSON only).
  EXPECT_TRUE(read_until(c.err, " Hz  ok ", 3.0, &err)) << err;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(c.pid, SIGINT);
  const std::string out = read_all(c.out);
  EXPECT_EQ(wait_exit(c.pid, 10.0), 0);
  err += read_all(c.err);
  close(c.out);
  close(c.err);

  std::printf("planepose listen --truth --json:\n%s", out.c_str());
  SCOPED_TRACE("stdout: " + out + "\nstderr: " + err);
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out.rfind("{\"poses\":", 0), 0u) << "docs/cli.md's keys first";
  EXPECT_EQ(out.find('\n'), out.size() - 1) << "exactly one line";
  EXPECT_EQ(out.substr(out.size() - 2), "}\n");
  EXPECT_NE(err.find("stopped by SIGINT"), std::string::npos);
  const testing::Json j = testing::parse_json(out);
  EXPECT_EQ(j.at("poses").get<int64_t>(), run.poses);
  EXPECT_EQ(j.at("ok").get<int64_t>(), run.ok);
  EXPECT_EQ(j.at("degraded").get<int64_t>(), run.degraded);
  EXPECT_EQ(j.at("invalid").get<int64_t>(), run.invalid);
  EXPECT_EQ(j.at("gaps").get<int64_t>(), 1);
  EXPECT_EQ(j.at("truth_matched").get<int64_t>(), run.poses);
  EXPECT_EQ(j.at("health_messages").get<int64_t>(), run.health);
  EXPECT_NEAR(
      j.at("rate_hz").get<double>(),
      (run.poses - 1) * 1e6 / static_cast<double>(run.t_ns.back() / 1000 - run.t_ns.front() / 1000),
      1e-6);
  EXPECT_GE(j.at("latency_ms").at("p50").get<double>(), 1.99);
  const ErrorStats want = run.errors.stats();
  const char* figures[] = {"max", "rms", "mean", "std"};
  const ErrorVector* wants[] = {&want.max, &want.rms, &want.mean, &want.std};
  for (int f = 0; f < 4; ++f)
    for (size_t i = 0; i < kNumErrorKeys; ++i)
      EXPECT_NEAR(j.at("errors").at(figures[f]).at(kErrorKeyNames[i]).get<double>(), (*wants[f])[i],
                  1e-8)
          << figures[f] << " " << kErrorKeyNames[i];
}

TEST(LcmLive, ListenCommandTableForADuration) {
  REQUIRE_NETNS();
  const Rig rig = testing::make_rig();
  const LcmOptions lcm;
  Child c = spawn({PLANEPOSE_BINARY, "listen", "--truth", "--duration", "2.5"});
  std::string err;
  ASSERT_TRUE(read_until(c.err, "planepose listen: PLANEPOSE_POSE on", 20.0, &err)) << err;
  RunPlan plan;
  plan.instants = 100;
  plan.lost_count = 0;
  const RunResult run = publish_run(plan, lcm, rig);
  const std::string out = read_all(c.out);  // EOF when it exits after 2.5 s
  EXPECT_EQ(wait_exit(c.pid, 10.0), 0);
  err += read_all(c.err);
  close(c.out);
  close(c.err);
  std::printf("planepose listen --truth --duration 2.5:\n%s", out.c_str());
  SCOPED_TRACE("stdout: " + out + "\nstderr: " + err);
  EXPECT_NE(out.find(" Hz  ok "), std::string::npos);  // per-second lines on stdout
  EXPECT_NE(out.find("listen: 100 poses on PLANEPOSE_POSE"), std::string::npos);
  EXPECT_NE(out.find("100 poses matched by nearest utime"), std::string::npos);
  for (const char* row : {"  mean ", "  std ", "  RMSE ", "  max "})
    EXPECT_NE(out.find(row), std::string::npos) << row;
  EXPECT_NE(out.find("alpha_deg"), std::string::npos);
  EXPECT_NE(err.find("stopped by --duration"), std::string::npos);
  EXPECT_EQ(run.poses, 100);
}

// listen --poses-csv / --truth-csv write what arrives in the files `planepose report` reads:
// every pose (sigma columns from its covariance) and every truth, and the report's join and
// errors from them are listen's own.
TEST(LcmLive, ListenWritesThePoseAndTruthCsvThatReportReads) {
  REQUIRE_NETNS();
  const Rig rig = testing::make_rig();
  const LcmOptions lcm;
  const std::filesystem::path dir = testing::scratch_dir() / "listen_csv";
  std::filesystem::create_directories(dir);
  const std::string poses_csv = (dir / "poses.csv").string(),
                    truth_csv = (dir / "truth.csv").string();
  Child c = spawn({PLANEPOSE_BINARY, "listen", "--duration", "2.5", "--quiet", "--poses-csv",
                   poses_csv, "--truth-csv", truth_csv});
  std::string err;
  ASSERT_TRUE(read_until(c.err, "planepose listen: PLANEPOSE_POSE on", 20.0, &err)) << err;
  RunPlan plan;
  plan.instants = 100;
  plan.lost_first = 60;
  plan.lost_count = 3;
  const RunResult run = publish_run(plan, lcm, rig);
  const std::string out = read_all(c.out);
  EXPECT_EQ(wait_exit(c.pid, 10.0), 0);
  err += read_all(c.err);
  close(c.out);
  close(c.err);
  SCOPED_TRACE("stdout: " + out + "\nstderr: " + err);
  EXPECT_NE(err.find("wrote " + poses_csv), std::string::npos);

  const std::vector<PoseRecord> poses = read_pose_csv(poses_csv);
  const std::vector<TruthRecord> truth = read_truth_csv(truth_csv);
  ASSERT_EQ(static_cast<int64_t>(poses.size()), run.poses);
  ASSERT_EQ(truth.size(), 100u);
  EXPECT_EQ(poses.front().seq, 1000);  // the publisher's seq, not the truth's
  for (const PoseRecord& p : poses) {
    if (p.status == PoseStatus::kInvalid) continue;
    EXPECT_NEAR(p.sigma[kXmm], 0.002, 1e-12);  // sqrt of covariance(3, 3) = 4e-6 mm^2
  }
  const ReportSummary s = summarize_report(poses, truth, ReportOptions{});
  EXPECT_EQ(s.join.used, ReportJoin::kTime);  // the seqs differ, the utimes agree
  EXPECT_EQ(static_cast<int64_t>(s.join.pairs.size()), run.poses);
  EXPECT_EQ(s.join.missing_poses, 3);
  const ErrorStats want = run.errors.stats();
  ASSERT_EQ(s.errors.samples, want.samples);
  for (int k = 0; k < kNumErrorKeys; ++k) {
    EXPECT_NEAR(s.errors.rms[k], want.rms[k], 1e-7) << kErrorKeyNames[k];
    EXPECT_NEAR(s.errors.max[k], want.max[k], 1e-7) << kErrorKeyNames[k];
  }
}

// The events of an LCM log per channel, as far as the file holds whole events now.
std::map<std::string, int> count_log_events(const std::string& path) {
  std::map<std::string, int> count;
  lcm::LogFile file(path, "r");
  if (!file.good()) return count;
  for (const lcm::LogEvent* e = file.readNextEvent(); e != nullptr; e = file.readNextEvent())
    ++count[e->channel];
  return count;
}

// lcm-logger (liblcm-bin) records our channels; lcm::LogFile reads them back and they decode.
TEST(LcmLive, LcmLoggerRecordsOurChannels) {
  REQUIRE_NETNS();
  if (std::string(LCM_LOGGER).empty()) GTEST_SKIP() << "lcm-logger not found (liblcm-bin)";
  const Rig rig = testing::make_rig();
  const LcmOptions lcm;
  const std::string dir = testing::scratch_path("logger");
  std::filesystem::create_directories(dir);
  const std::string log = dir + "/run.lcmlog";
  Child c = spawn({LCM_LOGGER, "-f", "-q", "--flush-interval=20", "-c", "PLANEPOSE_.*", log});
  // Until the logger is subscribed: ping on a channel of its filter until the log grows.
  lcm_t* ping = lcm_create(lcm.url.c_str());
  ASSERT_NE(ping, nullptr);
  const bool ready = wait_for(
      [&] {
        publish_raw(ping, "PLANEPOSE_PING", testing::make_truth(0, 0));
        std::error_code ec;
        return std::filesystem::file_size(log, ec) > 0 && !ec;
      },
      10.0);
  ASSERT_TRUE(ready) << "lcm-logger wrote nothing to " << log;
  LcmPublisher pub(lcm, rig);
  RunPlan plan;
  plan.instants = 60;
  plan.lost_count = 0;
  const RunResult run = publish_run(plan, &pub, ping, lcm.truth_channel);
  // lcm-logger 1.3.1 drops the events still queued for its writer thread when it is told to
  // stop, and that thread fdatasync()s the file at every flush (slow on a busy disk): it is
  // stopped only once the file holds every event of the run. Its writes are flushed when a
  // later event comes, so pings follow until then.
  const bool written = wait_for(
      [&] {
        publish_raw(ping, "PLANEPOSE_PING", testing::make_truth(0, 0));
        std::map<std::string, int> n = count_log_events(log);
        return n[lcm.pose_channel] >= run.poses && n[lcm.spots_channel] >= run.spots &&
               n[lcm.health_channel] >= run.health && n[lcm.truth_channel] >= plan.instants;
      },
      20.0);
  lcm_destroy(ping);
  EXPECT_TRUE(written) << "lcm-logger had not written the whole run to " << log << " after 20 s";
  kill(c.pid, SIGINT);
  EXPECT_EQ(wait_exit(c.pid, 10.0), 0) << read_all(c.err);
  close(c.out);
  close(c.err);

  lcm::LogFile file(log, "r");
  ASSERT_TRUE(file.good());
  std::map<std::string, int> count;
  int64_t first_pose_seq = -1;
  for (const lcm::LogEvent* e = file.readNextEvent(); e != nullptr; e = file.readNextEvent()) {
    ++count[e->channel];
    if (e->channel == lcm.pose_channel && first_pose_seq < 0) {
      pose_t m{};
      ASSERT_EQ(m.decode(e->data, 0, e->datalen), e->datalen);
      first_pose_seq = m.seq;
    }
  }
  EXPECT_EQ(count[lcm.pose_channel], run.poses);
  EXPECT_EQ(count[lcm.spots_channel], run.spots);
  EXPECT_EQ(count[lcm.health_channel], run.health);
  EXPECT_EQ(count[lcm.truth_channel], plan.instants);
  EXPECT_EQ(first_pose_seq, plan.seq_offset);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace planepose

int main(int argc, char** argv) {
  return planepose::testing::run_tests_in_private_netns(argc, argv);
}
