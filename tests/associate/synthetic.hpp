// Synthetic detections for the association tests: every spot the forward model predicts, with
// Gaussian centroid noise, shuffled within each camera, plus distractors; each detection keeps
// the label it truly has (or none, for a distractor).
#pragma once

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "planepose/associate.hpp"

namespace planepose::testing {

struct SyntheticFrame {
  std::vector<DetectionResult> per_camera;
  // truth[c][i]: label of per_camera[c].spots[i]; disk -1 for a distractor.
  std::vector<std::vector<SpotLabel>> truth;
  int true_spots = 0;
  int distractors = 0;
};

inline SpotLabel distractor_label() {
  return {-1, -1, 0};
}

// The predicted spots of `world_from_body` with noise of sigma `noise_px` per axis, less those
// for which `keep` returns false.
template <class Keep>
SyntheticFrame synthetic_frame(const Rig& rig, const Rigid3& world_from_body, double noise_px,
                               std::mt19937_64& rng, Keep keep) {
  SyntheticFrame f;
  f.per_camera.resize(rig.cameras.size());
  f.truth.resize(rig.cameras.size());
  std::normal_distribution<double> g(0.0, noise_px);
  for (const PredictedPixel& p : predict_pixels(rig, world_from_body)) {
    if (!keep(p)) continue;
    Spot s;
    s.pixel = p.pixel + Vec2(g(rng), g(rng));
    f.per_camera[static_cast<size_t>(p.camera)].spots.push_back(s);
    f.truth[static_cast<size_t>(p.camera)].push_back(p.spot.label);
    ++f.true_spots;
  }
  return f;
}

inline SyntheticFrame synthetic_frame(const Rig& rig, const Rigid3& world_from_body,
                                      double noise_px, std::mt19937_64& rng) {
  return synthetic_frame(rig, world_from_body, noise_px, rng,
                         [](const PredictedPixel&) { return true; });
}

inline void add_distractor(SyntheticFrame* f, int camera, const Vec2& pixel) {
  Spot s;
  s.pixel = pixel;
  f->per_camera[static_cast<size_t>(camera)].spots.push_back(s);
  f->truth[static_cast<size_t>(camera)].push_back(distractor_label());
  ++f->distractors;
}

// Uniform over the camera's image.
inline void add_random_distractors(const Rig& rig, SyntheticFrame* f, int per_camera,
                                   std::mt19937_64& rng) {
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    std::uniform_real_distribution<double> u(0.0, rig.cameras[c].model.width - 1.0);
    std::uniform_real_distribution<double> v(0.0, rig.cameras[c].model.height - 1.0);
    for (int k = 0; k < per_camera; ++k) add_distractor(f, static_cast<int>(c), {u(rng), v(rng)});
  }
}

// Detections in a random order within each camera: indices carry no label information.
inline void shuffle(SyntheticFrame* f, std::mt19937_64& rng) {
  for (size_t c = 0; c < f->per_camera.size(); ++c) {
    auto& spots = f->per_camera[c].spots;
    auto& truth = f->truth[c];
    for (size_t i = spots.size(); i > 1; --i) {
      const size_t j = std::uniform_int_distribution<size_t>(0, i - 1)(rng);
      std::swap(spots[i - 1], spots[j]);
      std::swap(truth[i - 1], truth[j]);
    }
  }
}

struct LabelCheck {
  int right = 0;
  int wrong = 0;       // a true spot given another label
  int distractor = 0;  // a distractor given a label
  std::string first_problem;
};

inline LabelCheck check_labels(const SyntheticFrame& f, const AssociationResult& r) {
  LabelCheck c;
  for (const AssignedSpot& a : r.assigned) {
    const SpotLabel& t = f.truth[static_cast<size_t>(a.camera)][static_cast<size_t>(a.index)];
    if (t.disk < 0) {
      ++c.distractor;
    } else if (t == a.label) {
      ++c.right;
      continue;
    } else {
      ++c.wrong;
    }
    if (c.first_problem.empty())
      c.first_problem = "camera " + std::to_string(a.camera) + " spot " + std::to_string(a.index) +
                        " labelled (" + std::to_string(a.label.disk) + "," +
                        std::to_string(a.label.beam) + "," + std::to_string(a.label.end) +
                        "), truth (" + std::to_string(t.disk) + "," + std::to_string(t.beam) + "," +
                        std::to_string(t.end) + ")";
  }
  return c;
}

// Random attitude within the paper's section 5.1 envelope (alpha 10, beta 20, gamma 10 deg)
// with the body origin up to `shift_mm` from its zero position, as ground_from_body.
inline Rigid3 random_envelope_pose(std::mt19937_64& rng, double shift_mm) {
  std::uniform_real_distribution<double> a(-10, 10), b(-20, 20), g(-10, 10), t(-1, 1);
  return {rotation_from_euler({deg_to_rad(a(rng)), deg_to_rad(b(rng)), deg_to_rad(g(rng)), false}),
          shift_mm * Vec3(t(rng), t(rng), t(rng))};
}

inline double rotation_error_deg(const Rigid3& a, const Rigid3& b) {
  return rad_to_deg(log_so3(a.rotation * b.rotation.transpose()).norm());
}

}  // namespace planepose::testing
