// Vehicle motions: ground_from_body against time, named (docs/rig.md) or from a CSV file in the
// truth.csv layout (docs/formats.md). Pure code: the CSV arrives as text.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "planepose/core.hpp"

namespace planepose {

enum class TrajectoryKind {
  kPaper51,    // alpha = 10 sin(0.2 pi t), beta = 20 cos(0.2 pi t), gamma = 10 cos(0.2 pi t) deg
  kPaper52,    // alpha = 10 sin(0.2 pi t), beta = 20 cos(0.2 pi t), gamma = 0.5 t deg
  kStatic,     // the zero pose
  kPitchOnly,  // alpha = 10 sin(0.2 pi t)
  kYawOnly,    // beta = 20 cos(0.2 pi t)
  kRollOnly,   // gamma = 0.5 t
  kTable,      // samples from a CSV, interpolated
};

// A malformed trajectory CSV: what() names the source, the line and what was expected.
class TrajectoryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The motion's rates at an instant: the body's angular velocity in the body frame (rad/s) and
// its origin's velocity in the ground frame (mm/s), as pose_t carries them.
struct BodyRates {
  Vec3 angular_velocity_in_body = Vec3::Zero();
  Vec3 velocity_in_ground = Vec3::Zero();
};

class Trajectory {
 public:
  explicit Trajectory(TrajectoryKind kind = TrajectoryKind::kPaper51) : kind_(kind) {}
  // paper-5.1, paper-5.2, static, single-axis-{pitch,yaw,roll}; nullopt for other names.
  static std::optional<Trajectory> named(const std::string& name);
  // Header seq,timestamp_ns,x_mm,y_mm,z_mm,qw,qx,qy,qz (extra columns after these are allowed);
  // timestamps strictly increasing; quaternions normalised. Time 0 is the first row.
  static Trajectory from_csv(const std::string& text, const std::string& source);

  TrajectoryKind kind() const { return kind_; }
  std::string name() const;
  // Pose at t seconds from the start. Tables interpolate (linear position, slerp attitude) and
  // hold their first and last rows outside their span.
  Rigid3 ground_from_body(double t_s) const;
  BodyRates rates(double t_s) const;
  // Span of a table in seconds; 0 for the named, unbounded motions.
  double duration_s() const;

 private:
  struct Sample {
    int64_t t_ns;
    Vec3 position;
    Quat attitude;
  };
  TrajectoryKind kind_;
  std::string source_;
  std::vector<Sample> samples_;
};

}  // namespace planepose
