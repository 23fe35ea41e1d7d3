// Image folders (docs/formats.md): frames.csv and truth.csv, read strictly and written
// incrementally.
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "planepose/csv.hpp"
#include "planepose/imageio.hpp"

namespace planepose {

namespace {

namespace fs = std::filesystem;
using namespace csv;

constexpr const char* kFrameColumns[] = {"seq", "camera", "timestamp_ns", "file"};
constexpr const char* kTruthColumns[] = {"seq", "timestamp_ns", "x_mm", "y_mm", "z_mm",
                                         "qw",  "qx",           "qy",   "qz"};

}  // namespace

std::vector<FrameRecord> parse_frames_csv(const std::string& text, const std::string& source) {
  std::vector<FrameRecord> out;
  bool header = false;
  std::set<std::pair<int64_t, std::string>> seen;
  std::map<std::string, std::pair<int64_t, int>> last_time;  // camera -> (timestamp, line)
  for_each_line(text, [&](int line, const std::vector<std::string>& cells) {
    auto fail = [&](const std::string& what) { throw ImageIoError(source, line, what); };
    if (!header) {
      check_header(cells, kFrameColumns, source, line);
      header = true;
      return;
    }
    if (cells.size() < 4)
      fail("expected 4 columns seq,camera,timestamp_ns,file, found " +
           std::to_string(cells.size()));
    FrameRecord f;
    f.line = line;
    if (!parse_int(cells[0], &f.seq) || f.seq < 0)
      fail("column seq: expected an integer >= 0, found '" + cells[0] + "'");
    f.camera = cells[1];
    if (f.camera.empty()) fail("column camera: expected a camera id, found an empty cell");
    if (!parse_int(cells[2], &f.timestamp_ns))
      fail("column timestamp_ns: expected an integer (ns), found '" + cells[2] + "'");
    f.file = cells[3];
    if (f.file.empty()) fail("column file: expected an image file name, found an empty cell");
    if (!seen.insert({f.seq, f.camera}).second)
      fail("seq " + std::to_string(f.seq) + " of camera '" + f.camera + "' is listed twice");
    const auto it = last_time.find(f.camera);
    if (it != last_time.end() && f.timestamp_ns <= it->second.first)
      fail("timestamp_ns " + std::to_string(f.timestamp_ns) + " of camera '" + f.camera +
           "' is not after its previous frame's " + std::to_string(it->second.first) + " (line " +
           std::to_string(it->second.second) + ")");
    last_time[f.camera] = {f.timestamp_ns, line};
    out.push_back(f);
  });
  if (!header) throw ImageIoError(source, 1, "expected the header seq,camera,timestamp_ns,file");
  return out;
}

const std::string& truth_csv_header() {
  static const std::string header = [] {
    std::string h;
    for (const char* c : kTruthColumns) {
      if (!h.empty()) h += ',';
      h += c;
    }
    return h;
  }();
  return header;
}

std::string format_truth_csv_row(int64_t seq, int64_t timestamp_ns,
                                 const Rigid3& ground_from_body) {
  const Vec3& t = ground_from_body.translation;
  const Quat q = ground_from_body.quaternion();
  std::string row = std::to_string(seq) + ',' + std::to_string(timestamp_ns);
  for (double v : {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()}) {
    row += ',';
    row += shortest(v);
  }
  return row;
}

std::vector<TruthRecord> parse_truth_csv(const std::string& text, const std::string& source) {
  std::vector<TruthRecord> out;
  bool header = false;
  for_each_line(text, [&](int line, const std::vector<std::string>& cells) {
    auto fail = [&](const std::string& what) { throw ImageIoError(source, line, what); };
    if (!header) {
      check_header(cells, kTruthColumns, source, line);
      header = true;
      return;
    }
    if (cells.size() < 9) fail("expected 9 columns, found " + std::to_string(cells.size()));
    TruthRecord t;
    if (!parse_int(cells[0], &t.seq) || t.seq < 0)
      fail("column seq: expected an integer >= 0, found '" + cells[0] + "'");
    if (!parse_int(cells[1], &t.timestamp_ns))
      fail("column timestamp_ns: expected an integer (ns), found '" + cells[1] + "'");
    double v[7];
    for (int i = 0; i < 7; ++i)
      if (!parse_double(cells[static_cast<size_t>(i + 2)], &v[i]))
        fail(std::string("column ") + kTruthColumns[i + 2] + ": expected a number, found '" +
             cells[static_cast<size_t>(i + 2)] + "'");
    if (!out.empty() && t.seq <= out.back().seq)
      fail("seq " + std::to_string(t.seq) + " is not after the previous row's " +
           std::to_string(out.back().seq));
    const Quat q(v[3], v[4], v[5], v[6]);
    if (q.norm() < 1e-9) fail("quaternion qw,qx,qy,qz is zero");
    t.ground_from_body.translation = Vec3(v[0], v[1], v[2]);
    t.ground_from_body.rotation = q.normalized().toRotationMatrix();
    out.push_back(t);
  });
  if (!header)
    throw ImageIoError(source, 1,
                       "expected the header seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz");
  return out;
}

ImageFolder ImageFolder::open(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw ImageIoError(dir, 0, "not a directory");
  ImageFolder f;
  f.dir = dir;
  const std::string frames = (fs::path(dir) / "frames.csv").string();
  f.frames = parse_frames_csv(read_text(frames), frames);
  if (f.frames.empty()) throw ImageIoError(frames, 0, "lists no frames");
  const fs::path truth = fs::path(dir) / "truth.csv";
  if (fs::exists(truth, ec)) f.truth = parse_truth_csv(read_text(truth.string()), truth.string());
  return f;
}

std::string ImageFolder::path_of(const FrameRecord& f) const {
  const fs::path p(f.file);
  return p.is_absolute() ? p.string() : (fs::path(dir) / p).string();
}

Image ImageFolder::load(const FrameRecord& f) const {
  try {
    return read_image(path_of(f));
  } catch (const ImageIoError& e) {
    // Say which row of frames.csv led there.
    throw ImageIoError((fs::path(dir) / "frames.csv").string(), f.line, e.what());
  }
}

ImageFolderWriter::ImageFolderWriter(const std::string& dir, bool with_truth) : dir_(dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw ImageIoError(dir, 0, "cannot create the folder: " + ec.message());
  if (!fs::is_directory(dir, ec)) throw ImageIoError(dir, 0, "exists and is not a folder");
  add_table("frames.csv", "seq,camera,timestamp_ns,file");
  if (with_truth) truth_ = add_table("truth.csv", truth_csv_header());
}

int ImageFolderWriter::add_table(const std::string& name, const std::string& header) {
  Table t;
  t.path = (fs::path(dir_) / name).string();
  t.out.open(t.path, std::ios::binary | std::ios::trunc);
  if (!t.out) throw ImageIoError(t.path, 0, std::string("cannot create: ") + std::strerror(errno));
  tables_.push_back(std::move(t));
  write_line(tables_.back(), header);
  return static_cast<int>(tables_.size()) - 1;
}

void ImageFolderWriter::write_line(Table& t, const std::string& line) {
  t.out << line << '\n';
  if (!t.out) throw ImageIoError(t.path, 0, std::string("write failed: ") + std::strerror(errno));
}

void ImageFolderWriter::row(int table, const std::string& line) {
  write_line(tables_.at(static_cast<size_t>(table)), line);
}

void ImageFolderWriter::add_frame(int64_t seq, const std::string& camera, int64_t timestamp_ns,
                                  const std::string& file, const ImageView& image) {
  const fs::path p = fs::path(dir_) / file;
  std::error_code ec;
  if (p.has_parent_path()) fs::create_directories(p.parent_path(), ec);
  if (ec)
    throw ImageIoError(p.parent_path().string(), 0, "cannot create the folder: " + ec.message());
  write_image(p.string(), image);
  write_line(tables_[0],
             std::to_string(seq) + "," + camera + "," + std::to_string(timestamp_ns) + "," + file);
}

void ImageFolderWriter::add_truth(int64_t seq, int64_t timestamp_ns,
                                  const Rigid3& ground_from_body) {
  if (truth_ < 0) throw ImageIoError(dir_, 0, "this folder was opened without truth.csv");
  write_line(tables_[static_cast<size_t>(truth_)],
             format_truth_csv_row(seq, timestamp_ns, ground_from_body));
}

void ImageFolderWriter::close() {
  for (Table& t : tables_) {
    if (!t.out.is_open()) continue;
    t.out.flush();
    if (!t.out) throw ImageIoError(t.path, 0, std::string("write failed: ") + std::strerror(errno));
    t.out.close();
    if (t.out.fail()) throw ImageIoError(t.path, 0, "close failed");
  }
}

}  // namespace planepose
