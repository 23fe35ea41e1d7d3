#include <cmath>

#include "planepose/study.hpp"

namespace planepose {

std::optional<TrajectoryKind> parse_trajectory(const std::string& name) {
  if (name == "paper-5.1") return TrajectoryKind::kPaper51;
  if (name == "paper-5.2") return TrajectoryKind::kPaper52;
  if (name == "static") return TrajectoryKind::kStatic;
  if (name == "single-axis-pitch") return TrajectoryKind::kPitchOnly;
  if (name == "single-axis-yaw") return TrajectoryKind::kYawOnly;
  if (name == "single-axis-roll") return TrajectoryKind::kRollOnly;
  return std::nullopt;
}

const char* to_string(TrajectoryKind k) {
  switch (k) {
    case TrajectoryKind::kPaper51:
      return "paper-5.1";
    case TrajectoryKind::kPaper52:
      return "paper-5.2";
    case TrajectoryKind::kStatic:
      return "static";
    case TrajectoryKind::kPitchOnly:
      return "single-axis-pitch";
    case TrajectoryKind::kYawOnly:
      return "single-axis-yaw";
    case TrajectoryKind::kRollOnly:
      return "single-axis-roll";
  }
  return "?";
}

Rigid3 trajectory_ground_from_body(TrajectoryKind kind, double t) {
  const double w = 0.2 * kPi;
  Euler e;
  switch (kind) {
    case TrajectoryKind::kPaper51:
      e = {deg_to_rad(10 * std::sin(w * t)), deg_to_rad(20 * std::cos(w * t)),
           deg_to_rad(10 * std::cos(w * t)), false};
      break;
    case TrajectoryKind::kPaper52:
      e = {deg_to_rad(10 * std::sin(w * t)), deg_to_rad(20 * std::cos(w * t)),
           deg_to_rad(0.5 * t), false};
      break;
    case TrajectoryKind::kStatic:
      break;
    case TrajectoryKind::kPitchOnly:
      e.pitch = deg_to_rad(10 * std::sin(w * t));
      break;
    case TrajectoryKind::kYawOnly:
      e.yaw = deg_to_rad(20 * std::cos(w * t));
      break;
    case TrajectoryKind::kRollOnly:
      e.roll = deg_to_rad(0.5 * t);
      break;
  }
  Rigid3 g;
  g.rotation = rotation_from_euler(e);
  return g;
}

ErrorVector pose_error(const Rigid3& est, const Rigid3& truth) {
  const Euler a = euler_from_rotation(est.rotation);
  const Euler b = euler_from_rotation(truth.rotation);
  const Vec3 dp = est.translation - truth.translation;
  return {rad_to_deg(wrap_angle(a.pitch - b.pitch)), rad_to_deg(wrap_angle(a.yaw - b.yaw)),
          rad_to_deg(wrap_angle(a.roll - b.roll)), dp.x(), dp.y(), dp.z()};
}

}  // namespace planepose
