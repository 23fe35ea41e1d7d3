// The spot detector. One frame goes through:
//   1. background mesh: per tile, the median and a lower-half spread of a 4 x 4 sample of its
//      pixels (bright objects cover few samples and only push up the upper half); the noise
//      model sigma^2 = read^2 + gain * level turns the frame-wide median spread into each
//      tile's sigma; threshold nodes = background + k sigma, interpolated bilinearly.
//   2. candidate pixels: a SIMD test of 16 pixels at a time against the lowest threshold near
//      their tile, then the exact bilinear threshold for the few that pass.
//   3. connected regions (8-connected) from the runs of candidate pixels in one pass with a
//      union-find over runs; per region: area, bounding box, peak, saturated pixels.
//   4. per region (or per spot-shaped peak inside a region too large to be a spot): local
//      background plane from a ring around the centroid window, iterated Gaussian-windowed
//      centroid (Newton steps on the windowed first moment, as SExtractor's XWIN), adaptive
//      second moments deconvolved from the window, gates, and the centroid covariance from
//      the linearised estimator and the noise model. Saturated spots: Gauss-Newton fit of a
//      Gaussian to the unsaturated pixels.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <Eigen/Dense>

#include "planepose/image.hpp"

namespace planepose {

namespace {

// 2 x 2 samples per background tile, 8 px apart in the default 16 px tile: a spot's core covers
// at most one of them, and the median of four (the mean of the middle two) ignores one outlier.
constexpr int kSamplesPerTileAxis = 2;
constexpr int kSamples = kSamplesPerTileAxis * kSamplesPerTileAxis;
static_assert(kSamples == 4, "median4 below");

// Median of 4: the mean of the middle two, by five compare-exchanges.
inline float median4(int a, int b, int c, int d) {
  const int lo1 = std::min(a, b), hi1 = std::max(a, b), lo2 = std::min(c, d), hi2 = std::max(c, d);
  // The middle two are the larger of the lows and the smaller of the highs.
  return 0.5f * static_cast<float>(std::max(lo1, lo2) + std::min(hi1, hi2));
}

struct Run {
  int y, x0, x1;  // inclusive
};

struct Region {
  int area = 0;
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int peak = -1;  // raw level
  int peak_x = 0, peak_y = 0;
  int saturated = 0;
  double peak_excess = 0.0;                          // peak above its threshold's background
  double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;  // pixel coordinate sums, for the shape
  // Elongation of the above-threshold pixels (sqrt of the moment eigenvalue ratio, each with
  // the pixel's own 1/12): a streak or edge much longer than a spot can be centred.
  double elongation() const {
    const double n = area, mx = sx / n, my = sy / n;
    const double a = sxx / n - mx * mx + 1.0 / 12, b = syy / n - my * my + 1.0 / 12,
                 c = sxy / n - mx * my;
    const double tr = a + b, disc = std::sqrt(std::max(0.25 * (a - b) * (a - b) + c * c, 0.0));
    return std::sqrt((0.5 * tr + disc) / std::max(0.5 * tr - disc, 1e-9));
  }
};

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

// Least-squares plane level(dx, dy) = c0 + c1 dx + c2 dy with one round of clipping of
// outliers above 3 sigma (neighbouring objects) and below 4 sigma.
struct PlaneFit {
  double c0 = 0, c1 = 0, c2 = 0, sigma = 0;
  int used = 0;
};

}  // namespace

struct SpotDetector::Impl {
  DetectorOptions o;
  int R = 6;                // centroid window half-size
  double s2 = 2.33;         // window variance (expected footprint incl. pixel box), px^2
  double expected_var = 0;  // same, for the gates

  // Background mesh (for the image size last seen).
  int width = -1, height = -1, tile = 16, nx = 0, ny = 0;
  std::vector<float> bg_node, thr_node, sig_node;
  std::vector<uint16_t> quick;  // per tile: lowest threshold near it, floored
  std::vector<float> scratch_f;
  std::vector<float> node_row;  // thresholds of the current row at the node columns
  std::vector<int> diff_hist;
  // Labelling.
  std::vector<Run> runs;
  std::vector<int> row_begin;  // index of the first run of each row of the current rectangle
  std::vector<int> parent, region_of;
  std::vector<Region> regions;
  std::vector<int> region_first;  // runs grouped per region (counting sort)
  std::vector<int> region_runs;
  // Centroid window buffers.
  std::vector<double> d, var, wx, wy;
  std::vector<int> raw;
  std::vector<double> ring_x, ring_y, ring_v;

  explicit Impl(const DetectorOptions& opt) : o(opt) {
    R = o.effective_window_radius();
    expected_var = o.spot_sigma_px * o.spot_sigma_px + 1.0 / 12.0;
    s2 = expected_var;
    tile = o.tile_px;
    const int n = (2 * R + 1) * (2 * R + 1);
    d.resize(n);
    var.resize(n);
    raw.resize(n);
    wx.resize(2 * R + 1);
    wy.resize(2 * R + 1);
    // Sized once for a frame at the limits (max_spots), so that no frame allocates later.
    max_rejected = 4 * o.max_spots;
    const size_t max_runs = static_cast<size_t>(o.max_spots) * 64 + 8192;
    runs.reserve(max_runs);
    parent.reserve(max_runs);
    region_of.reserve(max_runs);
    region_runs.reserve(max_runs);
    regions.reserve(max_runs);
    region_first.reserve(max_runs + 1);
    const int ring = 8 * (R + 2) + 8 * (R + 1);
    ring_x.resize(ring);
    ring_y.resize(ring);
    ring_v.resize(ring);
  }

  // --- background mesh ---

  void build_mesh(const ImageView& im) {
    if (im.width != width || im.height != height) {
      width = im.width;
      height = im.height;
      nx = (width + tile - 1) / tile;
      ny = (height + tile - 1) / tile;
      bg_node.assign(static_cast<size_t>(nx) * ny, 0.f);
      thr_node.assign(bg_node.size(), 0.f);
      sig_node.assign(bg_node.size(), 0.f);
      quick.assign(bg_node.size(), 0);
      scratch_f.assign(bg_node.size(), 0.f);
      node_row.assign(static_cast<size_t>(nx), 0.f);
    }
    int s[kSamples];
    int off[kSamplesPerTileAxis];
    for (int i = 0; i < kSamplesPerTileAxis; ++i)
      off[i] = (2 * i + 1) * tile / (2 * kSamplesPerTileAxis);
    const bool mono8 = im.format == PixelFormat::kMono8;
    for (int ty = 0; ty < ny; ++ty) {
      const int y0 = ty * tile, h = std::min(tile, height - y0);
      const uint8_t* rows[kSamplesPerTileAxis];
      for (int j = 0; j < kSamplesPerTileAxis; ++j) rows[j] = im.row(y0 + std::min(off[j], h - 1));
      for (int tx = 0; tx < nx; ++tx) {
        const int x0 = tx * tile, w = std::min(tile, width - x0);
        int k = 0;
        for (int j = 0; j < kSamplesPerTileAxis; ++j)
          for (int i = 0; i < kSamplesPerTileAxis; ++i) {
            const int x = x0 + std::min(off[i], w - 1);
            s[k++] = mono8 ? rows[j][x] : reinterpret_cast<const uint16_t*>(rows[j])[x];
          }
        bg_node[static_cast<size_t>(ty) * nx + tx] = median4(s[0], s[1], s[2], s[3]);
      }
    }
    // Frame noise from differences of pixels two apart on a sample of rows (the background's
    // slope and flames shift few of them): a central range of their histogram, interpolated
    // within its integer bins. sigma^2 = read^2 + gain * level then gives each tile's sigma.
    const int shift = mono8 ? 0 : 4;
    const int half = (mono8 ? 255 : 65535 >> shift) + 1;
    diff_hist.assign(static_cast<size_t>(2 * half + 1), 0);
    long count = 0;
    // Enough rows for about 20 000 differences (all rows of a small image).
    const int per_row = std::max((width - 1) / 3, 1);
    const int row_step = std::max(1, height / ((20000 + per_row - 1) / per_row));
    for (int y = row_step / 2; y < height; y += row_step) {
      const uint8_t* row = im.row(y);
      if (mono8) {
        for (int x = 0; x + 2 < width; x += 3) ++diff_hist[half + row[x + 2] - row[x]];
      } else {
        const uint16_t* r16 = reinterpret_cast<const uint16_t*>(row);
        for (int x = 0; x + 2 < width; x += 3)
          ++diff_hist[half + (r16[x + 2] >> shift) - (r16[x] >> shift)];
      }
      count += (width - 1) / 3;
    }
    auto quantile = [&](double q) {
      const double target = q * static_cast<double>(count);
      long cum = 0;
      for (size_t b = 0; b < diff_hist.size(); ++b) {
        if (cum + diff_hist[b] >= target && diff_hist[b] > 0)
          return static_cast<double>(b) - half - 0.5 + (target - cum) / diff_hist[b];
        cum += diff_hist[b];
      }
      return 0.0;
    };
    // The 30 % and 70 % points (z = -/+0.5244): closer in than the quartiles, so that a dense
    // spot pattern moves them less.
    const double range = (quantile(0.70) - quantile(0.30)) * (1 << shift);
    const double diff_sigma = range / (1.0488 * std::sqrt(2.0));
    const double gain = o.gain_dn_per_e * level_scale(im.format);
    std::copy(bg_node.begin(), bg_node.end(), scratch_f.begin());
    auto mid = scratch_f.begin() + static_cast<std::ptrdiff_t>(scratch_f.size() / 2);
    std::nth_element(scratch_f.begin(), mid, scratch_f.end());
    const double med_bg = *mid;
    // Quantisation keeps the variance at or above 1/12 DN^2.
    const double read_var = std::max(diff_sigma * diff_sigma - gain * med_bg, 1.0 / 12.0);
    frame_background = med_bg;
    frame_noise = std::sqrt(read_var + gain * std::max(med_bg, 0.0));
    const double k = o.threshold_sigma;
    for (size_t t = 0; t < bg_node.size(); ++t) {
      const double sig = std::sqrt(read_var + gain * std::max<double>(bg_node[t], 0.0));
      sig_node[t] = static_cast<float>(sig);
      thr_node[t] = static_cast<float>(bg_node[t] + k * sig);
    }
    // Per tile, the lowest threshold that the bilinear interpolation reaches inside it: the
    // minimum over its 3 x 3 nodes (separably); per 4 tiles of a row, their minimum.
    for (int ty = 0; ty < ny; ++ty) {
      const float* r = thr_node.data() + static_cast<size_t>(ty) * nx;
      float* m = scratch_f.data() + static_cast<size_t>(ty) * nx;
      for (int tx = 0; tx < nx; ++tx)
        m[tx] = std::min({r[std::max(tx - 1, 0)], r[tx], r[std::min(tx + 1, nx - 1)]});
    }
    for (int ty = 0; ty < ny; ++ty) {
      const float* a = scratch_f.data() + static_cast<size_t>(std::max(ty - 1, 0)) * nx;
      const float* b = scratch_f.data() + static_cast<size_t>(ty) * nx;
      const float* c = scratch_f.data() + static_cast<size_t>(std::min(ty + 1, ny - 1)) * nx;
      uint16_t* q = quick.data() + static_cast<size_t>(ty) * nx;
      for (int tx = 0; tx < nx; ++tx)
        q[tx] = static_cast<uint16_t>(
            std::clamp(std::floor(std::min({a[tx], b[tx], c[tx]})), 0.f, 65535.f));
    }
  }

  // Bilinear interpolation of a node field at pixel (x, y); nodes at the tile centres.
  float interp(const std::vector<float>& f, int x, int y) const {
    const float gx = (x + 0.5f) / tile - 0.5f, gy = (y + 0.5f) / tile - 0.5f;
    const float cx = std::clamp(gx, 0.f, static_cast<float>(nx - 1));
    const float cy = std::clamp(gy, 0.f, static_cast<float>(ny - 1));
    const int i0 = std::min(static_cast<int>(cx), nx - 2 < 0 ? 0 : nx - 2);
    const int j0 = std::min(static_cast<int>(cy), ny - 2 < 0 ? 0 : ny - 2);
    const int i1 = std::min(i0 + 1, nx - 1), j1 = std::min(j0 + 1, ny - 1);
    const float fx = cx - i0, fy = cy - j0;
    const float a = f[static_cast<size_t>(j0) * nx + i0], b = f[static_cast<size_t>(j0) * nx + i1];
    const float c = f[static_cast<size_t>(j1) * nx + i0], e = f[static_cast<size_t>(j1) * nx + i1];
    return (a + (b - a) * fx) + ((c + (e - c) * fx) - (a + (b - a) * fx)) * fy;
  }

  // --- candidate runs ---

  void push_pixel(int x, int y) {
    if (!runs.empty() && runs.back().y == y && runs.back().x1 == x - 1) {
      runs.back().x1 = x;
      return;
    }
    runs.push_back({y, x, x});
  }

  // Thresholds of row y at the node columns (bilinear in y), once per row with candidates.
  int node_row_y = -1;
  void prepare_row(int y) {
    if (node_row_y == y) return;
    node_row_y = y;
    const float cy = std::clamp((y + 0.5f) / tile - 0.5f, 0.f, static_cast<float>(ny - 1));
    const int j0 = std::min(static_cast<int>(cy), std::max(ny - 2, 0)),
              j1 = std::min(j0 + 1, ny - 1);
    const float fy = cy - j0;
    const float* a = thr_node.data() + static_cast<size_t>(j0) * nx;
    const float* b = thr_node.data() + static_cast<size_t>(j1) * nx;
    for (int i = 0; i < nx; ++i) node_row[i] = a[i] + (b[i] - a[i]) * fy;
  }
  // The exact threshold at x of the prepared row (the same interpolation as interp()).
  float row_threshold(int x) const {
    const float cx = std::clamp((x + 0.5f) / tile - 0.5f, 0.f, static_cast<float>(nx - 1));
    const int i0 = std::min(static_cast<int>(cx), std::max(nx - 2, 0)),
              i1 = std::min(i0 + 1, nx - 1);
    return node_row[i0] + (node_row[i1] - node_row[i0]) * (cx - i0);
  }
  void exact_test(int level, int x, int y) {
    prepare_row(y);
    if (level > row_threshold(x)) push_pixel(x, y);
  }

  // Full frame: candidate pixels of row y, in increasing x.
  void scan_row_mesh(const ImageView& im, int y) {
    const int ty = y / tile;
    const uint8_t* row = im.row(y);
    const uint16_t* qrow = quick.data() + static_cast<size_t>(ty) * nx;
    if (im.format == PixelFormat::kMono8) {
#if defined(__SSE2__)
      const __m128i zero = _mm_setzero_si128();
      // 16-pixel tiles: one load per tile row; those with a pixel above the tile's lowest
      // threshold get the exact (bilinear) threshold of all 16 pixels in four float vectors.
      if (tile == 16) {
        const int full = width / 16;
        for (int tx = 0; tx < full; ++tx) {
          // Eight tiles at once first: their brightest pixels against their lowest threshold.
          if ((tx & 7) == 0 && tx + 8 <= full) {
            const unsigned q8 = *std::min_element(qrow + tx, qrow + tx + 8);
            if (q8 < 255) {
              const __m128i* p = reinterpret_cast<const __m128i*>(row + 16 * tx);
              const __m128i m01 = _mm_max_epu8(_mm_loadu_si128(p), _mm_loadu_si128(p + 1));
              const __m128i m23 = _mm_max_epu8(_mm_loadu_si128(p + 2), _mm_loadu_si128(p + 3));
              const __m128i m45 = _mm_max_epu8(_mm_loadu_si128(p + 4), _mm_loadu_si128(p + 5));
              const __m128i m67 = _mm_max_epu8(_mm_loadu_si128(p + 6), _mm_loadu_si128(p + 7));
              const __m128i vmax = _mm_max_epu8(_mm_max_epu8(m01, m23), _mm_max_epu8(m45, m67));
              const __m128i t8 = _mm_set1_epi8(static_cast<char>(q8));
              if (_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_subs_epu8(vmax, t8), zero)) == 0xFFFF) {
                tx += 7;
                continue;
              }
            } else {
              tx += 7;
              continue;
            }
          }
          const unsigned q = qrow[tx];
          if (q >= 255) continue;
          const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + 16 * tx));
          const __m128i t = _mm_set1_epi8(static_cast<char>(q));
          if (_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_subs_epu8(v, t), zero)) == 0xFFFF) continue;
          prepare_row(y);
          const float* n = node_row.data();
          float aL, bL, aR, bR;
          if (tx == 0) {
            aL = n[0];
            bL = 0;
          } else {
            bL = (n[tx] - n[tx - 1]) / 16.f;
            aL = n[tx - 1] + (n[tx] - n[tx - 1]) * (0.5f / 16.f + 0.5f);
          }
          if (tx == nx - 1) {
            aR = n[tx];
            bR = 0;
          } else {
            bR = (n[tx + 1] - n[tx]) / 16.f;
            aR = n[tx] + (n[tx + 1] - n[tx]) * (0.5f / 16.f - 0.5f);
          }
          const __m128 k0 = _mm_setr_ps(0, 1, 2, 3), k4 = _mm_set1_ps(4.f);
          const __m128 t0 = _mm_add_ps(_mm_set1_ps(aL), _mm_mul_ps(_mm_set1_ps(bL), k0));
          const __m128 t1 =
              _mm_add_ps(_mm_set1_ps(aL), _mm_mul_ps(_mm_set1_ps(bL), _mm_add_ps(k0, k4)));
          const __m128 k8 = _mm_add_ps(k0, _mm_set1_ps(8.f));
          const __m128 t2 = _mm_add_ps(_mm_set1_ps(aR), _mm_mul_ps(_mm_set1_ps(bR), k8));
          const __m128 t3 =
              _mm_add_ps(_mm_set1_ps(aR), _mm_mul_ps(_mm_set1_ps(bR), _mm_add_ps(k8, k4)));
          const __m128i lo = _mm_unpacklo_epi8(v, zero), hi = _mm_unpackhi_epi8(v, zero);
          const __m128 p0 = _mm_cvtepi32_ps(_mm_unpacklo_epi16(lo, zero));
          const __m128 p1 = _mm_cvtepi32_ps(_mm_unpackhi_epi16(lo, zero));
          const __m128 p2 = _mm_cvtepi32_ps(_mm_unpacklo_epi16(hi, zero));
          const __m128 p3 = _mm_cvtepi32_ps(_mm_unpackhi_epi16(hi, zero));
          unsigned mask = static_cast<unsigned>(_mm_movemask_ps(_mm_cmpgt_ps(p0, t0))) |
                          static_cast<unsigned>(_mm_movemask_ps(_mm_cmpgt_ps(p1, t1))) << 4 |
                          static_cast<unsigned>(_mm_movemask_ps(_mm_cmpgt_ps(p2, t2))) << 8 |
                          static_cast<unsigned>(_mm_movemask_ps(_mm_cmpgt_ps(p3, t3))) << 12;
          while (mask) {
            const int b = __builtin_ctz(mask);
            mask &= mask - 1;
            push_pixel(16 * tx + b, y);
          }
        }
        for (int x = 16 * full; x < width; ++x)
          if (row[x] > qrow[x / 16]) exact_test(row[x], x, y);
        return;
      }
#endif
      for (int x = 0; x < width; ++x)
        if (row[x] > qrow[x / tile]) exact_test(row[x], x, y);
      return;
    }
    const uint16_t* r16 = reinterpret_cast<const uint16_t*>(row);
    for (int tx = 0; tx < nx; ++tx) {
      const int x0 = tx * tile, x1 = std::min(x0 + tile, width);
      const unsigned q = qrow[tx];
      int x = x0;
#if defined(__SSE2__)
      const __m128i t = _mm_set1_epi16(static_cast<short>(q));
      const __m128i zero = _mm_setzero_si128();
      for (; x + 8 <= x1; x += 8) {
        const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(r16 + x));
        unsigned mask =
            static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi16(_mm_subs_epu16(v, t), zero))) ^
            0xFFFFu;
        while (mask) {
          const int b = __builtin_ctz(mask) / 2;
          mask &= ~(3u << (2 * b));
          exact_test(r16[x + b], x + b, y);
        }
      }
#endif
      for (; x < x1; ++x)
        if (r16[x] > q) exact_test(r16[x], x, y);
    }
  }

  // --- labelling over runs [first, runs.size()) of rows y0..y1 ---

  // Groups the runs into 8-connected regions and measures each region's features.
  void label(const ImageView& im, int first, int y0, int y1, double sat_level,
             const double* plane /* tracking: c0, c1, c2, cx, cy or null */) {
    const int n = static_cast<int>(runs.size()) - first;
    parent.resize(n);
    for (int i = 0; i < n; ++i) parent[i] = i;
    // Rows are in order; two pointers over the previous row's runs.
    int prev_begin = 0, prev_end = 0, cur_begin = 0;
    int cur_y = y0 - 2;
    for (int i = 0; i < n; ++i) {
      const Run& r = runs[first + i];
      if (r.y != cur_y) {
        if (r.y == cur_y + 1) {
          prev_begin = cur_begin;
          prev_end = i;
        } else {
          prev_begin = prev_end = i;
        }
        cur_begin = i;
        cur_y = r.y;
      }
      for (int j = prev_begin; j < prev_end; ++j) {
        const Run& p = runs[first + j];
        if (p.x1 < r.x0 - 1) {
          prev_begin = j + 1;  // never touches a later run of this row either
          continue;
        }
        if (p.x0 > r.x1 + 1) break;
        const int a = find_root(parent, i), b = find_root(parent, j);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
      }
    }
    (void)y1;
    region_of.resize(n);
    const int region_base = static_cast<int>(regions.size());
    for (int i = 0; i < n; ++i) {
      const int root = find_root(parent, i);
      if (root == i) {
        region_of[i] = static_cast<int>(regions.size());
        regions.emplace_back();
        Region& g = regions.back();
        g.x0 = runs[first + i].x0;
        g.y0 = g.y1 = runs[first + i].y;
        g.x1 = runs[first + i].x1;
      } else {
        region_of[i] = region_of[root];
      }
      Region& g = regions[region_of[i]];
      const Run& r = runs[first + i];
      const double len = r.x1 - r.x0 + 1, xm = 0.5 * (r.x0 + r.x1);
      g.area += r.x1 - r.x0 + 1;
      g.sx += len * xm;
      g.sy += len * r.y;
      // sum of x^2 over a run: len * (mean^2 + (len^2 - 1) / 12)
      g.sxx += len * (xm * xm + (len * len - 1) / 12.0);
      g.syy += len * r.y * r.y;
      g.sxy += len * xm * r.y;
      g.x0 = std::min(g.x0, r.x0);
      g.x1 = std::max(g.x1, r.x1);
      g.y0 = std::min(g.y0, r.y);
      g.y1 = std::max(g.y1, r.y);
      for (int x = r.x0; x <= r.x1; ++x) {
        const int v = im.at(x, r.y);
        if (v >= sat_level) ++g.saturated;
        const double bgv = plane
                               ? plane[0] + plane[1] * (x - plane[3]) + plane[2] * (r.y - plane[4])
                               : interp(bg_node, x, r.y);
        const double ex = v - bgv;
        if (g.peak < 0 || ex > g.peak_excess) {
          g.peak = v;
          g.peak_excess = ex;
          g.peak_x = x;
          g.peak_y = r.y;
        }
      }
    }
    // Runs per region, for the regions too large to be a spot (peak search inside them).
    const int nreg = static_cast<int>(regions.size()) - region_base;
    region_first.assign(nreg + 1, 0);
    for (int i = 0; i < n; ++i) ++region_first[region_of[i] - region_base + 1];
    for (int g = 0; g < nreg; ++g) region_first[g + 1] += region_first[g];
    region_runs.resize(n);
    // Fill with a moving cursor per region (region_first is restored below).
    for (int i = 0; i < n; ++i) region_runs[region_first[region_of[i] - region_base]++] = first + i;
    for (int g = nreg; g > 0; --g) region_first[g] = region_first[g - 1];
    region_first[0] = 0;
  }

  // --- measurement of one candidate ---

  PlaneFit fit_ring(const ImageView& im, int cx, int cy) {
    int n = 0;
    for (int r = R + 1; r <= R + 2; ++r)
      for (int k = -r; k <= r; ++k) {
        const int pts[4][2] = {
            {cx + k, cy - r}, {cx + k, cy + r}, {cx - r, cy + k}, {cx + r, cy + k}};
        for (int q = 0; q < 4; ++q) {
          if (q >= 2 && (k == -r || k == r)) continue;  // corners counted by the rows
          const int x = pts[q][0], y = pts[q][1];
          if (x < 0 || y < 0 || x >= im.width || y >= im.height) continue;
          ring_x[n] = x - cx;
          ring_y[n] = y - cy;
          ring_v[n] = im.at(x, y);
          ++n;
        }
      }
    return fit_plane(n);
  }

  // Least-squares plane through the n points in ring_x/y/v, refitted without the points beyond
  // +3 / -4 sigma of the last fit (neighbouring objects) until none is dropped (3 fits at most).
  PlaneFit fit_plane(int n) {
    PlaneFit f;
    double lo = -1e300, hi = 1e300;
    int dropped_before = -1;
    for (int pass = 0; pass < 3; ++pass) {
      double s1 = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0, sv = 0, sxv = 0, syv = 0;
      for (int i = 0; i < n; ++i) {
        const double x = ring_x[i], y = ring_y[i], v = ring_v[i];
        if (pass > 0) {
          const double res = v - (f.c0 + f.c1 * x + f.c2 * y);
          if (res > hi || res < lo) continue;
        }
        s1 += 1;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
        sv += v;
        sxv += x * v;
        syv += y * v;
      }
      const int used = static_cast<int>(s1);
      if (used < 6) break;
      if (used == dropped_before) break;  // the clip removed nothing new: converged
      dropped_before = used;
      Eigen::Matrix3d A;
      A << s1, sx, sy, sx, sxx, sxy, sy, sxy, syy;
      const Eigen::Vector3d c = A.ldlt().solve(Eigen::Vector3d(sv, sxv, syv));
      // Residuals of the kept points, with the clip of this pass.
      double ss = 0;
      int m = 0;
      for (int i = 0; i < n; ++i) {
        const double x = ring_x[i], y = ring_y[i], v = ring_v[i];
        if (pass > 0) {
          const double old = v - (f.c0 + f.c1 * x + f.c2 * y);
          if (old > hi || old < lo) continue;
        }
        const double res = v - (c[0] + c[1] * x + c[2] * y);
        ss += res * res;
        ++m;
      }
      f.c0 = c[0];
      f.c1 = c[1];
      f.c2 = c[2];
      f.used = used;
      f.sigma = std::sqrt(ss / std::max(m - 3, 1));
      hi = 3.0 * f.sigma;
      lo = -4.0 * f.sigma;
    }
    return f;
  }

  // Measures the candidate seeded at pixel (sx, sy). Returns kSpot and fills `spot`, or the
  // reason for rejection (and fills `rej`).
  BlobReason measure(const ImageView& im, int sx, int sy, const Region& g, double floor_sigma,
                     double sat_level, Spot* spot, RejectedBlob* rej) {
    const int W = 2 * R + 1;
    rej->pixel = Vec2(sx, sy);
    rej->area_px = g.area;
    rej->peak_dn = g.peak_excess;
    // Up to two passes: recentre the window once if the centroid moved off its centre pixel.
    for (int pass = 0; pass < 2; ++pass) {
      if (sx - R < 0 || sy - R < 0 || sx + R >= im.width || sy + R >= im.height)
        return BlobReason::kEdge;
      const PlaneFit bgp = fit_ring(im, sx, sy);
      if (bgp.used < 6) return BlobReason::kEdge;
      const double noise = std::max(bgp.sigma, floor_sigma);
      const double gain = o.gain_dn_per_e * level_scale(im.format);
      double flux = 0, peak = -1e300;
      int nsat = 0;
      for (int j = 0; j < W; ++j)
        for (int i = 0; i < W; ++i) {
          const int v = im.at(sx - R + i, sy - R + j);
          const int k = j * W + i;
          raw[k] = v;
          d[k] = v - (bgp.c0 + bgp.c1 * (i - R) + bgp.c2 * (j - R));
          var[k] = noise * noise + gain * std::max(d[k], 0.0);
          flux += d[k];
          peak = std::max(peak, d[k]);
          if (v >= sat_level) ++nsat;
        }
      rej->flux_dn = flux;
      rej->peak_dn = peak;
      // Centroid relative to the window centre pixel.
      double ux = 0, uy = 0;
      Eigen::Matrix2d J = Eigen::Matrix2d::Zero();
      double S = 0;
      int it = 0;
      bool ok = false;
      if (nsat > 0) {
        const BlobReason r = fit_saturated(sat_level, bgp, &ux, &uy, spot);
        if (r != BlobReason::kSpot) return r;
        ok = true;
        it = spot->iterations;
      } else {
        for (it = 1; it <= o.max_iterations; ++it) {
          weights(ux, uy);
          double Sx = 0, Sy = 0, Jxx = 0, Jyy = 0, Jxy = 0;
          S = 0;
          for (int j = 0; j < W; ++j) {
            const double dy = j - R - uy;
            double rs = 0, rsx = 0, rsxx = 0;
            for (int i = 0; i < W; ++i) {
              const double dx = i - R - ux;
              const double v = wx[i] * d[j * W + i];
              rs += v;
              rsx += v * dx;
              rsxx += v * dx * dx;
            }
            S += wy[j] * rs;
            Sx += wy[j] * rsx;
            Sy += wy[j] * rs * dy;
            Jxx += wy[j] * rsxx;
            Jyy += wy[j] * rs * dy * dy;
            Jxy += wy[j] * rsx * dy;
          }
          if (!(S > 0)) return BlobReason::kNoConvergence;
          // F = (Sx, Sy) = 0 at the windowed centroid; dF/du = [Jxx/s2 - S, Jxy/s2; ...].
          J << Jxx / s2 - S, Jxy / s2, Jxy / s2, Jyy / s2 - S;
          Eigen::Vector2d step;
          if (J.determinant() > 0 && J.trace() < 0) {
            step = -J.inverse() * Eigen::Vector2d(Sx, Sy);
          } else {
            step = Eigen::Vector2d(Sx, Sy) / S;  // plain centroid step where Newton is unsafe
          }
          const double lim = 1.0;
          if (step.norm() > lim) step *= lim / step.norm();
          ux += step.x();
          uy += step.y();
          if (std::abs(ux) > 0.5 * R || std::abs(uy) > 0.5 * R) return BlobReason::kNoConvergence;
          if (step.norm() < o.tolerance_px) {
            ok = true;
            break;
          }
        }
        if (!ok) return BlobReason::kNoConvergence;
      }
      if (pass == 0 && (std::abs(ux) > 1.0 || std::abs(uy) > 1.0)) {
        sx += static_cast<int>(std::lround(ux));
        sy += static_cast<int>(std::lround(uy));
        rej->pixel = Vec2(sx, sy);
        continue;
      }
      // Final quantities at the converged centre.
      const Vec2 centre(sx + ux, sy + uy);
      rej->pixel = centre;
      spot->pixel = centre;
      spot->flux_dn = flux;
      spot->peak_dn = peak;
      spot->background_dn = bgp.c0 + bgp.c1 * ux + bgp.c2 * uy;
      spot->noise_dn = noise;
      spot->area_px = g.area;
      spot->saturated_px = nsat;
      spot->saturated = nsat > 0;
      spot->iterations = it;
      double fvar = 0;
      for (int k = 0; k < W * W; ++k) fvar += var[k];
      spot->snr = flux / std::sqrt(fvar);
      // Adaptive second moments at the centre, deconvolved from the Gaussian window.
      weights(ux, uy);
      double S0 = 0, Mxx = 0, Myy = 0, Mxy = 0;
      Eigen::Matrix2d G = Eigen::Matrix2d::Zero();
      double Jxx = 0, Jyy = 0, Jxy = 0;
      for (int j = 0; j < W; ++j)
        for (int i = 0; i < W; ++i) {
          const double dx = i - R - ux, dy = j - R - uy;
          const double w = wx[i] * wy[j];
          const double v = w * d[j * W + i];
          S0 += v;
          Mxx += v * dx * dx;
          Myy += v * dy * dy;
          Mxy += v * dx * dy;
          // Sensitivity of F to this pixel: w (dx, dy); its variance from the noise model.
          G(0, 0) += w * w * dx * dx * var[j * W + i];
          G(1, 1) += w * w * dy * dy * var[j * W + i];
          G(0, 1) += w * w * dx * dy * var[j * W + i];
        }
      if (!(S0 > 0)) return BlobReason::kNoConvergence;
      Jxx = Mxx;
      Jyy = Myy;
      Jxy = Mxy;
      Mxx /= S0;
      Myy /= S0;
      Mxy /= S0;
      G(1, 0) = G(0, 1);
      const double tr = Mxx + Myy, det = Mxx * Myy - Mxy * Mxy;
      const double disc = std::sqrt(std::max(0.25 * tr * tr - det, 0.0));
      const double m_major = 0.5 * tr + disc, m_minor = std::max(0.5 * tr - disc, 1e-6);
      // Weighted variance m of a Gaussian of variance v under a window of variance s2:
      // m = v s2 / (v + s2), so v = m s2 / (s2 - m); capped where m approaches s2.
      auto deconv = [&](double m) {
        const double den = s2 - m;
        return den > 0.02 * s2 ? m * s2 / den : 49.0 * s2;
      };
      const double v_major = deconv(m_major), v_minor = deconv(m_minor);
      if (spot->saturated) {
        // Moments of a clipped core say nothing of its shape: the fitted width does (with the
        // pixel's own 1/12 px^2, as the moments have it).
        spot->sigma_major_px = spot->sigma_minor_px = std::sqrt(fit_sigma * fit_sigma + 1.0 / 12.0);
        spot->major_angle_rad = 0.0;
      } else {
        spot->sigma_major_px = std::sqrt(v_major);
        spot->sigma_minor_px = std::sqrt(v_minor);
        spot->major_angle_rad = 0.5 * std::atan2(2 * Mxy, Mxx - Myy);
      }
      rej->sigma_major_px = spot->sigma_major_px;
      rej->sigma_minor_px = spot->sigma_minor_px;
      if (!spot->saturated) {
        // Covariance of the centroid: J^-1 G J^-T with J = dF/du at the solution.
        Eigen::Matrix2d Jf;
        Jf << Jxx / s2 - S0, Jxy / s2, Jxy / s2, Jyy / s2 - S0;
        const Eigen::Matrix2d Ji = Jf.inverse();
        const Eigen::Matrix2d C = Ji * G * Ji.transpose();
        spot->sigma_u_px = std::sqrt(std::max(C(0, 0), 0.0));
        spot->sigma_v_px = std::sqrt(std::max(C(1, 1), 0.0));
        spot->cov_uv_px2 = C(0, 1);
      }
      // Gates against the expected footprint.
      const double s_exp = std::sqrt(expected_var);
      if (g.area < o.min_area_px) return BlobReason::kTooSmall;
      // The detection threshold again, over the local background plane and the ring's noise
      // (the mesh can sit low on a flame's curved flank).
      if (!spot->saturated && peak < o.threshold_sigma * noise) return BlobReason::kFaint;
      if (spot->sigma_minor_px < o.min_sigma_ratio * s_exp) return BlobReason::kTooSharp;
      if (spot->sigma_minor_px > o.max_sigma_ratio * s_exp) return BlobReason::kTooWide;
      if (spot->sigma_major_px > o.max_elongation * spot->sigma_minor_px)
        return BlobReason::kElongated;
      if (!spot->saturated) {
        const double expect = 1.0 / (2 * M_PI * spot->sigma_major_px * spot->sigma_minor_px);
        const double ratio = peak / std::max(flux, 1e-9);
        if (!(flux > 0) || ratio > expect * o.peak_flux_tolerance ||
            ratio < expect / o.peak_flux_tolerance)
          return BlobReason::kPeakFlux;
      }
      return BlobReason::kSpot;
    }
    return BlobReason::kNoConvergence;
  }

  // The rejected list is bounded (a frame of glare would make it huge); every one is counted.
  void reject(DetectionResult* out, const RejectedBlob& rej) const {
    ++out->rejected_total;
    if (static_cast<int>(out->rejected.size()) < max_rejected) out->rejected.push_back(rej);
  }

  // Gaussian window weights along each axis, by recurrence from the window's first pixel: with
  // w(d) = exp(a d^2), w(d + 1) = w(d) r(d) and r(d + 1) = r(d) exp(2a): two exp() per axis
  // instead of one per pixel (the window stays within 4 sigma, so the products keep precision).
  static void axis_weights(double* w, int n, double d0, double a) {
    double v = std::exp(a * d0 * d0), r = std::exp(a * (2 * d0 + 1));
    const double rr = std::exp(2 * a);
    for (int i = 0; i < n; ++i) {
      w[i] = v;
      v *= r;
      r *= rr;
    }
  }
  void weights(double ux, double uy) {
    const int W = 2 * R + 1;
    const double a = -0.5 / s2;
    axis_weights(wx.data(), W, -R - ux, a);
    axis_weights(wy.data(), W, -R - uy, a);
  }

  // Saturated spot: Gauss-Newton fit of amplitude, centre and width of a Gaussian to the
  // unsaturated window pixels (the rim), weighted by the noise model.
  BlobReason fit_saturated(double sat_level, const PlaneFit& bgp, double* ux, double* uy,
                           Spot* spot) {
    const int W = 2 * R + 1;
    // Start: centroid of the saturated core, width from the expected footprint.
    double cx = 0, cy = 0, n = 0;
    int rim = 0;
    for (int j = 0; j < W; ++j)
      for (int i = 0; i < W; ++i) {
        const int k = j * W + i;
        if (raw[k] >= sat_level) {
          cx += i - R;
          cy += j - R;
          n += 1;
        } else if (d[k] > 3.0 * std::sqrt(var[k])) {
          ++rim;
        }
      }
    if (rim < 8) return BlobReason::kSaturatedNoRim;
    cx /= n;
    cy /= n;
    double s = std::sqrt(expected_var);
    // Amplitude so that the model reaches saturation at the core's edge radius.
    const double r_core = std::sqrt(n / M_PI);
    const double sat_excess = sat_level - bgp.c0;
    double A = sat_excess * std::exp(0.5 * r_core * r_core / (s * s));
    Eigen::Vector4d p(A, cx, cy, s);
    Eigen::Matrix4d H;
    int it = 0;
    for (it = 1; it <= o.max_iterations; ++it) {
      H.setZero();
      Eigen::Vector4d b = Eigen::Vector4d::Zero();
      for (int j = 0; j < W; ++j)
        for (int i = 0; i < W; ++i) {
          const int k = j * W + i;
          if (raw[k] >= sat_level) continue;
          const double dx = i - R - p[1], dy = j - R - p[2];
          const double r2 = dx * dx + dy * dy, is2 = 1.0 / (p[3] * p[3]);
          const double e = std::exp(-0.5 * r2 * is2);
          const double m = p[0] * e;
          const Eigen::Vector4d g(e, m * dx * is2, m * dy * is2, m * r2 * is2 / p[3]);
          const double w = 1.0 / var[k];
          H += w * g * g.transpose();
          b += w * g * (d[k] - m);
        }
      const Eigen::Vector4d step = H.ldlt().solve(b);
      if (!step.allFinite()) return BlobReason::kNoConvergence;
      p += step;
      p[3] = std::clamp(p[3], 0.3, 4.0 * std::sqrt(expected_var));
      if (std::abs(p[1]) > 0.5 * R || std::abs(p[2]) > 0.5 * R || !(p[0] > 0))
        return BlobReason::kNoConvergence;
      if (std::hypot(step[1], step[2]) < o.tolerance_px) break;
    }
    if (it > o.max_iterations) return BlobReason::kNoConvergence;
    const Eigen::Matrix4d C = H.inverse();
    *ux = p[1];
    *uy = p[2];
    spot->sigma_u_px = std::sqrt(std::max(C(1, 1), 0.0));
    spot->sigma_v_px = std::sqrt(std::max(C(2, 2), 0.0));
    spot->cov_uv_px2 = C(1, 2);
    spot->iterations = it;
    fit_sigma = p[3];
    return BlobReason::kSpot;
  }

  // Spot-shaped peaks inside a region too large to be one spot (a spot on glare or a flame
  // residual): local maxima that stand threshold_sigma above a ring of 8 points at 2.5 sigma.
  template <typename F>
  void peaks_in_region(const ImageView& im, int g_local, double sigma, F&& on_peak) {
    const int rr = static_cast<int>(std::lround(2.5 * o.spot_sigma_px)) + 1;
    const int rd = static_cast<int>(std::lround(rr / std::sqrt(2.0)));
    for (int q = region_first[g_local]; q < region_first[g_local + 1]; ++q) {
      const Run& r = runs[region_runs[q]];
      const int y = r.y;
      if (y - rr < 0 || y + rr >= im.height) continue;
      for (int x = std::max(r.x0, rr); x <= std::min(r.x1, im.width - 1 - rr); ++x) {
        const int v = im.at(x, y);
        bool is_max = true;
        for (int j = -1; j <= 1 && is_max; ++j)
          for (int i = -1; i <= 1; ++i) {
            if (!i && !j) continue;
            const int u = im.at(x + i, y + j);
            // Strict on one side so that a flat top gives one peak.
            if (u > v || (u == v && (j < 0 || (j == 0 && i < 0)))) {
              is_max = false;
              break;
            }
          }
        if (!is_max) continue;
        const double ring = (im.at(x + rr, y) + im.at(x - rr, y) + im.at(x, y + rr) +
                             im.at(x, y - rr) + im.at(x + rd, y + rd) + im.at(x - rd, y + rd) +
                             im.at(x + rd, y - rd) + im.at(x - rd, y - rd)) /
                            8.0;
        if (v - ring > o.threshold_sigma * sigma) on_peak(x, y);
      }
    }
  }

  // Measures every region found by label() from region index `base` on.
  DetectStatus measure_regions(const ImageView& im, int base, int window, double sat_level,
                               DetectionResult* out) {
    DetectStatus status = DetectStatus::kOk;
    const int nreg = static_cast<int>(regions.size()) - base;
    for (int gl = 0; gl < nreg; ++gl) {
      const Region& g = regions[base + gl];
      const double sigma = window >= 0 ? window_sigma : interp(sig_node, g.peak_x, g.peak_y);
      auto consider = [&](int sx, int sy) {
        if (static_cast<int>(out->spots.size()) >= o.max_spots) {
          status = DetectStatus::kOverflow;
          return;
        }
        Spot spot;
        RejectedBlob rej;
        const BlobReason reason = measure(im, sx, sy, g, 0.5 * sigma, sat_level, &spot, &rej);
        if (reason == BlobReason::kSpot) {
          for (const Spot& other : out->spots)
            if ((other.pixel - spot.pixel).squaredNorm() < 1.0) {
              rej.reason = BlobReason::kDuplicate;
              if (window < 0) reject(out, rej);
              return;
            }
          spot.window = window;
          out->spots.push_back(spot);
        } else {
          rej.reason = reason;
          reject(out, rej);
        }
      };
      if (g.area < o.min_area_px && g.saturated == 0) {
        RejectedBlob rej;
        rej.pixel = Vec2(g.peak_x, g.peak_y);
        rej.area_px = g.area;
        rej.peak_dn = g.peak_excess;
        rej.reason = BlobReason::kTooSmall;
        reject(out, rej);
        continue;
      }
      if (g.area <= o.max_area_px && g.area >= 12 && g.elongation() > o.max_elongation) {
        RejectedBlob rej;
        rej.pixel = Vec2(g.sx / g.area, g.sy / g.area);
        rej.area_px = g.area;
        rej.peak_dn = g.peak_excess;
        rej.reason = BlobReason::kElongated;
        reject(out, rej);
        continue;
      }
      if (g.area <= o.max_area_px) {
        consider(g.peak_x, g.peak_y);
        continue;
      }
      const size_t before = out->spots.size();
      peaks_in_region(im, gl, sigma, consider);
      if (out->spots.size() == before) {
        RejectedBlob rej;
        rej.pixel = Vec2(0.5 * (g.x0 + g.x1), 0.5 * (g.y0 + g.y1));
        rej.area_px = g.area;
        rej.peak_dn = g.peak_excess;
        rej.reason = BlobReason::kTooLarge;
        reject(out, rej);
      }
    }
    return status;
  }

  double frame_background = 0, frame_noise = 0, window_sigma = 0;
  double fit_sigma = 0;  // width of the last saturated fit
  int max_rejected = 0;
};

SpotDetector::SpotDetector(const DetectorOptions& options) {
  if (const std::string e = options.check(); !e.empty()) throw std::invalid_argument(e);
  impl_ = std::make_unique<Impl>(options);
}
SpotDetector::~SpotDetector() = default;
SpotDetector::SpotDetector(SpotDetector&&) noexcept = default;
SpotDetector& SpotDetector::operator=(SpotDetector&&) noexcept = default;
const DetectorOptions& SpotDetector::options() const {
  return impl_->o;
}

DetectStatus SpotDetector::detect(const ImageView& image, DetectionResult* out) {
  out->clear();
  out->spots.reserve(static_cast<size_t>(impl_->o.max_spots));
  out->rejected.reserve(static_cast<size_t>(impl_->max_rejected));
  if (!image.valid()) return DetectStatus::kBadImage;
  Impl& m = *impl_;
  m.build_mesh(image);
  m.node_row_y = -1;
  out->background_dn = m.frame_background;
  out->noise_dn = m.frame_noise;
  m.runs.clear();
  m.regions.clear();
  // A frame of glare could make millions of runs: stop at a bound well above any spot pattern.
  const size_t max_runs = static_cast<size_t>(m.o.max_spots) * 64;
  DetectStatus status = DetectStatus::kOk;
  for (int y = 0; y < image.height; ++y) {
    m.scan_row_mesh(image, y);
    if (m.runs.size() > max_runs) {
      status = DetectStatus::kOverflow;
      break;
    }
  }
  const double sat = m.o.saturation_level(image.format);
  m.label(image, 0, 0, image.height - 1, sat, nullptr);
  out->blobs = static_cast<int>(m.regions.size());
  const DetectStatus ms = m.measure_regions(image, 0, -1, sat, out);
  return status != DetectStatus::kOk ? status : ms;
}

DetectStatus SpotDetector::detect_windows(const ImageView& image,
                                          std::span<const TrackingWindow> windows,
                                          DetectionResult* out) {
  out->clear();
  out->spots.reserve(static_cast<size_t>(impl_->o.max_spots));
  out->rejected.reserve(static_cast<size_t>(impl_->max_rejected));
  if (!image.valid()) return DetectStatus::kBadImage;
  Impl& m = *impl_;
  const double sat = m.o.saturation_level(image.format);
  const double gain = m.o.gain_dn_per_e * level_scale(image.format);
  DetectStatus status = DetectStatus::kOk;
  double bg_sum = 0, noise_sum = 0;
  int searched = 0;
  for (size_t wi = 0; wi < windows.size(); ++wi) {
    const TrackingWindow& w = windows[wi];
    const int r = w.radius_px > 0 ? w.radius_px : m.o.track_radius_px;
    const int cx = static_cast<int>(std::lround(w.center.x()));
    const int cy = static_cast<int>(std::lround(w.center.y()));
    const int x0 = std::max(cx - r, 0), x1 = std::min(cx + r, image.width - 1);
    const int y0 = std::max(cy - r, 0), y1 = std::min(cy + r, image.height - 1);
    if (x1 - x0 < 4 || y1 - y0 < 4) continue;
    ++searched;
    // Background plane and noise of the window from its border pixels, clipped.
    int n = 0;
    auto add = [&](int x, int y) {
      m.ring_x[n] = x - cx;
      m.ring_y[n] = y - cy;
      m.ring_v[n] = image.at(x, y);
      ++n;
    };
    // The ring buffers hold the centroid ring; a window border may be longer: sample it.
    const int cap = static_cast<int>(m.ring_x.size());
    const int perim = 2 * (x1 - x0 + 1) + 2 * (y1 - y0 - 1);
    const int step = std::max(1, (perim + cap - 1) / cap);
    int k = 0;
    for (int x = x0; x <= x1; ++x, ++k) {
      if (k % step == 0 && n < cap) add(x, y0);
      if (k % step == 0 && n < cap) add(x, y1);
    }
    for (int y = y0 + 1; y < y1; ++y, ++k) {
      if (k % step == 0 && n < cap) add(x0, y);
      if (k % step == 0 && n < cap) add(x1, y);
    }
    const PlaneFit f = m.fit_plane(n);
    // Noise: the border's spread, but never below the model at this level (a border of few
    // pixels can come out low by chance).
    const double model = std::sqrt(1.0 / 12.0 + gain * std::max(f.c0, 0.0));
    const double sigma = std::max(f.sigma, model);
    bg_sum += f.c0;
    noise_sum += sigma;
    m.window_sigma = sigma;
    const double thr = m.o.threshold_sigma * sigma;
    const size_t first = m.runs.size();
    m.runs.clear();
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double level = f.c0 + f.c1 * (x - cx) + f.c2 * (y - cy) + thr;
        if (image.at(x, y) > level) m.push_pixel(x, y);
      }
    (void)first;
    m.regions.clear();
    const double plane[5] = {f.c0, f.c1, f.c2, static_cast<double>(cx), static_cast<double>(cy)};
    m.label(image, 0, y0, y1, sat, plane);
    out->blobs += static_cast<int>(m.regions.size());
    const DetectStatus s = m.measure_regions(image, 0, static_cast<int>(wi), sat, out);
    if (s != DetectStatus::kOk) status = s;
  }
  if (searched > 0) {
    out->background_dn = bg_sum / searched;
    out->noise_dn = noise_sum / searched;
  }
  return status;
}

double centroid_crlb_px(double sigma_px, double peak_dn, double background_dn, double read_noise_dn,
                        double gain_dn_per_e, double phase_u, double phase_v) {
  // Pixel-integrated Gaussian of flux peak * 2 pi sigma^2 at (phase_u, phase_v) from a pixel
  // centre; parameters (u, v, flux, background); Fisher information sum(g g^T / var).
  const double flux = peak_dn * 2 * M_PI * sigma_px * sigma_px;
  const int r = static_cast<int>(std::ceil(8 * sigma_px)) + 1;
  const double is = 1.0 / (std::sqrt(2.0) * sigma_px);
  auto cdf = [&](double t) { return 0.5 * std::erfc(-t * is); };
  auto pdf = [&](double t) {
    return std::exp(-0.5 * t * t / (sigma_px * sigma_px)) / (std::sqrt(2 * M_PI) * sigma_px);
  };
  Eigen::Matrix4d F = Eigen::Matrix4d::Zero();
  for (int j = -r; j <= r; ++j) {
    const double a0 = j - 0.5 - phase_v, a1 = j + 0.5 - phase_v;
    const double py = cdf(a1) - cdf(a0), dpy = -(pdf(a1) - pdf(a0));
    for (int i = -r; i <= r; ++i) {
      const double b0 = i - 0.5 - phase_u, b1 = i + 0.5 - phase_u;
      const double px = cdf(b1) - cdf(b0), dpx = -(pdf(b1) - pdf(b0));
      const double mu = flux * px * py;
      const double var = read_noise_dn * read_noise_dn + gain_dn_per_e * (mu + background_dn);
      const Eigen::Vector4d g(flux * dpx * py, flux * px * dpy, px * py, 1.0);
      F += g * g.transpose() / var;
    }
  }
  const Eigen::Matrix4d C = F.inverse();
  return std::sqrt(C(0, 0));
}

}  // namespace planepose
