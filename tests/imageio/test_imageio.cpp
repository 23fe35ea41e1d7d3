// Image files and image folders: lossless round trips, strict CSV readers with file and line.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "planepose/imageio.hpp"
#include "planepose/render.hpp"
#include "support/rigs.hpp"
#include "support/scratch.hpp"

namespace planepose {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path p = testing::scratch_dir() / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

// A rendered frame: noise, spots and the full level range, the content the files must keep.
Image rendered(PixelFormat format) {
  Rig rig = testing::make_rig();
  for (Camera& c : rig.cameras) c.pixel_format = format;
  RenderOptions o;
  o.noise_bank_log2 = 18;
  o.spot_peak_dn = 400;  // saturates: 0 ... full scale all present
  o.plumes.count = 1;
  Renderer r(rig, o, 3);
  Image img(rig.cameras[0].model.width, rig.cameras[0].model.height, format);
  EXPECT_EQ(r.render(
                0, 0, [&](int64_t) { return rig.world_from_ground; }, img.view()),
            RenderStatus::kOk);
  return img;
}

TEST(ImageFiles, RoundTripIsLosslessFor8And16BitPngAndTiff) {
  const fs::path dir = temp_dir("roundtrip");
  for (const PixelFormat f : {PixelFormat::kMono8, PixelFormat::kMono16}) {
    Image img = rendered(f);
    int lo = 1 << 20, hi = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        lo = std::min(lo, img.at(x, y));
        hi = std::max(hi, img.at(x, y));
      }
    EXPECT_EQ(hi, f == PixelFormat::kMono8 ? 255 : 65535);
    for (const char* ext : {".png", ".tif", ".TIFF"}) {
      const std::string path = (dir / (std::string("img") + ext)).string();
      write_image(path, img.view());
      const Image back = read_image(path);
      EXPECT_EQ(back.width, img.width);
      EXPECT_EQ(back.height, img.height);
      EXPECT_EQ(back.format, f) << path;
      EXPECT_EQ(back.data, img.data) << path;
    }
  }
  fs::remove_all(dir);
}

TEST(ImageFiles, StridedViewsAreWrittenRowByRow) {
  const fs::path dir = temp_dir("stride");
  std::vector<uint8_t> buf(10 * 16, 7);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 12; ++x)
      buf[static_cast<size_t>(y) * 16 + x] = static_cast<uint8_t>(y * 12 + x);
  const ImageView v{buf.data(), 12, 10, 16, PixelFormat::kMono8};
  write_image((dir / "s.png").string(), v);
  const Image back = read_image((dir / "s.png").string());
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 12; ++x) EXPECT_EQ(back.at(x, y), y * 12 + x);
  fs::remove_all(dir);
}

TEST(ImageFiles, ReadersRejectWhatIsNotAGrayscaleImage) {
  const fs::path dir = temp_dir("reject");
  cv::Mat colour(4, 4, CV_8UC3, cv::Scalar(1, 2, 3));
  cv::imwrite((dir / "colour.png").string(), colour);
  cv::Mat f32(4, 4, CV_32FC1, cv::Scalar(1.5));
  cv::imwrite((dir / "float.tif").string(), f32);
  write_text(dir / "text.png", "not an image");
  auto message = [](const std::string& path) {
    try {
      read_image(path);
    } catch (const ImageIoError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message((dir / "colour.png").string()).find("single-channel"), std::string::npos);
  EXPECT_NE(message((dir / "float.tif").string()).find("8- or 16-bit"), std::string::npos);
  EXPECT_NE(message((dir / "text.png").string()).find("text.png: cannot decode"),
            std::string::npos);
  EXPECT_NE(message((dir / "missing.png").string()).find("no such file"), std::string::npos);
  Image img(4, 4, PixelFormat::kMono8);
  EXPECT_THROW(write_image((dir / "x.jpg").string(), img.view()), ImageIoError);
  write_text(dir / "file", "");
  EXPECT_THROW(write_image((dir / "file" / "x.png").string(), img.view()), ImageIoError);
  fs::remove_all(dir);
}

// --- CSV ---

std::string error_of(const std::string& text) {
  try {
    parse_frames_csv(text, "DIR/frames.csv");
  } catch (const ImageIoError& e) {
    return e.what();
  }
  return "no error";
}

TEST(FramesCsv, ParsesTheDocumentedLayout) {
  const auto f = parse_frames_csv(
      "seq,camera,timestamp_ns,file\r\n0,cam1,100,cam1/0.png\r\n\r\n0,cam2,100,cam2/0.png\n"
      "1, cam1 ,200,cam1/1.png,extra\n",
      "x");
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[1].camera, "cam2");
  EXPECT_EQ(f[2].seq, 1);
  EXPECT_EQ(f[2].camera, "cam1");
  EXPECT_EQ(f[2].timestamp_ns, 200);
  EXPECT_EQ(f[2].file, "cam1/1.png");
  EXPECT_EQ(f[2].line, 5);
}

TEST(FramesCsv, MalformedFilesAreRejectedWithFileAndLine) {
  const std::string h = "seq,camera,timestamp_ns,file\n";
  const std::string ok = "0,cam1,100,a.png\n";
  const std::pair<std::string, std::string> cases[] = {
      {"", "DIR/frames.csv:1: expected the header"},
      {"seq,cam,timestamp_ns,file\n", "DIR/frames.csv:1: expected the header"},
      {h + ok + "1,cam1,200\n", "DIR/frames.csv:3: expected 4 columns"},
      {h + "x,cam1,100,a.png\n", "DIR/frames.csv:2: column seq: expected an integer >= 0"},
      {h + "-1,cam1,100,a.png\n", "DIR/frames.csv:2: column seq"},
      {h + "0,,100,a.png\n", "DIR/frames.csv:2: column camera"},
      {h + "0,cam1,1e9,a.png\n", "DIR/frames.csv:2: column timestamp_ns"},
      {h + "0,cam1,100,\n", "DIR/frames.csv:2: column file"},
      {h + ok + "\n0,cam1,200,b.png\n", "DIR/frames.csv:4: seq 0 of camera 'cam1' is listed twice"},
      {h + ok + "1,cam1,100,b.png\n",
       "DIR/frames.csv:3: timestamp_ns 100 of camera 'cam1' is not "
       "after its previous frame's 100 (line 2)"},
  };
  for (const auto& [text, want] : cases)
    EXPECT_NE(error_of(text).find(want), std::string::npos) << error_of(text) << "\nwant: " << want;
}

TEST(TruthCsv, ParsesAndRejects) {
  const auto t = parse_truth_csv(
      "seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz\n0,5,1,2,3,2,0,0,0\n1,15,1,2,3,0,0,0,1\n", "t");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_TRUE(t[0].ground_from_body.rotation.isIdentity(1e-15));
  EXPECT_EQ(t[1].timestamp_ns, 15);
  EXPECT_TRUE(t[1].ground_from_body.translation.isApprox(Vec3(1, 2, 3)));
  auto err = [](const std::string& text) {
    try {
      parse_truth_csv(text, "T");
    } catch (const ImageIoError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string h = "seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz\n";
  EXPECT_NE(err(h + "0,5,1,2,3,0,0,0,0\n").find("T:2: quaternion"), std::string::npos);
  EXPECT_NE(err(h + "0,5,1,2,x,1,0,0,0\n").find("T:2: column z_mm"), std::string::npos);
  EXPECT_NE(err(h + "1,5,1,2,3,1,0,0,0\n0,6,1,2,3,1,0,0,0\n").find("T:3: seq 0"),
            std::string::npos);
  EXPECT_NE(err("seq,timestamp_ns,x\n").find("T:1: expected the header"), std::string::npos);
}

TEST(ImageFolders, WriterAndReaderRoundTrip) {
  const fs::path dir = temp_dir("folder") / "out";  // created by the writer
  Image a = rendered(PixelFormat::kMono8), b = rendered(PixelFormat::kMono16);
  {
    ImageFolderWriter w(dir.string());
    w.add_truth(0, 2'500'000, Rigid3{rot_z(0.1), Vec3(1, 2, 3)});
    w.add_frame(0, "cam1", 0, "cam1/000000.png", a.view());
    w.add_frame(0, "cam2", 0, "cam2/000000.tif", b.view());
    const int t = w.add_table("extra.csv", "a,b");
    w.row(t, "1,2");
    w.close();
  }
  const ImageFolder f = ImageFolder::open(dir.string());
  ASSERT_EQ(f.frames.size(), 2u);
  ASSERT_EQ(f.truth.size(), 1u);
  EXPECT_EQ(f.truth[0].timestamp_ns, 2'500'000);
  EXPECT_TRUE(f.truth[0].ground_from_body.rotation.isApprox(rot_z(0.1), 1e-15));
  EXPECT_EQ(f.load(f.frames[0]).data, a.data);
  EXPECT_EQ(f.load(f.frames[1]).data, b.data);
  std::ifstream extra(dir / "extra.csv");
  std::string l1, l2;
  std::getline(extra, l1);
  std::getline(extra, l2);
  EXPECT_EQ(l1 + "|" + l2, "a,b|1,2");
  // A frame whose file is gone: the error names frames.csv and the row.
  fs::remove(dir / "cam2" / "000000.tif");
  try {
    f.load(f.frames[1]);
    FAIL();
  } catch (const ImageIoError& e) {
    EXPECT_NE(std::string(e.what()).find("frames.csv:3:"), std::string::npos) << e.what();
  }
  fs::remove_all(dir.parent_path());
}

TEST(ImageFolders, OpenRejectsAMalformedFramesCsvWithFileAndLine) {
  const fs::path dir = temp_dir("bad");
  write_text(dir / "frames.csv", "seq,camera,timestamp_ns,file\n0,cam1,0,a.png\n0,cam1,5,b.png\n");
  try {
    ImageFolder::open(dir.string());
    FAIL();
  } catch (const ImageIoError& e) {
    EXPECT_EQ(e.file(), (dir / "frames.csv").string());
    EXPECT_EQ(e.line(), 3);
  }
  write_text(dir / "frames.csv", "seq,camera,timestamp_ns,file\n");
  EXPECT_THROW(ImageFolder::open(dir.string()), ImageIoError);  // no frames
  EXPECT_THROW(ImageFolder::open((dir / "nothing").string()), ImageIoError);
  fs::remove_all(dir);
}

TEST(ImageFolders, AnUnwritableFolderIsAnError) {
  const fs::path dir = temp_dir("unwritable");
  write_text(dir / "file", "");
  EXPECT_THROW(ImageFolderWriter((dir / "file" / "sub").string()), ImageIoError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace planepose
