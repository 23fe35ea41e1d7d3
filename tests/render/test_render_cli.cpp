// The render's config keys and the `planepose render` command: its image folder, its exit codes,
// and that it writes exactly what the library renders (what `planepose sim` will serve).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "planepose/config.hpp"
#include "planepose/imageio.hpp"
#include "planepose/render.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

namespace fs = std::filesystem;

const std::string kSource = PLANEPOSE_SOURCE_DIR;
const std::string kBinary = PLANEPOSE_BINARY;

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

std::string paper_rig() {
  return read(kSource + "/config/paper-rig.yaml");
}

// The paper rig with its simulation section replaced.
std::string with_simulation(const std::string& section) {
  std::string text = paper_rig();
  const auto at = text.find("\nsimulation:");
  EXPECT_NE(at, std::string::npos);
  return text.substr(0, at + 1) + section;
}

std::string config_error(const std::string& text) {
  try {
    parse_config(text, "rig.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(RenderConfig, KeysReachTheRendererAndRoundTrip) {
  const Config c = parse_config(with_simulation("simulation:\n"
                                                "  spot_sigma_px: 1.7\n"
                                                "  gain_dn_per_e: 0.2\n"
                                                "  gradient_dn: [-3, 5]\n"
                                                "  hot_pixel_fraction: 0.001\n"
                                                "  hot_pixel_dn: 80\n"
                                                "  drop_probability: 0.05\n"
                                                "  plumes: {count: 2, radius_px: 40, peak_dn: 90, "
                                                "flicker: 0.2, flicker_hz: 5, speed_px_per_s: 10}\n"
                                                "  glints: {count: 7, sigma_px: 0.9, peak_dn: 200, "
                                                "probability: 0.5}\n"
                                                "  reflections: {fraction: 0.25, gain: 0.1, "
                                                "offset_mm: 45, widen: 2}\n"
                                                "  occlusions:\n"
                                                "    - wall: wall2\n"
                                                "      x_range_mm: [100, 900]\n"
                                                "      y_range_mm: [0, 4000]\n"),
                                "rig.yaml");
  const RenderOptions o = c.simulation.render_options();
  EXPECT_EQ(o.spot_sigma_px, 1.7);
  EXPECT_EQ(o.gain_dn_per_e, 0.2);
  EXPECT_EQ(o.gradient_x_dn, -3);
  EXPECT_EQ(o.gradient_y_dn, 5);
  EXPECT_EQ(o.hot_pixel_fraction, 0.001);
  EXPECT_EQ(o.hot_pixel_dn, 80);
  EXPECT_EQ(o.drop_probability, 0.05);
  EXPECT_EQ(o.plumes.count, 2);
  EXPECT_EQ(o.plumes.speed_px_per_s, 10);
  EXPECT_EQ(o.glints.probability, 0.5);
  EXPECT_EQ(o.reflections.widen, 2);
  ASSERT_EQ(o.occlusions.size(), 1u);
  EXPECT_EQ(o.occlusions[0].wall, 1);
  EXPECT_EQ(o.occlusions[0].x_max_mm, 900);
  EXPECT_EQ(o.check(c.rig), "");
  // The effective config carries every new key and reads back the same.
  const Config back = parse_config(effective_config_yaml(c), "effective.yaml");
  const RenderOptions b = back.simulation.render_options();
  EXPECT_EQ(b.gradient_x_dn, -3);
  EXPECT_EQ(b.plumes.radius_px, 40);
  EXPECT_EQ(b.glints.count, 7);
  EXPECT_EQ(b.reflections.offset_mm, 45);
  ASSERT_EQ(b.occlusions.size(), 1u);
  EXPECT_EQ(b.occlusions[0].wall, 1);
  EXPECT_EQ(b.occlusions[0].y_max_mm, 4000);
  auto simulation_section = [](const std::string& yaml) {
    return yaml.substr(yaml.find("\nsimulation:"));
  };
  EXPECT_EQ(simulation_section(effective_config_yaml(back)),
            simulation_section(effective_config_yaml(c)));
  // Defaults: a gentle gradient, shot noise, no distractors.
  const RenderOptions d = parse_config(paper_rig(), "p").simulation.render_options();
  EXPECT_EQ(d.gradient_x_dn, 4);
  EXPECT_EQ(d.gain_dn_per_e, 0.05);
  EXPECT_EQ(d.plumes.count + d.glints.count, 0);
  EXPECT_EQ(d.reflections.fraction + d.drop_probability + d.hot_pixel_fraction, 0);
  EXPECT_TRUE(d.occlusions.empty());
}

TEST(RenderConfig, BadKeysNameTheirLine) {
  const std::string base = with_simulation("");
  const int line = static_cast<int>(std::count(base.begin(), base.end(), '\n')) + 1;
  auto at = [&](int offset, const std::string& key) {
    return "rig.yaml:" + std::to_string(line + offset) + ": key '" + key + "'";
  };
  const std::pair<std::string, std::string> cases[] = {
      {"simulation:\n  plumes:\n    count: -1\n", at(2, "simulation.plumes.count")},
      {"simulation:\n  plumes: {count: 1.5}\n", at(1, "simulation.plumes.count")},
      {"simulation:\n  glints:\n    size: 3\n", at(2, "simulation.glints.size")},
      {"simulation:\n  glints:\n    probability: 2\n", at(2, "simulation.glints.probability")},
      {"simulation:\n  reflections:\n    widen: 0\n", at(2, "simulation.reflections.widen")},
      {"simulation:\n  drop_probability: 1.5\n", at(1, "simulation.drop_probability")},
      {"simulation:\n  gradient_dn: [1]\n", at(1, "simulation.gradient_dn")},
      {"simulation:\n  gain_dn_per_e: -1\n", at(1, "simulation.gain_dn_per_e")},
      {"simulation:\n  occlusions:\n    - wall: wall9\n      x_range_mm: [0, 1]\n"
       "      y_range_mm: [0, 1]\n",
       at(2, "simulation.occlusions[0].wall")},
      {"simulation:\n  occlusions:\n    - wall: wall1\n      x_range_mm: [5, 1]\n"
       "      y_range_mm: [0, 1]\n",
       at(3, "simulation.occlusions[0].x_range_mm")},
  };
  for (const auto& [section, want] : cases) {
    const std::string e = config_error(base + section);
    EXPECT_NE(e.find(want), std::string::npos) << e << "\nwant: " << want;
  }
}

// --- the command ---

int run(const std::string& args) {
  const int status = std::system((kBinary + " " + args + " > /dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string output(const std::string& args) {
  const std::string tmp = testing::scratch_path("cli_out");
  std::system((kBinary + " " + args + " > " + tmp + " 2>&1").c_str());
  const std::string text = read(tmp);
  fs::remove(tmp);
  return text;
}

fs::path temp(const std::string& name) {
  const fs::path p = testing::scratch_dir() / name;
  fs::remove_all(p);
  return p;
}

TEST(RenderCommand, WritesAnImageFolderThatMatchesTheLibrary) {
  const fs::path out = temp("folder");
  const std::string config = kSource + "/config/paper-rig.yaml";
  ASSERT_EQ(run("render --config " + config + " --out " + out.string() +
                " --frames 3 --seed 4 --plumes 1 --start 1.5"),
            0);
  const ImageFolder f = ImageFolder::open(out.string());
  ASSERT_EQ(f.frames.size(), 6u);
  ASSERT_EQ(f.truth.size(), 3u);
  const Config c = load_config(config);
  const Trajectory traj(TrajectoryKind::kPaper52);
  for (int k = 0; k < 3; ++k) {
    const int64_t trigger = 1'500'000'000 + k * 10'000'000LL;
    EXPECT_EQ(f.frames[2 * k].timestamp_ns, trigger);
    EXPECT_EQ(f.frames[2 * k].camera, "cam1");
    EXPECT_EQ(f.frames[2 * k + 1].camera, "cam2");
    // Truth at mid-exposure (5 ms exposure).
    EXPECT_EQ(f.truth[k].timestamp_ns, trigger + 2'500'000);
    const Rigid3 want = traj.ground_from_body((trigger + 2'500'000) * 1e-9);
    EXPECT_TRUE(f.truth[k].ground_from_body.rotation.isApprox(want.rotation, 1e-12));
  }
  // Byte for byte what the library renders for that instant and seed.
  RenderOptions o = c.simulation.render_options();
  o.plumes.count = 1;
  Renderer r(c.rig, o, 4);
  Image img(1280, 1024, PixelFormat::kMono8);
  const PoseFunction pose = [&](int64_t t) {
    return world_from_body(c.rig, traj.ground_from_body(t * 1e-9));
  };
  ASSERT_EQ(r.render(1, 1'510'000'000, pose, img.view()), RenderStatus::kOk);
  EXPECT_EQ(f.load(f.frames[3]).data, img.data);
  // Every spot of every frame in spots.csv: 3 frames x 16 spots. The plumes are listed while
  // they are lit and in view.
  const std::string spots = read(out / "spots.csv");
  EXPECT_EQ(std::count(spots.begin(), spots.end(), '\n'), 1 + 3 * 16);
  EXPECT_EQ(spots.rfind("seq,camera,timestamp_ns,disk,beam,end,wall,state,u_px,v_px,", 0), 0u);
  const std::string distractors = read(out / "distractors.csv");
  EXPECT_EQ(distractors.rfind("seq,camera,timestamp_ns,kind,u_px,v_px,peak_dn,size_px,", 0), 0u);
  EXPECT_NE(distractors.find(",plume,"), std::string::npos);
  // Same seed: the same files; another seed: other bytes.
  const fs::path again = temp("again"), other = temp("other");
  ASSERT_EQ(run("render --config " + config + " --out " + again.string() +
                " --frames 3 --seed 4 --plumes 1 --start 1.5"),
            0);
  ASSERT_EQ(run("render --config " + config + " --out " + other.string() +
                " --frames 1 --seed 5 --plumes 1 --start 1.5"),
            0);
  EXPECT_EQ(read(out / "cam2" / "000002.png"), read(again / "cam2" / "000002.png"));
  EXPECT_EQ(read(out / "spots.csv"), read(again / "spots.csv"));
  EXPECT_NE(read(out / "cam1" / "000000.png"), read(other / "cam1" / "000000.png"));
  // 16-bit TIFF for a Mono16 camera.
  std::string text = read(config);
  for (size_t p = text.find("Mono8"); p != std::string::npos; p = text.find("Mono8", p))
    text.replace(p, 5, "Mono16");
  const fs::path cfg16 = temp("mono16.yaml");
  std::ofstream(cfg16) << text;
  const fs::path out16 = temp("mono16");
  ASSERT_EQ(run("render --config " + cfg16.string() + " --out " + out16.string() +
                " --frames 1 --format tiff --noise-free"),
            0);
  const ImageFolder f16 = ImageFolder::open(out16.string());
  EXPECT_EQ(f16.frames[0].file, "cam1/000000.tif");
  EXPECT_EQ(f16.load(f16.frames[0]).format, PixelFormat::kMono16);
  for (const fs::path& p : {out, again, other, out16, cfg16}) fs::remove_all(p);
}

TEST(RenderCommand, ExitCodesAndHelp) {
  const std::string config = "--config " + kSource + "/config/paper-rig.yaml";
  const fs::path out = temp("codes");
  EXPECT_EQ(run("render --out " + out.string()), 2);  // no --config
  EXPECT_EQ(run("render " + config), 2);              // no --out
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --frames 0"), 2);
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --seed -3"), 2);
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --trajectory loop"), 2);
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --format jpeg"), 2);
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --drop-spots 2"), 2);
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --occlude wall3:0:1:0:1"), 2);
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --occlude wall1:0:1:0"), 2);
  EXPECT_EQ(run("render --config /nonexistent.yaml --out " + out.string()), 2);
  EXPECT_FALSE(fs::exists(out));  // nothing written on bad usage
  // An existing non-folder or a non-empty folder: bad input (2); a folder that cannot be
  // created: a runtime failure (3).
  fs::create_directories(out);
  std::ofstream(out / "file") << "x";
  EXPECT_EQ(run("render " + config + " --out " + (out / "file").string() + " --frames 1"), 2);
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --frames 1"), 2);
  EXPECT_EQ(run("render " + config + " --out " + (out / "file" / "sub").string() + " --frames 1"),
            3);
  EXPECT_EQ(run("render " + config + " --out " + out.string() + " --frames 1 --overwrite"), 0);
  const std::string msg = output("render " + config + " --out " + out.string() + " --frames 1");
  EXPECT_NE(msg.find("is not empty"), std::string::npos) << msg;
  const std::string help = output("render --help");
  for (const char* opt :
       {"--config FILE", "--out DIR", "--trajectory", "--frames N", "--seed S", "--start S",
        "--time-origin", "--format", "--noise-free", "--plumes N", "--glints N", "--reflections",
        "--occlude", "--drop-spots", "--hot-pixels", "--overwrite", "--timing"})
    EXPECT_NE(help.find(opt), std::string::npos) << opt;
  EXPECT_NE(output("--help").find("render"), std::string::npos);
  const std::string timing =
      output("render " + config + " --out " + out.string() + " --frames 2 --overwrite --timing");
  EXPECT_NE(timing.find("images/s on one core"), std::string::npos) << timing;
  fs::remove_all(out);
}

}  // namespace
}  // namespace planepose
