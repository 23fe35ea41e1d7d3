// The gated assignment against brute force, and the association options' check.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "planepose/associate.hpp"

namespace planepose {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The objective the assignment minimises: sum over used pairs of (cost - forbidden), only pairs
// cheaper than `forbidden` allowed. With forbidden = inf: the most pairs, then the least cost,
// scored here as (pairs, cost) lexicographically via a large per-pair bonus.
struct Score {
  int pairs = 0;
  double cost = 0.0;
};

bool better(const Score& a, const Score& b, double forbidden) {
  if (std::isinf(forbidden)) {
    if (a.pairs != b.pairs) return a.pairs > b.pairs;
    return a.cost < b.cost - 1e-12;
  }
  return a.cost - a.pairs * forbidden < b.cost - b.pairs * forbidden - 1e-12;
}

void brute(const std::vector<double>& cost, int rows, int cols, double forbidden, int r,
           std::vector<char>& used, Score cur, Score* best, bool* have) {
  if (r == rows) {
    if (!*have || better(cur, *best, forbidden)) {
      *best = cur;
      *have = true;
    }
    return;
  }
  brute(cost, rows, cols, forbidden, r + 1, used, cur, best, have);  // row r unassigned
  for (int c = 0; c < cols; ++c) {
    const double x = cost[static_cast<size_t>(r * cols + c)];
    if (used[static_cast<size_t>(c)] || !(x < forbidden)) continue;
    used[static_cast<size_t>(c)] = 1;
    brute(cost, rows, cols, forbidden, r + 1, used, {cur.pairs + 1, cur.cost + x}, best, have);
    used[static_cast<size_t>(c)] = 0;
  }
}

Score score_of(const std::vector<double>& cost, int cols, double forbidden,
               const std::vector<int>& row_to_col) {
  Score s;
  std::vector<char> used(static_cast<size_t>(cols), 0);
  for (size_t r = 0; r < row_to_col.size(); ++r) {
    const int c = row_to_col[r];
    if (c < 0) continue;
    EXPECT_LT(c, cols);
    EXPECT_FALSE(used[static_cast<size_t>(c)]) << "column " << c << " used twice";
    used[static_cast<size_t>(c)] = 1;
    const double x = cost[r * static_cast<size_t>(cols) + static_cast<size_t>(c)];
    EXPECT_LT(x, forbidden) << "a forbidden entry was used";
    ++s.pairs;
    s.cost += x;
  }
  return s;
}

TEST(Assignment, MatchesBruteForceOnRandomRectangularProblems) {
  std::mt19937_64 rng(11);
  AssignmentScratch scratch;  // one scratch across sizes: it must re-size correctly
  std::vector<int> row_to_col;
  int cases = 0, with_forbidden = 0;
  for (int rows = 1; rows <= 6; ++rows) {
    for (int cols = 1; cols <= 6; ++cols) {
      for (int trial = 0; trial < 60; ++trial) {
        // Costs like squared pixel distances, some beyond the gate, some exactly tied.
        std::uniform_real_distribution<double> u(0.0, 100.0);
        std::vector<double> cost(static_cast<size_t>(rows * cols));
        for (double& x : cost) x = trial % 5 == 0 ? std::floor(u(rng) / 20.0) : u(rng);
        const double forbidden = trial % 3 == 0 ? kInf : trial % 3 == 1 ? 64.0 : 30.0;
        if (trial % 4 == 0)
          for (double& x : cost)
            if (u(rng) < 30.0) x = kInf;  // entries no gate could admit
        const double total = solve_assignment(cost, rows, cols, forbidden, &row_to_col, &scratch);
        ASSERT_EQ(row_to_col.size(), static_cast<size_t>(rows));
        const Score got = score_of(cost, cols, forbidden, row_to_col);
        EXPECT_NEAR(total, got.cost, 1e-9);
        Score want;
        bool have = false;
        std::vector<char> used(static_cast<size_t>(cols), 0);
        brute(cost, rows, cols, forbidden, 0, used, {}, &want, &have);
        ASSERT_TRUE(have);
        EXPECT_FALSE(better(want, got, forbidden))
            << rows << "x" << cols << " forbidden " << forbidden << ": got " << got.pairs
            << " pairs cost " << got.cost << ", brute force " << want.pairs << " pairs cost "
            << want.cost;
        if (std::isinf(forbidden)) {
          EXPECT_EQ(got.pairs, want.pairs);
        }
        ++cases;
        with_forbidden += got.pairs < std::min(rows, cols);
      }
    }
  }
  EXPECT_EQ(cases, 6 * 6 * 60);
  EXPECT_GT(with_forbidden, 100);  // the gate really left rows unassigned in many cases
}

TEST(Assignment, LeavesARowUnassignedRatherThanForcingTwoPoorPairs) {
  // Row 0 fits column 0 well; row 1 only fits column 0 (its own spot is missing); row 0 could
  // also take column 1 at nearly the gate. Forcing both rows in (70) costs more than leaving
  // row 1 out (1 + 64): the gate is the price of an unassigned row.
  const std::vector<double> cost = {1.0, 60.0,  //
                                    10.0, kInf};
  std::vector<int> row_to_col;
  AssignmentScratch scratch;
  const double total = solve_assignment(cost, 2, 2, 64.0, &row_to_col, &scratch);
  EXPECT_EQ(row_to_col, (std::vector<int>{0, -1}));
  EXPECT_EQ(total, 1.0);
  // With no gate, the most pairs win.
  solve_assignment(cost, 2, 2, kInf, &row_to_col, &scratch);
  EXPECT_EQ(row_to_col, (std::vector<int>{1, 0}));
}

TEST(Assignment, EmptyAndAllForbidden) {
  std::vector<int> row_to_col = {7};
  AssignmentScratch scratch;
  EXPECT_EQ(solve_assignment({}, 0, 3, 10.0, &row_to_col, &scratch), 0.0);
  EXPECT_TRUE(row_to_col.empty());
  EXPECT_EQ(solve_assignment({}, 3, 0, 10.0, &row_to_col, &scratch), 0.0);
  EXPECT_EQ(row_to_col, (std::vector<int>{-1, -1, -1}));
  const std::vector<double> far = {20, 30, 40, 50, 60, 70};
  EXPECT_EQ(solve_assignment(far, 2, 3, 10.0, &row_to_col, &scratch), 0.0);
  EXPECT_EQ(row_to_col, (std::vector<int>{-1, -1}));
  const std::vector<double> nan = {std::nan(""), 1.0};
  solve_assignment(nan, 1, 2, 10.0, &row_to_col, &scratch);
  EXPECT_EQ(row_to_col, (std::vector<int>{1}));
}

TEST(AssociationOptions, CheckNamesTheKeyAndWhatWasFound) {
  EXPECT_EQ(AssociationOptions{}.check(), "");
  const auto message = [](auto edit) {
    AssociationOptions o;
    edit(o);
    return o.check();
  };
  EXPECT_EQ(message([](auto& o) { o.gate_px = -2; }),
            "association.gate_px: expected a number > 0, found -2");
  EXPECT_EQ(message([](auto& o) { o.verify_rms_px = 0; }),
            "association.verify_rms_px: expected a number > 0, found 0");
  EXPECT_EQ(message([](auto& o) { o.min_spots = 4; }),
            "association.min_spots: expected an integer >= 6 (two disks of 3 spots), found 4");
  EXPECT_EQ(message([](auto& o) { o.max_hypotheses = 0; }),
            "association.max_hypotheses: expected an integer >= 1, found 0");
  EXPECT_EQ(message([](auto& o) { o.lost_frames_before_reacquire = 0; }),
            "association.lost_frames_before_reacquire: expected an integer >= 1, found 0");
  EXPECT_EQ(message([](auto& o) { o.fan_tolerance_mm = std::nan(""); }),
            "association.fan_tolerance_mm: expected a number > 0, found nan");
  EXPECT_EQ(message([](auto& o) { o.verify_max_px = 9; }),
            "association.verify_max_px: expected at most gate_px = 8 (a spot outside the gate "
            "is never assigned), found 9");
  EXPECT_EQ(message([](auto& o) { o.fan_angle_tolerance_deg = 50; }),
            "association.fan_angle_tolerance_deg: expected less than 45 degrees, found 50");
  EXPECT_EQ(to_string(AssociationStatus::kTracked), std::string("tracked"));
  EXPECT_EQ(to_string(AssociationStatus::kReacquired), std::string("reacquired"));
  EXPECT_EQ(to_string(AssociationStatus::kLost), std::string("lost"));
}

}  // namespace
}  // namespace planepose
