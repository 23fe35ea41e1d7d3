// Writes the encoded sample messages to DIR/<type>.bin (DIR is created), for the Java decode check
// that stands in for lcm-spy (the C++ bytes must decode with the classes of
// planepose_lcmtypes.jar).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "lcm_samples.hpp"

namespace {

template <class Msg>
bool write(const std::string& dir, const Msg& m) {
  std::vector<char> buf(static_cast<std::size_t>(m.getEncodedSize()));
  if (m.encode(buf.data(), 0, static_cast<int>(buf.size())) != static_cast<int>(buf.size())) {
    std::fprintf(stderr, "write_samples: encoding %s failed\n", Msg::getTypeName());
    return false;
  }
  const std::string path = dir + "/" + Msg::getTypeName() + ".bin";
  std::ofstream out(path, std::ios::binary);
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!out) {
    std::fprintf(stderr, "write_samples: cannot write %s\n", path.c_str());
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: write_samples DIR\n");
    return 2;
  }
  namespace s = planepose::lcm_samples;
  const std::string dir = argv[1];
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr, "write_samples: cannot create %s: %s\n", dir.c_str(),
                 ec.message().c_str());
    return 3;
  }
  const bool ok = write(dir, s::make_pose()) && write(dir, s::make_spots()) &&
                  write(dir, s::make_health()) && write(dir, s::make_truth()) &&
                  write(dir, s::make_frame()) && write(dir, s::make_record_config()) &&
                  write(dir, s::make_record_gap()) && write(dir, s::make_record_format()) &&
                  write(dir, s::make_rig());
  return ok ? 0 : 3;
}
