#include <algorithm>
#include <numeric>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "panoptes/common/assignment.hpp"

namespace panoptes {
namespace {

double total(const std::vector<double>& cost, int cols, const std::vector<int>& assigned) {
  double sum = 0;
  for (std::size_t i = 0; i < assigned.size(); ++i)
    if (assigned[i] >= 0) sum += cost[i * static_cast<std::size_t>(cols) + static_cast<std::size_t>(assigned[i])];
  return sum;
}

// Best total over all injective row->column maps (the smaller side fully used).
double bruteForce(const std::vector<double>& cost, int rows, int cols) {
  double best = 1e300;
  if (rows <= cols) {
    std::vector<int> columns(static_cast<std::size_t>(cols));
    std::iota(columns.begin(), columns.end(), 0);
    do {
      double sum = 0;
      for (int i = 0; i < rows; ++i) sum += cost[static_cast<std::size_t>(i * cols + columns[i])];
      best = std::min(best, sum);
    } while (std::next_permutation(columns.begin(), columns.end()));
  } else {
    std::vector<int> rows_of(static_cast<std::size_t>(rows));
    std::iota(rows_of.begin(), rows_of.end(), 0);
    do {
      double sum = 0;
      for (int j = 0; j < cols; ++j) sum += cost[static_cast<std::size_t>(rows_of[j] * cols + j)];
      best = std::min(best, sum);
    } while (std::next_permutation(rows_of.begin(), rows_of.end()));
  }
  return best;
}

TEST(Assignment, MatchesBruteForceOnRandomMatrices) {
  cv::RNG rng(42);
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = rng.uniform(1, 6), cols = rng.uniform(1, 6);
    std::vector<double> cost(static_cast<std::size_t>(rows * cols));
    for (auto& c : cost) c = rng.uniform(0.0, 10.0);
    const auto assigned = solveAssignment(cost, rows, cols);
    ASSERT_EQ(static_cast<int>(assigned.size()), rows);
    std::vector<int> used;
    for (int a : assigned)
      if (a >= 0) used.push_back(a);
    std::sort(used.begin(), used.end());
    EXPECT_EQ(std::adjacent_find(used.begin(), used.end()), used.end()) << "a column used twice";
    EXPECT_EQ(static_cast<int>(used.size()), std::min(rows, cols));
    EXPECT_NEAR(total(cost, cols, assigned), bruteForce(cost, rows, cols), 1e-9) << rows << "x" << cols;
  }
}

TEST(Assignment, EmptySides) {
  EXPECT_TRUE(solveAssignment({}, 0, 3).empty());
  EXPECT_EQ(solveAssignment({}, 2, 0), (std::vector<int>{-1, -1}));
}

}  // namespace
}  // namespace panoptes
