#include "panoptes/common/assignment.hpp"

#include <limits>

namespace panoptes {
namespace {

// e-maxx formulation, needs n <= m; 1-based potentials. a(i, j) = cost of
// row i (1..n), column j (1..m).
template <class Cost>
void hungarian(int n, int m, Cost a, AssignmentScratch* s, std::vector<int>* row_to_col) {
  const double inf = std::numeric_limits<double>::infinity();
  s->u.assign(static_cast<std::size_t>(n + 1), 0);
  s->v.assign(static_cast<std::size_t>(m + 1), 0);
  s->p.assign(static_cast<std::size_t>(m + 1), 0);
  s->way.assign(static_cast<std::size_t>(m + 1), 0);
  for (int i = 1; i <= n; ++i) {
    s->p[0] = i;
    int j0 = 0;
    s->minv.assign(static_cast<std::size_t>(m + 1), inf);
    s->used.assign(static_cast<std::size_t>(m + 1), 0);
    do {
      s->used[static_cast<std::size_t>(j0)] = 1;
      const int i0 = s->p[static_cast<std::size_t>(j0)];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        if (s->used[uj]) continue;
        const double cur = a(i0 - 1, j - 1) - s->u[static_cast<std::size_t>(i0)] - s->v[uj];
        if (cur < s->minv[uj]) {
          s->minv[uj] = cur;
          s->way[uj] = j0;
        }
        if (s->minv[uj] < delta) {
          delta = s->minv[uj];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        const auto uj = static_cast<std::size_t>(j);
        if (s->used[uj]) {
          s->u[static_cast<std::size_t>(s->p[uj])] += delta;
          s->v[uj] -= delta;
        } else {
          s->minv[uj] -= delta;
        }
      }
      j0 = j1;
    } while (s->p[static_cast<std::size_t>(j0)] != 0);
    do {
      const int j1 = s->way[static_cast<std::size_t>(j0)];
      s->p[static_cast<std::size_t>(j0)] = s->p[static_cast<std::size_t>(j1)];
      j0 = j1;
    } while (j0 != 0);
  }
  row_to_col->assign(static_cast<std::size_t>(n), -1);
  for (int j = 1; j <= m; ++j) {
    const int i = s->p[static_cast<std::size_t>(j)];
    if (i > 0) (*row_to_col)[static_cast<std::size_t>(i - 1)] = j - 1;
  }
}

}  // namespace

void solveAssignment(const std::vector<double>& costs, int rows, int cols, AssignmentScratch* s,
                     std::vector<int>* row_to_col) {
  row_to_col->assign(static_cast<std::size_t>(rows), -1);
  if (rows == 0 || cols == 0) return;
  const auto at = [&](int r, int c) { return costs[static_cast<std::size_t>(r * cols + c)]; };
  if (rows <= cols) {
    hungarian(rows, cols, at, s, row_to_col);
  } else {
    hungarian(cols, rows, [&](int c, int r) { return at(r, c); }, s, &s->result);
    for (int c = 0; c < cols; ++c) {
      const int r = s->result[static_cast<std::size_t>(c)];
      if (r >= 0) (*row_to_col)[static_cast<std::size_t>(r)] = c;
    }
  }
  for (int r = 0; r < rows; ++r) {
    int& c = (*row_to_col)[static_cast<std::size_t>(r)];
    if (c >= 0 && at(r, c) >= kInfeasible) c = -1;
  }
}

std::vector<int> solveAssignment(const std::vector<double>& costs, int rows, int cols) {
  AssignmentScratch scratch;
  std::vector<int> out;
  solveAssignment(costs, rows, cols, &scratch, &out);
  return out;
}

}  // namespace panoptes
