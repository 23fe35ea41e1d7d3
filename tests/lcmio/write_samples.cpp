// Writes what the lcmio conversions produce to DIR/<type>.bin, for the Java decode check of
// tests/lcm (DecodeCheck, the lcm-spy stand-in): the publisher's bytes must decode with the
// classes of planepose_lcmtypes.jar. utime is DecodeCheck's fixed sample instant.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "lcmio_test_util.hpp"
#include "planepose/lcmio.hpp"

namespace {

constexpr int64_t kUtime = 1609459200123456;  // tests/lcm/lcm_samples.hpp kUtime

template <class Msg>
bool write(const std::string& dir, const Msg& m) {
  std::vector<char> buf(static_cast<size_t>(m.getEncodedSize()));
  if (m.encode(buf.data(), 0, static_cast<int>(buf.size())) != static_cast<int>(buf.size()))
    return false;
  std::ofstream out(dir + "/" + Msg::getTypeName() + ".bin", std::ios::binary);
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: lcmio_write_samples DIR\n");
    return 2;
  }
  namespace pp = planepose;
  const std::string dir = argv[1];
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const pp::Rig rig = pp::testing::make_rig();
  const int64_t t_ns = kUtime * 1000 + 789;
  const pp::PoseOutput pose = pp::testing::make_pose(5, 5, t_ns);
  pp::pose_t p{};
  pp::to_lcm(pose, rig, t_ns + 4'000'000, &p);
  pp::spots_t s{};
  pp::to_lcm(pose.cameras[0], pose.seq, pose.t_ns, rig.cameras[0].id, &s);
  pp::health_t h{};
  pp::to_lcm(pp::testing::make_health(2, 3, kUtime * 1000), &h);
  if (!write(dir, p) || !write(dir, s) || !write(dir, h)) {
    std::fprintf(stderr, "lcmio_write_samples: cannot write to %s\n", dir.c_str());
    return 1;
  }
  return 0;
}
