// Recording and replay end to end, as on a test stand (issue 6): `planepose sim` serves the
// default rig's cameras, `planepose run --record DIR --poses-csv live.csv` measures and records;
// `planepose run --replay DIR --poses-csv replay.csv` must give the byte-identical pose CSV, twice;
// `lcm-logplayer` plays the recording onto LCM and `planepose listen` sees its poses. Real
// processes inside a private network namespace (docs/network.md).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "planepose/imageio.hpp"
#include "planepose/record.hpp"
#include "support/json.hpp"
#include "support/live_test.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

const std::string kBinary = PLANEPOSE_BINARY;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string work_dir() {
  const std::string d = testing::scratch_path("live");
  std::filesystem::create_directories(d);
  return d;
}

// Runs a shell command line; its exit code.
int sh(const std::string& line) {
  const int st = std::system(line.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
}

// sim for `seconds`, and run --record for less, once per process; the recording's folder.
const std::string& live_recording() {
  static const std::string dir = [] {
    const std::string w = work_dir();
    const std::string cfg = testing::live_rig_config("record");
    std::filesystem::remove_all(w + "/rec");
    // The simulator serves until the daemon has finished (killed below), however long the
    // daemon takes to open its cameras (seconds under a sanitizer).
    const std::string line = kBinary + " sim --config " + cfg + " --duration 120 >" + w +
                             "/sim.out 2>" + w + "/sim.err & SIM=$!; " + kBinary +
                             " run --config " + cfg + " --duration 3 --record " + w +
                             "/rec --poses-csv " + w + "/live.csv >" + w + "/run.out 2>" + w +
                             "/run.err; RC=$?; " + "kill $SIM 2>/dev/null; wait $SIM; exit $RC";
    const int rc = sh(line);
    EXPECT_EQ(rc, 0) << slurp(w + "/run.err");
    return w;
  }();
  return dir;
}

// Frames the live run's recorder left out (its queue full: the writer held off the CPU or the
// disk), from the recording's own gap events (cumulative per camera: the last one counts).
int64_t frames_left_out(const std::string& recording) {
  RecordingReader reader(recording, {});
  int64_t total = 0;
  for (RecordingReader::Item item; (item = reader.next()) != RecordingReader::Item::kEnd;) {
    if (item != RecordingReader::Item::kGap) continue;
    total = 0;
    for (const int64_t d : reader.gap().dropped) total += d;
  }
  return total;
}

TEST(LiveRecord, ReplayOfALiveRecordingGivesTheLivePosesExactly) {
  REQUIRE_NETNS();
  const std::string w = live_recording();
  const std::string live = slurp(w + "/live.csv");
  const std::vector<PoseRecord> poses = parse_pose_csv(live, "live.csv");
  ASSERT_GE(poses.size(), testing::kSanitized ? 20u : 150u) << slurp(w + "/run.err");
  const std::string cfg = testing::live_rig_config("record");
  // The replay is exact for a whole recording. One with frames left out says so, and from there
  // on decides by itself (docs/formats.md): then that warning is what is checked.
  const int64_t left_out = frames_left_out(w + "/rec");
  std::printf("[record] the recorder left out %lld frames of the live run\n",
              static_cast<long long>(left_out));
  for (const char* tag : {"1", "2"}) {
    const std::string out = w + "/replay" + tag + ".csv";
    const std::string err = w + "/replay" + tag + ".err";
    ASSERT_EQ(sh(kBinary + " run --config " + cfg + " --replay " + w + "/rec --no-publish " +
                 "--poses-csv " + out + " 2>" + err),
              0)
        << slurp(err);
    if (left_out > 0) {
      EXPECT_NE(slurp(err).find("frames were left out of it during the live run"),
                std::string::npos)
          << slurp(err);
      continue;
    }
    const std::string replayed = slurp(out);
    EXPECT_EQ(replayed.size(), live.size());
    EXPECT_TRUE(replayed == live) << "replay " << tag << " differs from the live poses";
  }
  if (left_out > 0) return;
  // Without --config: the recording's own configuration.
  ASSERT_EQ(sh(kBinary + " run --replay " + w + "/rec --no-publish --poses-csv " + w +
               "/replay3.csv 2>" + w + "/replay3.err"),
            0)
      << slurp(w + "/replay3.err");
  EXPECT_TRUE(slurp(w + "/replay3.csv") == live);
}

TEST(LiveRecord, LcmLogplayerPlaysTheRecordingToListen) {
  REQUIRE_NETNS();
  const std::string w = live_recording();
  const std::string cfg = testing::live_rig_config("record");
  // Outputs only (frames are far beyond a datagram: never on the network at frame rate). The
  // listener runs from its subscription (its first line) until the player has played every
  // file, however long reading past the frames takes on a busy machine; then SIGINT ends it.
  const std::string line =
      kBinary + " listen --config " + cfg + " --json >" + w + "/listen.json 2>" + w +
      "/listen.err & L=$!; for i in $(seq 400); do grep -q '^planepose listen:' " + w +
      "/listen.err && break; sleep 0.05; done; for f in " + w +
      "/rec/*.lcmlog; do lcm-logplayer -s 2 -e '^PLANEPOSE_(POSE|SPOTS|HEALTH)$' $f; done; " +
      "sleep 0.5; kill -INT $L; wait $L";
  ASSERT_EQ(sh(line), 0) << slurp(w + "/listen.err");
  const std::string json = slurp(w + "/listen.json");
  const size_t live_poses = parse_pose_csv(slurp(w + "/live.csv"), "live.csv").size();
  const long heard = testing::parse_json(json).at("poses").get<long>();
  std::printf("[record] lcm-logplayer -> listen: %ld of %zu recorded poses\n", heard, live_poses);
  // UDP on loopback: nearly all of them.
  EXPECT_GE(heard, static_cast<long>(live_poses * 9 / 10));
}

TEST(LiveRecord, ExportWritesAnImageFolderThatReplays) {
  REQUIRE_NETNS();
  const std::string w = live_recording();
  std::filesystem::remove_all(w + "/exported");
  ASSERT_EQ(sh(kBinary + " export --replay " + w + "/rec --out " + w + "/exported 2>" + w +
               "/export.err"),
            0)
      << slurp(w + "/export.err");
  const ImageFolder folder = ImageFolder::open(w + "/exported");
  const std::vector<PoseRecord> live = parse_pose_csv(slurp(w + "/live.csv"), "live.csv");
  const size_t live_poses = live.size();
  // Every frame a pose was made of: both cameras' for an OK pose (one missing makes it
  // DEGRADED at best), at least one for any other.
  size_t ok = 0;
  for (const PoseRecord& p : live) ok += p.status == PoseStatus::kOk;
  const int64_t left_out = frames_left_out(w + "/rec");
  std::printf(
      "[record] export: %zu frames for %zu live poses (%zu OK); the recorder left out %lld\n",
      folder.frames.size(), live_poses, ok, static_cast<long long>(left_out));
  // Each of those frames was exported or counted as left out by the recorder.
  EXPECT_GE(folder.frames.size() + static_cast<size_t>(left_out), 2 * ok + (live_poses - ok));
  EXPECT_FALSE(folder.truth.empty());  // the simulator's truth, recorded beside the frames
  const std::string cfg = testing::live_rig_config("record");
  ASSERT_EQ(sh(kBinary + " run --config " + cfg + " --replay " + w + "/exported --no-publish " +
               "--poses-csv " + w + "/folder.csv 2>" + w + "/folder.err"),
            0)
      << slurp(w + "/folder.err");
  // A pose per live instant, where the recording is whole.
  if (left_out == 0) {
    EXPECT_EQ(parse_pose_csv(slurp(w + "/folder.csv"), "folder.csv").size(), live_poses);
  }
}

}  // namespace
}  // namespace planepose

int main(int argc, char** argv) {
  return planepose::testing::run_tests_in_private_netns(argc, argv);
}
