// Calibration of a rig (issue 8, paper section 3): the walls from total-station points, each
// camera's pose to its wall (and its intrinsics) from images of dark marks surveyed on the wall,
// the ground frame from the vehicle at its zero pose, and the target's own geometry (beam
// directions, disk centres) from spots seen at known attitudes. Pure functions over value types:
// the command line (planepose calibrate) reads the files, writes the rig YAML and the report.
//
// Bad input (too few points, a unit mistake, marks that do not match) is a CalibInputError that
// says what is wrong and what would fix it; a calibration that ran but fails its own quality
// checks comes back with `passed` false and its `problems` listed.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "planepose/core.hpp"
#include "planepose/geometry.hpp"
#include "planepose/image.hpp"
#include "planepose/rig.hpp"

namespace planepose {

class CalibInputError : public std::runtime_error {
 public:
  // what() = "SOURCE[:LINE]: WHAT; FIX" (source may be empty when the input is not a file).
  CalibInputError(const std::string& source, int line, const std::string& what,
                  const std::string& fix);
};

// --- total-station CSV files ---

// A named point: a calibration mark (wall frame) or a prism (instrument or body frame).
struct SurveyedPoint {
  std::string id;
  Vec3 position_mm = Vec3::Zero();
  int line = 0;  // in its file, for messages
};
// Header `id,x_mm,y_mm[,z_mm]` (z 0 when the column is absent; `require_z` makes it mandatory);
// ids unique. Throws CalibInputError naming the line.
std::vector<SurveyedPoint> parse_points_csv(const std::string& text, const std::string& source,
                                            bool require_z = false);

// A point scanned on a wall, in the instrument frame: header `wall,x_mm,y_mm,z_mm`.
struct WallPoint {
  std::string wall;
  Vec3 position_mm = Vec3::Zero();
  int line = 0;
};
std::vector<WallPoint> parse_wall_points_csv(const std::string& text, const std::string& source);

// Unit check: coordinates that span less than `min_extent_mm` although they should span metres
// are almost certainly metres (or points all in one spot). Throws CalibInputError saying so.
void check_extent_mm(const std::vector<Vec3>& points, double min_extent_mm,
                     const std::string& source, const std::string& what);

// --- walls (paper 3.1) ---

struct WallsOptions {
  int min_points = 20;            // per wall
  double min_extent_mm = 500.0;   // points must span this in both in-plane directions
  double max_flatness_mm = 3.0;   // RMS of the inliers about their plane
  double outlier_mm = 5.0;        // a point further than max(this, 5 robust sigma) is rejected
  double wrong_wall_mm = 100.0;   // further than this from its plane: labelled with the wrong wall
  double max_parallel_deg = 5.0;  // sanity of two walls meant to face each other
  double min_distance_mm = 1000.0;
  double max_distance_mm = 100000.0;
  std::string check() const;
};

struct WallFit {
  std::string id;
  int points = 0;                   // used (inliers)
  std::vector<int> rejected_lines;  // outliers, by CSV line
  std::vector<double> rejected_mm;  // their distance from the plane
  PlaneFit fit;                     // in the instrument frame
  double flatness_rms_mm = 0, flatness_max_mm = 0;
  double normal_sigma_deg = 0;  // 1-sigma tilt of the normal (largest axis), from the residuals
  double offset_sigma_mm = 0;   // 1-sigma of the plane offset at the points' centroid
  Rigid3 instrument_from_wall;
  double x_min_mm = 0, x_max_mm = 0, y_min_mm = 0, y_max_mm = 0;  // points' extent, wall frame
};

struct WallsCalibration {
  std::vector<WallFit> walls;  // in the order of the ids asked for; walls[0] defines world
  Rigid3 world_from_instrument;
  std::vector<Rigid3> world_from_wall;  // [0] = identity
  // Wall k (k >= 1) against wall 1: angle between the planes and the distance of wall k's
  // centroid from wall 1's plane.
  std::vector<double> parallelism_deg, distance_mm;
  bool passed = false;
  std::vector<std::string> problems;
};

// Fits each wall's plane (robust TLS: RANSAC then iterated rejection) and builds the wall frames
// (documented in calibrate --help): z the plane normal, y the instrument's up axis (a levelled
// total station: instrument +z) projected into the wall, x = y x z. Wall 1's z points into the
// room (towards the instrument); another wall's z points the same way as wall 1's when they face
// each other within 45 deg, else into the room. Wall 1's origin is the foot on it of
// `origin_in_instrument`; another wall's origin is the foot of wall 1's origin on it.
WallsCalibration calibrate_walls(const std::vector<WallPoint>& points,
                                 const std::vector<std::string>& wall_ids,
                                 const Vec3& origin_in_instrument, const WallsOptions& options,
                                 const std::string& source);

// --- calibration marks in images ---

struct MarkDetectorOptions {
  double min_radius_px = 2.0;  // equivalent-disc radius of a mark's blob
  double max_radius_px = 40.0;
  double min_contrast_dn = 15.0;  // wall level minus the mark's darkest level
  double max_elongation = 4.0;    // major / minor axis of the blob
  double min_fill = 0.5;          // blob area / bounding-ellipse area (rejects rings, lines)
  std::string check() const;
};

struct DetectedMark {
  Vec2 pixel = Vec2::Zero();  // darkness-weighted centroid (pixel centres, origin top-left)
  double radius_px = 0;
  double contrast_dn = 0;
  int area_px = 0;
};

// Dark discs on a lit wall: local wall level (a wide median), darkness threshold, connected
// components, shape gates, then the darkness-weighted centroid over a window around each blob
// (signed weights: noise of the surrounding wall averages out instead of pulling the centre).
std::vector<DetectedMark> detect_marks(const ImageView& image, const MarkDetectorOptions& options);

struct MarkMatchOptions {
  double search_px = 400.0;  // largest common shift of the predictions (a prior degrees off)
  double gate_px = 60.0;     // a candidate pair: detection within this of a mark's predicted pixel
  double inlier_px = 4.0;    // RANSAC homography inlier distance (undistorted pixels)
  int iterations = 2000;
  uint64_t seed = 1;
  std::string check() const;
};

struct MarkMatch {
  int detection = -1;  // index into the detections
  int mark = -1;       // index into the surveyed marks
};

// Matches detections to surveyed marks: candidates from the prior camera model's predictions
// (after the common shift voted by all detection-prediction offsets), a RANSAC homography (wall
// plane -> undistorted pixels) over them, then mutual nearest neighbours under that homography.
// Missing and extra marks are normal.
std::vector<MarkMatch> match_marks(const std::vector<DetectedMark>& detections,
                                   const std::vector<SurveyedPoint>& marks,
                                   const CameraModel& prior, const MarkMatchOptions& options);

// --- camera to wall (and intrinsics) ---

struct CameraCalibOptions {
  bool estimate_intrinsics = false;  // needs >= min_views_for_intrinsics views
  int min_views_for_intrinsics = 3;
  int min_marks = 8;              // per view, after outlier rejection
  int min_marks_intrinsics = 20;  // per view when intrinsics are estimated
  double survey_sigma_mm = 0.3;   // total-station noise of each mark coordinate
  double outlier_sigmas = 5.0;    // residual above this many RMS (and above 0.5 px): rejected
  double max_rms_px = 1.0;        // check: reprojection RMS
  double min_spread = 0.15;       // check: marks' sigma_2/sigma_1 in the wall plane (collinear)
  double min_coverage = 0.1;      // check: marks' hull area / image area (clustered)
  MarkDetectorOptions detector;
  MarkMatchOptions match;
  std::string check() const;
};

struct MarkResidual {
  std::string id;
  int view = 0;
  Vec2 pixel = Vec2::Zero();     // detected
  Vec2 residual = Vec2::Zero();  // detected - projected surveyed position (px)
  bool rejected = false;
};

struct CameraCalibration {
  CameraModel model;  // camera_from_wall of view 0; intrinsics estimated or the prior's
  std::vector<Rigid3> camera_from_wall_views;
  int views = 0;
  int marks_used = 0;
  int marks_detected = 0;  // all views
  double rms_px = 0;       // of the residuals below (per coordinate), the rejected marks left out
  std::vector<MarkResidual> residuals;
  // 1-sigma (Ceres covariance, scaled by the fit's residual variance where it is larger):
  // rotation of view 0 as a small-angle vector in the camera frame (deg), camera centre in the
  // wall frame (mm), and fx, fy, cx, cy, k1, k2, p1, p2, k3 (zero when not estimated).
  Vec3 rotation_sigma_deg = Vec3::Zero();
  Vec3 centre_sigma_mm = Vec3::Zero();
  std::vector<double> intrinsics_sigma;
  double spread = 0, coverage = 0;
  bool passed = false;
  std::vector<std::string> problems;
};

// One view: an image's detections with their matches (from detect_marks / match_marks).
struct MarkView {
  std::string source;  // the image file, for messages
  std::vector<DetectedMark> detections;
  std::vector<MarkMatch> matches;
};

// camera_from_wall (and intrinsics) from matched views: OpenCV (solvePnP, or calibrateCamera when
// intrinsics are estimated) for the start, then a Ceres bundle adjustment with the marks'
// surveyed positions as parameters under their survey noise, outlier rejection, covariance.
// Throws CalibInputError when a view has too few matched marks.
CameraCalibration calibrate_camera(const std::vector<MarkView>& views,
                                   const std::vector<SurveyedPoint>& marks,
                                   const CameraModel& prior, const CameraCalibOptions& options);

// --- the zero pose (ground frame) ---

struct ZeroCalibration {
  Rigid3 world_from_ground;
  int samples = 0;                   // prisms or poses
  double rms_mm = 0;                 // prisms: fit residual RMS
  std::vector<std::string> ids;      // prisms
  std::vector<double> residuals_mm;  // prisms
  // Spread (1-sigma): of the poses, or of the estimate from the prism residuals.
  Vec3 position_sigma_mm = Vec3::Zero();
  Vec3 rotation_sigma_arcsec = Vec3::Zero();  // small-angle vector in the ground frame
  bool passed = false;
  std::vector<std::string> problems;
};

// From prisms on the vehicle: their body coordinates and the same prisms measured (world frame)
// at the zero pose; matched by id. Needs >= 3 non-collinear common prisms.
ZeroCalibration zero_from_prisms(const std::vector<SurveyedPoint>& in_body,
                                 const std::vector<SurveyedPoint>& in_world, double max_rms_mm,
                                 const std::string& source);

// From poses measured while the vehicle stood at its zero pose with a configured
// world_from_ground: the mean pose (quaternion mean) composed onto it, and the poses' spread.
ZeroCalibration zero_from_poses(const std::vector<Rigid3>& ground_from_body,
                                const Rigid3& configured_world_from_ground, double max_spread_mm,
                                double max_spread_arcsec);

// --- the target (paper 4.3: the laser disks' manufacturing errors) ---

// One spot seen at a known attitude: `pose` indexes the attitudes, the label says which disk,
// beam and end, the pixel is the detected centroid in camera `camera`.
struct TargetObservation {
  int pose = -1;
  int camera = -1;
  SpotLabel label;
  Vec2 pixel = Vec2::Zero();
};

struct TargetCalibOptions {
  double pixel_sigma_px = 0.03;  // centroid noise; the fit's own residuals scale it when larger
  int min_poses = 5;
  int min_spots_per_end = 3;
  double bent_sigmas = 3.0;  // a beam is reported bent when straightness exceeds this many sigma
  double max_rms_px = 0.5;   // check
  std::string check() const;
};

struct BeamCalib {
  int disk = 0, beam = 0;
  Vec3 plus_in_body = Vec3::Zero();   // unit direction of the + end
  Vec3 minus_in_body = Vec3::Zero();  // unit direction of the - end (about -plus)
  int spots = 0;
  // Angle between the + end and the reversed - end (0 for a straight beam), and the beam's
  // (mean line's) angle from its disk's fitted plane; arcsec with their 1-sigma.
  double straightness_arcsec = 0, straightness_sigma_arcsec = 0;
  double off_plane_arcsec = 0, off_plane_sigma_arcsec = 0;
  Vec3 direction_sigma_arcsec = Vec3::Zero();  // + end, per body axis
  Vec3 line_in_body = Vec3::Zero();            // the beam's line: mean of + and reversed -
  double line_sigma_arcsec = 0;                // its tilt (both transverse axes together)
  bool bent = false;
};

struct DiskCalib {
  Vec3 center_in_body = Vec3::Zero();
  Vec3 center_sigma_mm = Vec3::Zero();
  Vec3 normal_in_body = Vec3::UnitY();  // fitted fan plane, sign as configured
};

struct TargetCalibration {
  Target target;  // the calibrated model: centres, mean beam lines, fitted normals
  std::vector<DiskCalib> disks;
  std::vector<BeamCalib> beams;
  int observations = 0;
  double rms_px = 0;
  bool passed = false;
  std::vector<std::string> problems;
};

// One row of the attitude device's CSV `seq,alpha_deg,beta_deg,gamma_deg[,x_mm,y_mm,z_mm]`:
// ground_from_body with the paper's Euler angles (pitch about Z, yaw about Y, roll about X) and
// the stage position (0 when the columns are absent).
struct KnownAttitude {
  int64_t seq = 0;
  Rigid3 ground_from_body;
  int line = 0;
};
std::vector<KnownAttitude> parse_attitudes_csv(const std::string& text, const std::string& source);

// Joint Ceres adjustment of every disk's centre and every beam end's direction (body frame) from
// spots at known attitudes (`world_from_body` per pose: the attitude device's angles composed
// with the rig's world_from_ground), with the rig's calibrated walls and cameras held fixed.
// Each end has its own direction, so that a bent or non-coplanar beam shows. Throws
// CalibInputError when the data cannot determine the target.
TargetCalibration calibrate_target(const Rig& rig, const std::vector<Rigid3>& world_from_body,
                                   const std::vector<TargetObservation>& observations,
                                   const TargetCalibOptions& options);

}  // namespace planepose
