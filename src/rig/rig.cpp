#include "planepose/rig.hpp"

#include <cmath>
#include <limits>

namespace planepose {

Plane Wall::plane_in_world() const {
  Plane p;
  p.normal = world_from_wall.rotation.col(2);
  p.offset = p.normal.dot(world_from_wall.translation);
  return p;
}

const char* to_string(PixelFormat f) {
  return f == PixelFormat::kMono8 ? "Mono8" : "Mono16";
}

const char* to_string(TriggerMode t) {
  switch (t) {
    case TriggerMode::kFreeRun:
      return "free-run";
    case TriggerMode::kLine0:
      return "line0";
    case TriggerMode::kSoftware:
      return "software";
  }
  return "?";
}

int bytes_per_pixel(PixelFormat f) {
  return f == PixelFormat::kMono8 ? 1 : 2;
}

int Rig::spots_expected() const {
  int n = 0;
  for (const Disk& d : target.disks) n += 2 * static_cast<int>(d.beam_directions_in_body.size());
  return n;
}

Line3 beam_in_world(const Disk& disk, int beam, const Rigid3& world_from_body) {
  return {world_from_body * disk.center_in_body,
          world_from_body.rotation * disk.beam_directions_in_body[static_cast<size_t>(beam)]};
}

std::vector<PredictedSpot> predict_spots(const Rig& rig, const Rigid3& world_from_body) {
  std::vector<PredictedSpot> out;
  out.reserve(static_cast<size_t>(rig.spots_expected()));
  for (size_t d = 0; d < rig.target.disks.size(); ++d) {
    const Disk& disk = rig.target.disks[d];
    for (size_t b = 0; b < disk.beam_directions_in_body.size(); ++b) {
      const Line3 beam = beam_in_world(disk, static_cast<int>(b), world_from_body);
      for (int end : {+1, -1}) {
        const Vec3 dir = end * beam.direction;
        // First wall the ray meets; a wall met from its back (the disk on the side away from
        // the room, which is where the zero pose lies) leaves no spot.
        double best_t = std::numeric_limits<double>::infinity();
        int best_wall = -1;
        Vec3 best_in_wall = Vec3::Zero();
        for (size_t w = 0; w < rig.walls.size(); ++w) {
          const Wall& wall = rig.walls[w];
          const Rigid3 wall_from_world = wall.world_from_wall.inverse();
          const Vec3 origin_in_wall = wall_from_world * beam.point;
          const Vec3 dir_in_wall = wall_from_world.rotation * dir;
          if (std::abs(dir_in_wall.z()) < 1e-12) continue;
          const double room_side = (wall_from_world * rig.world_from_ground.translation).z();
          if (origin_in_wall.z() * room_side <= 0.0) continue;
          const double t = -origin_in_wall.z() / dir_in_wall.z();
          if (t <= 0.0 || t >= best_t) continue;
          Vec3 hit = origin_in_wall + t * dir_in_wall;
          hit.z() = 0.0;
          best_t = t;
          best_wall = static_cast<int>(w);
          best_in_wall = hit;
        }
        if (best_wall < 0) continue;
        const Wall& wall = rig.walls[static_cast<size_t>(best_wall)];
        if (!wall.contains(best_in_wall)) continue;  // the beam passes beside the wall
        PredictedSpot s;
        s.label = {static_cast<int>(d), static_cast<int>(b), end};
        s.wall = best_wall;
        s.point_in_wall = best_in_wall;
        s.point_in_world = wall.world_from_wall * best_in_wall;
        out.push_back(s);
      }
    }
  }
  return out;
}

std::vector<PredictedPixel> predict_pixels(const Rig& rig, const Rigid3& world_from_body) {
  std::vector<PredictedPixel> out;
  for (const PredictedSpot& s : predict_spots(rig, world_from_body)) {
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const Camera& cam = rig.cameras[c];
      if (cam.wall != s.wall) continue;
      const auto px = project_wall_point(cam.model, s.point_in_wall);
      if (!px || !in_image(cam.model, *px)) continue;
      out.push_back({s, static_cast<int>(c), *px});
    }
  }
  return out;
}

std::optional<Vec3> pixel_to_world(const Rig& rig, int camera_index, const Vec2& pixel) {
  const Camera& cam = rig.cameras[static_cast<size_t>(camera_index)];
  const auto p = backproject_to_wall(cam.model, pixel);
  if (!p) return std::nullopt;
  return rig.walls[static_cast<size_t>(cam.wall)].world_from_wall * *p;
}

Rigid3 ground_from_body(const Rig& rig, const Rigid3& world_from_body) {
  return rig.world_from_ground.inverse() * world_from_body;
}

Rigid3 world_from_body(const Rig& rig, const Rigid3& ground_from_body) {
  return rig.world_from_ground * ground_from_body;
}

}  // namespace planepose
