// Constant-velocity prediction of the pose from the last two verified poses.
#include "planepose/associate.hpp"

namespace planepose {

void MotionPredictor::update(const Rigid3& world_from_body, int64_t t_ns) {
  pose_[0] = pose_[1];
  t_[0] = t_[1];
  pose_[1] = world_from_body;
  t_[1] = t_ns;
  history_ = history_ < 2 ? history_ + 1 : 2;
}

Rigid3 MotionPredictor::predict(int64_t t_ns) const {
  if (history_ == 0) return zero_;
  if (history_ == 1) return pose_[1];
  const double dt = static_cast<double>(t_[1] - t_[0]);
  if (!(dt > 0)) return pose_[1];
  const double k = static_cast<double>(t_ns - t_[1]) / dt;
  Rigid3 p;
  p.rotation =
      exp_so3(k * log_so3(pose_[1].rotation * pose_[0].rotation.transpose())) * pose_[1].rotation;
  p.translation = pose_[1].translation + k * (pose_[1].translation - pose_[0].translation);
  return p;
}

}  // namespace planepose
