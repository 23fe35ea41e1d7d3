// Calibration marks: dark discs on a lit wall found in an image, and matched to their surveyed
// positions through the prior camera model and a RANSAC homography.
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "planepose/calib.hpp"

namespace planepose {

std::string MarkDetectorOptions::check() const {
  if (!(min_radius_px > 0 && max_radius_px > min_radius_px))
    return "marks.min_radius_px: expected 0 < min_radius_px < max_radius_px";
  if (auto e = check_positive("marks", "min_contrast_dn", min_contrast_dn); !e.empty()) return e;
  if (auto e = check_at_least("marks", "max_elongation", max_elongation, 1.0, "a number >= 1");
      !e.empty())
    return e;
  if (!(min_fill > 0 && min_fill < 1)) return "marks.min_fill: expected a number in (0, 1)";
  return {};
}

std::string MarkMatchOptions::check() const {
  if (auto e = check_positive("match", "gate_px", gate_px); !e.empty()) return e;
  if (auto e = check_positive("match", "inlier_px", inlier_px); !e.empty()) return e;
  if (!(search_px >= 0)) return "match.search_px: expected a number >= 0";
  if (iterations < 1) return "match.iterations: expected an integer >= 1";
  return {};
}

std::vector<DetectedMark> detect_marks(const ImageView& image, const MarkDetectorOptions& o) {
  if (const std::string e = o.check(); !e.empty()) throw std::invalid_argument(e);
  std::vector<DetectedMark> out;
  if (image.data == nullptr || image.width < 8 || image.height < 8) return out;
  // Levels on the 8-bit scale whatever the format (render.hpp's convention).
  cv::Mat img(image.height, image.width, CV_32F);
  for (int y = 0; y < image.height; ++y) {
    float* row = img.ptr<float>(y);
    if (image.format == PixelFormat::kMono8) {
      const uint8_t* src = image.row(y);
      for (int x = 0; x < image.width; ++x) row[x] = src[x];
    } else {
      const auto* src = reinterpret_cast<const uint16_t*>(image.row(y));
      for (int x = 0; x < image.width; ++x) row[x] = static_cast<float>(src[x] / 256.0);
    }
  }
  // Wall level: a median over about four mark diameters, on a reduced image (the median of an
  // 8-bit image takes any window size; the level varies slowly).
  const int step = std::max(1, static_cast<int>(o.max_radius_px / 2));
  cv::Mat small, small8, level_small, level;
  cv::resize(img, small, cv::Size(), 1.0 / step, 1.0 / step, cv::INTER_AREA);
  small.convertTo(small8, CV_8U);
  int k = static_cast<int>(std::ceil(8.0 * o.max_radius_px / step)) | 1;
  k = std::max(3, std::min(k, (std::min(small8.rows, small8.cols) - 1) | 1));
  cv::medianBlur(small8, level_small, k);
  level_small.convertTo(level_small, CV_32F);
  cv::resize(level_small, level, img.size(), 0, 0, cv::INTER_LINEAR);
  const cv::Mat dark = level - img;
  // Frame noise: robust sigma of the darkness (the marks are a small share of the pixels).
  std::vector<float> sample;
  for (int y = 0; y < dark.rows; y += 4) {
    const float* r = dark.ptr<float>(y);
    for (int x = 0; x < dark.cols; x += 4) sample.push_back(std::abs(r[x]));
  }
  std::nth_element(sample.begin(), sample.begin() + sample.size() / 2, sample.end());
  const double noise = 1.4826 * sample[sample.size() / 2];
  const double thr = std::max(0.5 * o.min_contrast_dn, 4.0 * noise);
  cv::Mat mask = dark > thr;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  const double min_area = kPi * o.min_radius_px * o.min_radius_px;
  const double max_area = kPi * o.max_radius_px * o.max_radius_px;
  for (int c = 1; c < n; ++c) {
    const int area = stats.at<int>(c, cv::CC_STAT_AREA);
    if (area < min_area || area > max_area) continue;
    const int x0 = stats.at<int>(c, cv::CC_STAT_LEFT), y0 = stats.at<int>(c, cv::CC_STAT_TOP);
    const int w = stats.at<int>(c, cv::CC_STAT_WIDTH), h = stats.at<int>(c, cv::CC_STAT_HEIGHT);
    const int margin = 3;  // covers the anti-aliased edge and the blur of the optics
    if (x0 < margin || y0 < margin || x0 + w + margin > img.cols || y0 + h + margin > img.rows)
      continue;  // cut by the image edge: its centre would be biased
    // Shape of the thresholded blob.
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, peak = 0;
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x)
        if (labels.at<int>(y, x) == c) {
          sx += x;
          sy += y;
          sxx += double(x) * x;
          syy += double(y) * y;
          sxy += double(x) * y;
          peak = std::max(peak, double(dark.at<float>(y, x)));
        }
    const double mx = sx / area, my = sy / area;
    const double cxx = sxx / area - mx * mx + 1.0 / 12, cyy = syy / area - my * my + 1.0 / 12;
    const double cxy = sxy / area - mx * my;
    const double tr = cxx + cyy, det = cxx * cyy - cxy * cxy;
    const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
    const double l1 = tr / 2 + disc, l2 = tr / 2 - disc;
    if (l2 <= 0 || std::sqrt(l1 / l2) > o.max_elongation) continue;
    if (area / (4.0 * kPi * std::sqrt(l1 * l2)) < o.min_fill) continue;
    if (peak < o.min_contrast_dn) continue;
    // Darkness-weighted centroid over the window, signed weights.
    double sw = 0, swx = 0, swy = 0;
    for (int y = y0 - margin; y < y0 + h + margin; ++y)
      for (int x = x0 - margin; x < x0 + w + margin; ++x) {
        const double d = dark.at<float>(y, x);
        sw += d;
        swx += d * x;
        swy += d * y;
      }
    if (sw <= 0) continue;
    // Something bright in the window (a laser spot, a glint) would pull the centre: not a clean
    // mark.
    bool bright = false;
    for (int y = y0 - margin; y < y0 + h + margin && !bright; ++y)
      for (int x = x0 - margin; x < x0 + w + margin; ++x)
        if (dark.at<float>(y, x) < -std::max(6.0 * noise, 0.5 * o.min_contrast_dn)) bright = true;
    if (bright) continue;
    DetectedMark m;
    m.pixel = Vec2(swx / sw, swy / sw);
    m.radius_px = std::sqrt(area / kPi);
    m.contrast_dn = peak;
    m.area_px = area;
    out.push_back(m);
  }
  return out;
}

namespace {

// The undistorted pixel of a point in camera frame (the pinhole part of the prior).
Vec2 pinhole(const Intrinsics& k, const Vec3& pc) {
  return Vec2(k.fx * pc.x() / pc.z() + k.cx, k.fy * pc.y() / pc.z() + k.cy);
}

}  // namespace

std::vector<MarkMatch> match_marks(const std::vector<DetectedMark>& detections,
                                   const std::vector<SurveyedPoint>& marks,
                                   const CameraModel& prior, const MarkMatchOptions& o) {
  if (const std::string e = o.check(); !e.empty()) throw std::invalid_argument(e);
  const Intrinsics& k = prior.intrinsics;
  // Detections undistorted with the prior, so that a homography maps the wall onto them.
  std::vector<Vec2> det;
  std::vector<int> det_index;
  for (size_t i = 0; i < detections.size(); ++i) {
    const Vec2 xd((detections[i].pixel.x() - k.cx) / k.fx, (detections[i].pixel.y() - k.cy) / k.fy);
    const auto xn = undistort(prior.distortion, xd);
    if (!xn) continue;
    det.emplace_back(k.fx * xn->x() + k.cx, k.fy * xn->y() + k.cy);
    det_index.push_back(static_cast<int>(i));
  }
  struct Pair {
    int d, m;
  };
  std::vector<Vec2> pred(marks.size(), Vec2::Zero());
  std::vector<char> in_front(marks.size(), 0);
  for (size_t j = 0; j < marks.size(); ++j) {
    const Vec3 pc = prior.camera_from_wall * marks[j].position_mm;
    if (pc.z() <= 0) continue;
    pred[j] = pinhole(k, pc);
    in_front[j] = 1;
  }
  // A prior that is a few degrees off shifts every prediction by about the same amount: the
  // mode of the detection - prediction offsets (votes in bins of a gate) takes that out first.
  Vec2 shift = Vec2::Zero();
  if (o.search_px > 0) {
    const double bin = 0.5 * o.gate_px;
    std::map<std::pair<long, long>, std::vector<Vec2>> votes;
    for (size_t j = 0; j < marks.size(); ++j)
      for (size_t i = 0; in_front[j] && i < det.size(); ++i) {
        const Vec2 d = det[i] - pred[j];
        if (d.norm() > o.search_px) continue;
        votes[{std::lround(d.x() / bin), std::lround(d.y() / bin)}].push_back(d);
      }
    std::vector<std::pair<size_t, Vec2>> modes;
    size_t best = 0;
    for (const auto& [key, v] : votes) {
      size_t n = 0;  // the bin and its neighbours: a mode on a bin edge still wins
      Vec2 sum = Vec2::Zero();
      for (long dx = -1; dx <= 1; ++dx)
        for (long dy = -1; dy <= 1; ++dy)
          if (const auto it = votes.find({key.first + dx, key.second + dy}); it != votes.end()) {
            n += it->second.size();
            for (const Vec2& d : it->second) sum += d;
          }
      modes.emplace_back(n, sum / static_cast<double>(n));
      best = std::max(best, n);
    }
    // A regular grid of marks votes nearly as much for shifts of one mark spacing: of the modes
    // close to the strongest, the one nearest the prior is the right one.
    double nearest = 1e300;
    for (const auto& [n, d] : modes)
      if (n >= 0.8 * static_cast<double>(best) && d.norm() < nearest) nearest = d.norm(), shift = d;
    // Re-centre on the offsets near the mode: a regular mark grid puts weaker modes one mark
    // spacing away, which the neighbour bins may have caught.
    for (int round = 0; round < 2 && best > 0; ++round) {
      Vec2 sum = Vec2::Zero();
      int n = 0;
      for (const auto& [key, v] : votes)
        for (const Vec2& d : v)
          if ((d - shift).norm() < bin) sum += d, ++n;
      if (n > 0) shift = sum / n;
    }
  }
  std::vector<Pair> cand;
  for (size_t j = 0; j < marks.size(); ++j)
    for (size_t i = 0; in_front[j] && i < det.size(); ++i)
      if ((det[i] - pred[j] - shift).norm() < o.gate_px)
        cand.push_back({static_cast<int>(i), static_cast<int>(j)});
  std::vector<MarkMatch> out;
  if (cand.size() < 4) return out;

  auto apply = [](const cv::Matx33d& H, const Vec3& p) {
    const cv::Vec3d q = H * cv::Vec3d(p.x(), p.y(), 1.0);
    return Vec2(q[0] / q[2], q[1] / q[2]);
  };
  // Mutual nearest neighbours under H within the inlier distance.
  auto assign = [&](const cv::Matx33d& H, double within) {
    std::vector<int> best_det(marks.size(), -1);
    std::vector<double> best_d(marks.size(), within);
    std::vector<int> det_mark(det.size(), -1);
    std::vector<double> det_d(det.size(), within);
    for (size_t j = 0; j < marks.size(); ++j) {
      const Vec2 p = apply(H, marks[j].position_mm);
      if (!std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
      for (size_t i = 0; i < det.size(); ++i) {
        const double d = (det[i] - p).norm();
        if (d < best_d[j]) best_d[j] = d, best_det[j] = static_cast<int>(i);
        if (d < det_d[i]) det_d[i] = d, det_mark[i] = static_cast<int>(j);
      }
    }
    std::vector<MarkMatch> m;
    for (size_t j = 0; j < marks.size(); ++j)
      if (best_det[j] >= 0 && det_mark[static_cast<size_t>(best_det[j])] == static_cast<int>(j))
        m.push_back({best_det[j], static_cast<int>(j)});
    return m;
  };

  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<size_t> pick(0, cand.size() - 1);
  int best_score = 0;
  cv::Matx33d best_h;
  for (int it = 0; it < o.iterations; ++it) {
    Pair s[4];
    bool ok = true;
    for (int a = 0; a < 4 && ok; ++a) {
      s[a] = cand[pick(rng)];
      for (int b = 0; b < a; ++b)
        if (s[b].d == s[a].d || s[b].m == s[a].m) ok = false;
    }
    if (!ok) continue;
    std::vector<cv::Point2f> src, dst;
    for (const Pair& p : s) {
      const Vec3& w = marks[static_cast<size_t>(p.m)].position_mm;
      src.emplace_back(static_cast<float>(w.x()), static_cast<float>(w.y()));
      dst.emplace_back(static_cast<float>(det[static_cast<size_t>(p.d)].x()),
                       static_cast<float>(det[static_cast<size_t>(p.d)].y()));
    }
    // A near-degenerate sample (three points on a line) gives no usable homography.
    const cv::Mat Hm = cv::getPerspectiveTransform(src, dst);
    if (Hm.empty() || !cv::checkRange(Hm)) continue;
    const cv::Matx33d H(Hm);
    int score = 0;
    std::vector<char> used(det.size(), 0);
    for (const Pair& p : cand) {
      if (used[static_cast<size_t>(p.d)]) continue;
      if ((apply(H, marks[static_cast<size_t>(p.m)].position_mm) - det[static_cast<size_t>(p.d)])
              .norm() < o.inlier_px) {
        used[static_cast<size_t>(p.d)] = 1;
        ++score;
      }
    }
    if (score > best_score) best_score = score, best_h = H;
  }
  // Any four pairs fit a homography exactly: a match needs confirmation by more.
  if (best_score < 6) return out;
  // Refit the homography on all its matches (least squares), then match once more. Mutual
  // nearest neighbours within half the gate: the homography ignores the lens distortion that
  // the prior got wrong, which grows towards the image corners.
  const double within = 0.5 * o.gate_px;
  std::vector<MarkMatch> m = assign(best_h, o.inlier_px);
  for (int round = 0; round < 3 && m.size() >= 4; ++round) {
    std::vector<cv::Point2d> src, dst;
    for (const MarkMatch& mm : m) {
      const Vec3& w = marks[static_cast<size_t>(mm.mark)].position_mm;
      src.emplace_back(w.x(), w.y());
      dst.emplace_back(det[static_cast<size_t>(mm.detection)].x(),
                       det[static_cast<size_t>(mm.detection)].y());
    }
    const cv::Mat Hm = cv::findHomography(src, dst, 0);
    if (Hm.empty()) break;
    m = assign(cv::Matx33d(Hm), within);
  }
  for (MarkMatch& mm : m) mm.detection = det_index[static_cast<size_t>(mm.detection)];
  return m;
}

}  // namespace planepose
