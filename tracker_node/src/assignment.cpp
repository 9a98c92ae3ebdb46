#include "panoptes/tracker/assignment.hpp"

#include <limits>

namespace panoptes::tracker {

// Shortest augmenting paths with potentials (Kuhn-Munkres in the form of
// Jonker and Volgenant), for n <= m; the other case runs on the transpose.
std::vector<int> minCostAssignment(const std::vector<double>& cost, int rows, int cols) {
  std::vector<int> assigned(static_cast<std::size_t>(rows), -1);
  if (rows == 0 || cols == 0) return assigned;
  const bool transposed = rows > cols;
  const int n = transposed ? cols : rows;
  const int m = transposed ? rows : cols;
  auto at = [&](int i, int j) {  // i < n, j < m
    return transposed ? cost[static_cast<std::size_t>(j) * cols + i]
                      : cost[static_cast<std::size_t>(i) * cols + j];
  };
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0), v(m + 1, 0), min_slack(m + 1);
  std::vector<int> row_of(m + 1, 0), way(m + 1, 0);  // row_of[j]: row (1-based) on column j
  std::vector<char> used(m + 1);
  for (int i = 1; i <= n; ++i) {
    row_of[0] = i;
    int j0 = 0;
    std::fill(min_slack.begin(), min_slack.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = row_of[j0];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double slack = at(i0 - 1, j - 1) - u[i0] - v[j];
        if (slack < min_slack[j]) {
          min_slack[j] = slack;
          way[j] = j0;
        }
        if (min_slack[j] < delta) {
          delta = min_slack[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[row_of[j]] += delta;
          v[j] -= delta;
        } else {
          min_slack[j] -= delta;
        }
      }
      j0 = j1;
    } while (row_of[j0] != 0);
    do {
      const int j1 = way[j0];
      row_of[j0] = row_of[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= m; ++j) {
    if (row_of[j] == 0) continue;
    if (transposed) {
      assigned[j - 1] = row_of[j] - 1;
    } else {
      assigned[row_of[j] - 1] = j - 1;
    }
  }
  return assigned;
}

}  // namespace panoptes::tracker
