// The example consumers (examples/), built against the Debian package unpacked in a temporary
// root (package_check.cmake, build_examples.cmake), run against the simulated rig as a
// consumer's would: `planepose sim` serves paper-5.2, `planepose run` publishes, and
//   - the C++ sun-sensor client asks for the attitude at its own 50 Hz instants and prints the
//     sun direction in the body frame, checked here against the simulator's trajectory at those
//     instants;
//   - the C and Java pose printers print each pose, checked against the trajectory at the pose's
//     instant.
// Real processes and LCM multicast in a private network namespace (docs/network.md).
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "planepose/config.hpp"
#include "planepose/core.hpp"
#include "planepose/trajectory.hpp"
#include "support/child_process.hpp"
#include "support/live_test.hpp"

namespace planepose {
namespace {

using testing::Child;
using testing::slurp;
using testing::spawn;
using testing::spawn_program;

const std::string kExamples = PLANEPOSE_EXAMPLES_BUILD;
const std::string kRoot = PLANEPOSE_PACKAGE_ROOT;

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
}

struct SunLine {
  int64_t utime;
  std::string status, kind;
  double horizon_ms;
  Vec3 sun;
  double sigma_deg;
};

std::vector<SunLine> parse_sun(const std::string& text) {
  std::vector<SunLine> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream f(line);
    SunLine s;
    long long t = 0;
    f >> t >> s.status >> s.kind >> s.horizon_ms >> s.sun.x() >> s.sun.y() >> s.sun.z() >>
        s.sigma_deg;
    s.utime = t;
    // NaN components of an INVALID answer do not parse as numbers: keep the line regardless.
    lines.push_back(s);
  }
  return lines;
}

struct PoseLine {
  int64_t utime, seq;
  std::string status;
  Vec3 position;
  double euler_deg[3];
};

std::vector<PoseLine> parse_poses(const std::string& text) {
  std::vector<PoseLine> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    PoseLine p{};
    char status[16] = {};
    long long t = 0, seq = 0;
    double x = 0, y = 0, z = 0;
    if (std::sscanf(line.c_str(), "%lld %lld %15s %lf %lf %lf %lf %lf %lf", &t, &seq, status, &x,
                    &y, &z, &p.euler_deg[0], &p.euler_deg[1], &p.euler_deg[2]) != 9)
      continue;
    p.utime = t, p.seq = seq, p.status = status, p.position = Vec3(x, y, z);
    lines.push_back(p);
  }
  return lines;
}

// A printer's poses (its stdout): `count` of them, all OK but those of the instants at which
// the machine held a simulated camera (`held`) and 1 %, and every OK one within the chain's own
// error of the trajectory at its instant (every angle within 0.05 deg, as tests/e2e checks).
void expect_poses_follow(const std::string& who, const std::string& out, size_t count, int64_t held,
                         const Trajectory& motion, int64_t origin_ns) {
  const std::vector<PoseLine> poses = parse_poses(out);
  double worst = 0.0;
  int ok = 0;
  for (const PoseLine& p : poses) {
    if (p.status != "OK") continue;
    ++ok;
    const double t_s = static_cast<double>(p.utime * 1000 - origin_ns) * 1e-9;
    const Euler e = euler_from_rotation(motion.ground_from_body(t_s).rotation);
    const double truth[3] = {e.pitch, e.yaw, e.roll};
    for (int i = 0; i < 3; ++i)
      worst =
          std::max(worst, std::abs(rad_to_deg(wrap_angle(deg_to_rad(p.euler_deg[i]) - truth[i]))));
  }
  std::printf("[examples] %s: %zu poses, OK %d, max Euler error %.5f deg\n", who.c_str(),
              poses.size(), ok, worst);
  EXPECT_EQ(poses.size(), count) << who;
  EXPECT_GE(ok, 0.99 * static_cast<double>(count) - static_cast<double>(held)) << who;
  EXPECT_LE(worst, 0.05) << who;
}

// The default rig with a hall survey: the site frame (z up) turned from world (y up) and about
// its vertical, north 20 deg from site +x.
std::string surveyed_rig_config() {
  std::string text = slurp(testing::live_rig_config("examples"));
  const std::string frames = "\nframes:\n";
  const size_t at = text.find(frames);
  EXPECT_NE(at, std::string::npos);
  text.insert(at + frames.size(),
              "  site_from_world:\n"
              "    translation_mm: [-1000, 250, 30]\n"
              "    euler_deg: [30, 0, 90]\n"
              "  site_north_azimuth_deg: 20\n");
  const std::string path = testing::scratch_path("examples-surveyed-rig.yaml");
  std::ofstream(path) << text;
  return path;
}

TEST(Examples, ClientsBuiltAgainstThePackageFollowTheSimulatedRig) {
  REQUIRE_NETNS();
  const std::string cfg = surveyed_rig_config();
  const Rig rig = load_config(cfg).rig;
  ASSERT_TRUE(rig.site_from_world.has_value());
  const Trajectory motion = *Trajectory::named("paper-5.2");
  Child sim =
      spawn("sim", {"sim", "--config", cfg, "--trajectory", "paper-5.2", "--duration", "120"});
  const int64_t origin = testing::sim_origin(sim, 10);
  ASSERT_GT(origin, 0) << slurp(sim.err);
  Child run = spawn("run", {"run", "--config", cfg, "--duration", "14"});
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (slurp(run.err).find("run: measuring") == std::string::npos &&
         std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_NE(slurp(run.err).find("run: measuring"), std::string::npos) << slurp(run.err);

  // The sun at azimuth 135 deg (south-east), 35 deg above the horizon: in the site frame, turned
  // from north (20 deg from site +x towards +y) clockwise seen from above, that is about -z.
  const double azimuth = deg_to_rad(135.0), elevation = deg_to_rad(35.0);
  const Vec3 sun_in_site =
      rot_z(deg_to_rad(rig.site_north_azimuth_deg) - azimuth) * rot_y(-elevation) * Vec3::UnitX();
  const Vec3 sun_in_ground = rig.world_from_ground.rotation.transpose() *
                             rig.site_from_world->rotation.transpose() * sun_in_site;
  Child sun =
      spawn_program(kExamples + "/cpp/sun_sensor_client", "sun",
                    {"--duration", "8", "--sun-azimuth-deg", "135", "--sun-elevation-deg", "35"});
  // The C library is in the unpacked root, not on the loader's path.
  Child c = spawn_program(kExamples + "/c/pose_printer", "c", {"--count", "300"},
                          {"LD_LIBRARY_PATH=" + kRoot + "/usr/lib"});
#ifdef PLANEPOSE_JAVA
  Child java = spawn_program(PLANEPOSE_JAVA, "java",
                             {"-cp",
                              std::string(PLANEPOSE_LCM_JAR) + ":" + kRoot +
                                  "/usr/share/java/planepose_lcmtypes.jar:" + kExamples + "/java",
                              "PosePrinter", "--count", "300"});
#endif
  EXPECT_EQ(sun.wait_exit(30), 0) << slurp(sun.err);
  EXPECT_EQ(c.wait_exit(30), 0) << slurp(c.err);
#ifdef PLANEPOSE_JAVA
  EXPECT_EQ(java.wait_exit(30), 0) << slurp(java.err);
#endif
  EXPECT_EQ(run.wait_exit(30), 0) << slurp(run.err);
  kill(sim.pid, SIGTERM);
  EXPECT_EQ(sim.wait_exit(30), 0) << slurp(sim.err);
  const int64_t held = testing::sim_late_or_skipped(slurp(sim.err));
  ASSERT_GE(held, 0) << "no closing line from sim:\n" << slurp(sim.err);

  // It took the site frame from the daemon's rig message.
  EXPECT_NE(slurp(sun.err).find("site frame surveyed"), std::string::npos) << slurp(sun.err);
  // The sun-sensor client: its OK answers against the truth at the same instants.
  const std::vector<SunLine> ticks = parse_sun(slurp(sun.out));
  std::vector<double> errors_deg, horizons_ms;
  int ok = 0, extrapolated = 0;
  size_t first_ok = ticks.size();
  for (size_t i = 0; i < ticks.size(); ++i) {
    const SunLine& s = ticks[i];
    if (s.status != "OK") continue;
    first_ok = std::min(first_ok, i);
    ++ok;
    ASSERT_TRUE(std::isfinite(s.sun.x()) && std::isfinite(s.sigma_deg)) << "an OK answer of NaN";
    if (s.kind == "EXTRAPOLATED") ++extrapolated, horizons_ms.push_back(s.horizon_ms);
    const double t_s = static_cast<double>(s.utime * 1000 - origin) * 1e-9;
    const Vec3 truth = motion.ground_from_body(t_s).rotation.transpose() * sun_in_ground;
    errors_deg.push_back(
        rad_to_deg(std::acos(std::clamp(truth.dot(s.sun.normalized()), -1.0, 1.0))));
  }
  const double p99 = quantile(errors_deg, 0.99);
  const double worst = quantile(errors_deg, 1.0);
  std::printf(
      "[examples] sun_sensor_client: %zu ticks, the first OK at tick %zu, OK %d (extrapolated "
      "%d, horizon p50 %.2f p99 %.2f ms); sun direction error p50 %.5f p99 %.5f max %.5f deg\n",
      ticks.size(), first_ok, ok, extrapolated, quantile(horizons_ms, 0.5),
      quantile(horizons_ms, 0.99), quantile(errors_deg, 0.5), p99, worst);
  // 8 s at 50 Hz. The first answers wait for the rig message (published with each health, 1 Hz)
  // and the rates' first poses; from the first OK one on, the daemon measures all along, so all
  // are OK but those next to instants at which the machine held a camera (two ticks each).
  EXPECT_GE(ticks.size(), 380u);
  EXPECT_LE(first_ok, 75u);  // 1.5 s
  const double after_first = static_cast<double>(ticks.size() - std::min(first_ok, ticks.size()));
  EXPECT_GE(ok, 0.99 * after_first - 2.0 * static_cast<double>(held));
  // Within the poses' own error (the whole chain's: every angle within 0.05 deg, tests/e2e).
  EXPECT_LE(p99, 0.02);
  EXPECT_LE(worst, 0.05);

  // The C and Java printers: each OK pose against the truth at its instant.
  expect_poses_follow("pose_printer (C)", slurp(c.out), 300, held, motion, origin);
#ifdef PLANEPOSE_JAVA
  expect_poses_follow("PosePrinter (Java)", slurp(java.out), 300, held, motion, origin);
#endif
}

}  // namespace
}  // namespace planepose

int main(int argc, char** argv) {
  return planepose::testing::run_tests_in_private_netns(argc, argv);
}
