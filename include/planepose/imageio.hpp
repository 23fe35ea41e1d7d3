// Image files and image folders (docs/formats.md): 8- and 16-bit grayscale PNG and TIFF through
// OpenCV, frames.csv (seq,camera,timestamp_ns,file) and truth.csv
// (seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz). Readers reject malformed input with the file, the
// line and what was expected.
#pragma once

#include <array>
#include <cstdint>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "planepose/core.hpp"
#include "planepose/render.hpp"  // ImageView, PixelFormat

namespace planepose {

// A file that cannot be read or written, or malformed content. what() starts with the file
// (and ":LINE" for text files) and says what was expected.
class ImageIoError : public std::runtime_error {
 public:
  ImageIoError(std::string file, int line, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }  // 1-based; 0 when not tied to a line

 private:
  std::string file_;
  int line_;
};

// An owning grayscale image, rows packed (stride = width * bytes per pixel).
struct Image {
  int width = 0, height = 0;
  PixelFormat format = PixelFormat::kMono8;
  std::vector<uint8_t> data;

  Image() = default;
  Image(int w, int h, PixelFormat f);
  ImageView view();
  std::ptrdiff_t stride() const {
    return static_cast<std::ptrdiff_t>(width) * bytes_per_pixel(format);
  }
  // Pixel value (DN of the format).
  int at(int x, int y) const;
};

// Writes a PNG (".png") or TIFF (".tif", ".tiff"), 8 or 16 bit as the view's format.
void write_image(const std::string& path, const ImageView& image);
// Reads an 8- or 16-bit single-channel PNG or TIFF; anything else is an ImageIoError.
Image read_image(const std::string& path);

// A marker drawn on a picture for people (not for measurement): a circle with a label.
struct ImageMark {
  enum class Kind : int8_t { kSpot, kRejected, kDistractor };
  Vec2 pixel = Vec2::Zero();  // pixel centres, origin at the centre of the top-left pixel
  double radius_px = 6.0;
  std::string label;
  Kind kind = Kind::kSpot;
};

// Writes a colour PNG of a grayscale frame for a person to look at: levels stretched between
// the 1st and the 99.9th percentile (so that dim spots on a dark wall show), spots circled in
// green with their labels, rejected blobs in red, distractors in orange, and a legend line.
void write_annotated_png(const std::string& path, const ImageView& image,
                         const std::vector<ImageMark>& marks, const std::string& title);

// --- image folders ---

struct FrameRecord {
  int64_t seq = 0;
  std::string camera;
  int64_t timestamp_ns = 0;
  std::string file;  // relative to the folder
  int line = 0;      // in frames.csv, for messages
};

struct TruthRecord {
  int64_t seq = 0;
  int64_t timestamp_ns = 0;
  Rigid3 ground_from_body;
};

// Parse the CSV text of frames.csv / truth.csv; `source` names the file in messages. The header
// must be the documented one (further columns after it are allowed and ignored). frames.csv
// rows: seq >= 0, a camera id, a timestamp, a non-empty relative file; (seq, camera) unique;
// timestamps increasing per camera. truth.csv rows: unique increasing seq, non-zero quaternion.
std::vector<FrameRecord> parse_frames_csv(const std::string& text, const std::string& source);
std::vector<TruthRecord> parse_truth_csv(const std::string& text, const std::string& source);
// truth.csv's header line and one row of it (numbers in the shortest form that reads back the
// same), as ImageFolderWriter and `listen --truth-csv` write them.
const std::string& truth_csv_header();
std::string format_truth_csv_row(int64_t seq, int64_t timestamp_ns, const Rigid3& ground_from_body);

struct ImageFolder {
  std::string dir;
  std::vector<FrameRecord> frames;
  std::vector<TruthRecord> truth;  // empty when the folder has no truth.csv

  // Reads DIR/frames.csv and, when present, DIR/truth.csv.
  static ImageFolder open(const std::string& dir);
  std::string path_of(const FrameRecord& f) const;
  Image load(const FrameRecord& f) const;
};

// Writes an image folder as frames arrive: each image file at once and its row appended to
// frames.csv, so that a run stopped half-way leaves a valid folder. Creates DIR (and parents).
class ImageFolderWriter {
 public:
  // Extra CSV files (e.g. a spots truth) can be opened with add_table().
  explicit ImageFolderWriter(const std::string& dir, bool with_truth = true);
  // Writes the image to DIR/file (sub-folders created) and appends its frames.csv row.
  void add_frame(int64_t seq, const std::string& camera, int64_t timestamp_ns,
                 const std::string& file, const ImageView& image);
  void add_truth(int64_t seq, int64_t timestamp_ns, const Rigid3& ground_from_body);
  // A further CSV file in the folder with the given header line; returns its index for row().
  int add_table(const std::string& name, const std::string& header);
  void row(int table, const std::string& line);
  // Flushes and closes every file; errors (disk full) surface here at the latest.
  void close();
  const std::string& dir() const { return dir_; }

 private:
  struct Table {
    std::string path;
    std::ofstream out;
  };
  void write_line(Table& t, const std::string& line);
  std::string dir_;
  std::vector<Table> tables_;  // 0 frames.csv, 1 truth.csv (when with_truth), then extras
  int truth_ = -1;
};

// --- pose CSV (docs/formats.md) ---
//
// seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz,pitch_deg,yaw_deg,roll_deg,rms_px,spots_used,status,
// reason,sigma_pitch_deg,sigma_yaw_deg,sigma_roll_deg,sigma_x_mm,sigma_y_mm,sigma_z_mm
//
// The leading columns are truth.csv's, so a pose file and a truth file join on seq. Numbers are
// written in the shortest form that reads back to the same double, so that equal poses give
// byte-identical files. An INVALID pose leaves the pose and angle cells empty; a pose without a
// covariance leaves the sigma cells empty.

constexpr double kNoSigma = std::numeric_limits<double>::quiet_NaN();

struct PoseRecord {
  int64_t seq = 0;
  int64_t timestamp_ns = 0;  // mid-exposure instant
  Rigid3 ground_from_body;
  double rms_px = 0.0;
  int spots_used = 0;
  PoseStatus status = PoseStatus::kInvalid;
  std::string reason = "none";  // a PoseReason name (to_string in pipeline.hpp); no commas
  // 1-sigma of pitch, yaw, roll (deg) and x, y, z (mm), the error keys' order; NaN: none.
  std::array<double, 6> sigma = {kNoSigma, kNoSigma, kNoSigma, kNoSigma, kNoSigma, kNoSigma};
  int line = 0;  // in the file it was read from, for messages
};

const std::string& pose_csv_header();
std::string format_pose_csv_row(const PoseRecord& pose);
// Rows in file order; seq strictly increasing; status one of OK, DEGRADED, INVALID.
std::vector<PoseRecord> parse_pose_csv(const std::string& text, const std::string& source);
std::vector<PoseRecord> read_pose_csv(const std::string& path);
std::vector<TruthRecord> read_truth_csv(const std::string& path);

}  // namespace planepose
