#include "planepose/solver.hpp"

namespace planepose {

std::optional<Rigid3> solve_tm(const Target& target, std::span<const Vec3> points_in_world) {
  if (points_in_world.size() != target.tm_points_in_body.size()) return std::nullopt;
  // Horn / Umeyama: the paper's stereo baseline measures body-fixed points in 3D and fits the
  // rigid motion that maps the body model onto them.
  return absolute_orientation(target.tm_points_in_body, points_in_world);
}

}  // namespace planepose
