// Gated minimum-cost assignment (Hungarian method in the shortest-augmenting-path form of
// Jonker and Volgenant), the association status names and the options check.
#include <algorithm>
#include <cmath>
#include <limits>

#include "planepose/associate.hpp"

namespace planepose {

const char* to_string(AssociationStatus s) {
  switch (s) {
    case AssociationStatus::kTracked:
      return "tracked";
    case AssociationStatus::kReacquired:
      return "reacquired";
    case AssociationStatus::kLost:
      return "lost";
  }
  return "?";
}

const OptionSection<AssociationOptions>& association_options_section() {
  using O = AssociationOptions;
  static const OptionSection<O> section{
      "association",
      {
          option<O>("gate_px", &O::gate_px, positive(),
                    "a detection further than this from a beam's predicted spot is never that "
                    "beam's spot"),
          option<O>("verify_max_px", &O::verify_max_px, positive(),
                    "verification: every assigned spot must lie within this of the solved pose's "
                    "reprojection (the worst is dropped and the rest re-solved until they do)",
                    "number in (0, `gate_px`]"),
          option<O>("verify_rms_px", &O::verify_rms_px, positive(),
                    "... and their RMS within this"),
          // Two disks of three spots each: the fewest any pose is solved from.
          option<O>("min_spots", &O::min_spots, at_least(6, "two disks of 3 spots"),
                    "fewest verified spots for a pose (two disks of 3; the `solver`'s per-disk "
                    "rules apply on top); at most the target's number of beam ends (2 x its "
                    "beams)",
                    "integer >= 6"),
          option<O>("fan_tolerance_mm", &O::fan_tolerance_mm, positive(),
                    "re-acquisition: a spot belongs to a hypothesised fan when its wall point lies "
                    "within this of the fan plane and its beam line passes this close to the fan "
                    "centre"),
          option<O>("fan_angle_tolerance_deg", &O::fan_angle_tolerance_deg, positive(),
                    "... and its beam's angle in the fan matches a model beam within this",
                    "number in (0, 45)"),
          option<O>("max_hypotheses", &O::max_hypotheses, at_least(1),
                    "labelled hypotheses verified per re-acquisition, at most"),
          option<O>("lost_frames_before_reacquire", &O::lost_frames_before_reacquire, at_least(1),
                    "frames without a verified pose before the tracker stops predicting and "
                    "re-acquires"),
      },
      [](const O& o) -> OptionError {
        if (o.verify_max_px > o.gate_px)
          return {"verify_max_px", "expected at most gate_px = " + format_number(o.gate_px) +
                                       " (a spot outside the gate is never assigned), found " +
                                       format_number(o.verify_max_px)};
        // Beams closer than twice the tolerance could not be told apart; 45 deg is far beyond.
        if (o.fan_angle_tolerance_deg >= 45.0)
          return {"fan_angle_tolerance_deg", "expected less than 45 degrees, found " +
                                                 format_number(o.fan_angle_tolerance_deg)};
        return {};
      }};
  return section;
}

std::string AssociationOptions::check() const {
  return check_options(association_options_section(), *this);
}

double solve_assignment(std::span<const double> cost, int rows, int cols, double forbidden,
                        std::vector<int>* row_to_col, AssignmentScratch* scratch) {
  row_to_col->assign(static_cast<size_t>(std::max(rows, 0)), -1);
  if (rows <= 0 || cols <= 0) return 0.0;
  const auto at = [&](int r, int c) {
    return cost[static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(c)];
  };
  constexpr double kInf = std::numeric_limits<double>::infinity();

  // Every row also gets its own way out: n "unassigned" columns, each costing `forbidden` to
  // any row. The problem is then min sum (cost - forbidden) over the pairs used, and a full
  // assignment always exists. With no finite gate, leaving a row unassigned must cost more than
  // any rearrangement of the real pairs can save: the most rows are assigned.
  double unassigned = forbidden;
  if (!std::isfinite(forbidden)) {
    double max_abs = 0.0;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        if (std::isfinite(at(r, c))) max_abs = std::max(max_abs, std::abs(at(r, c)));
    unassigned = 1.0 + 2.0 * (rows + 1) * max_abs;
  }
  const int n = rows, m = cols + rows;  // columns 1..cols real, cols+1..m the way out
  const auto a = [&](int i, int j) {    // 1-based
    if (j > cols) return unassigned;
    const double c = at(i - 1, j - 1);
    return c < forbidden ? c : kInf;  // NaN too is never used
  };

  AssignmentScratch& s = *scratch;
  s.u.assign(static_cast<size_t>(n + 1), 0.0);
  s.v.assign(static_cast<size_t>(m + 1), 0.0);
  s.shortest.assign(static_cast<size_t>(m + 1), kInf);
  s.path.assign(static_cast<size_t>(m + 1), 0);
  s.col_to_row.assign(static_cast<size_t>(m + 1), 0);
  s.seen_cols.assign(static_cast<size_t>(m + 1), 0);
  auto& u = s.u;
  auto& v = s.v;
  auto& minv = s.shortest;
  auto& way = s.path;
  auto& p = s.col_to_row;  // p[j]: row of column j (1-based), 0 = free; p[0] = row being added
  auto& used = s.seen_cols;

  // One shortest augmenting path (Dijkstra on reduced costs) per row.
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[static_cast<size_t>(j0)] = 1;
      const int i0 = p[static_cast<size_t>(j0)];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[static_cast<size_t>(j)]) continue;
        const double cur = a(i0, j) - u[static_cast<size_t>(i0)] - v[static_cast<size_t>(j)];
        if (cur < minv[static_cast<size_t>(j)]) {
          minv[static_cast<size_t>(j)] = cur;
          way[static_cast<size_t>(j)] = j0;
        }
        if (minv[static_cast<size_t>(j)] < delta) {
          delta = minv[static_cast<size_t>(j)];
          j1 = j;
        }
      }
      // A free way-out column is always reachable at a finite cost, so j1 is set.
      for (int j = 0; j <= m; ++j) {
        if (used[static_cast<size_t>(j)]) {
          u[static_cast<size_t>(p[static_cast<size_t>(j)])] += delta;
          v[static_cast<size_t>(j)] -= delta;
        } else {
          minv[static_cast<size_t>(j)] -= delta;
        }
      }
      j0 = j1;
    } while (p[static_cast<size_t>(j0)] != 0);
    do {
      const int j1 = way[static_cast<size_t>(j0)];
      p[static_cast<size_t>(j0)] = p[static_cast<size_t>(j1)];
      j0 = j1;
    } while (j0 != 0);
  }

  double total = 0.0;
  for (int j = 1; j <= cols; ++j) {
    const int i = p[static_cast<size_t>(j)];
    if (i == 0) continue;
    (*row_to_col)[static_cast<size_t>(i - 1)] = j - 1;
    total += at(i - 1, j - 1);
  }
  return total;
}

}  // namespace planepose
