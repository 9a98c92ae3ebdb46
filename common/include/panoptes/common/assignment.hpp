#pragma once
// Minimum-cost assignment (Hungarian method in the shortest-augmenting-path
// form, O(n^2 m)) on a dense cost matrix: the tracker's and fusion's
// association and the evaluation's ground-truth matching all use it.

#include <vector>

namespace panoptes {

// Entries >= kInfeasible are forbidden pairs: never in the result.
inline constexpr double kInfeasible = 1e9;

// Reused between calls so that a solver per frame allocates nothing.
struct AssignmentScratch {
  std::vector<double> u, v, minv;
  std::vector<int> p, way, result;
  std::vector<char> used;
};

// costs: rows x cols, row-major, finite. For each row its column, or -1
// (more rows than columns, or only forbidden pairs left). Every column is
// used when cols <= rows and every row when rows <= cols, forbidden pairs
// aside.
void solveAssignment(const std::vector<double>& costs, int rows, int cols, AssignmentScratch* scratch,
                     std::vector<int>* row_to_col);
std::vector<int> solveAssignment(const std::vector<double>& costs, int rows, int cols);

}  // namespace panoptes
