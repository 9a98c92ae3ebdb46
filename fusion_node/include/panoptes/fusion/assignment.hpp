#pragma once
// Minimum-cost assignment (Hungarian method, O(n^2 m)) on a dense cost
// matrix. Entries >= kInfeasible are forbidden pairs. Used by association
// and by the evaluation's ground-truth matching.

#include <vector>

namespace panoptes::fusion {

inline constexpr double kInfeasible = 1e9;

// costs: rows x cols, row-major. Returns for each row its column or -1.
// `scratch` is reused between calls to avoid allocations.
struct HungarianScratch {
  std::vector<double> u, v, minv, transposed;
  std::vector<int> p, way, result;
  std::vector<char> used;
};
void solveAssignment(const std::vector<double>& costs, int rows, int cols, HungarianScratch* scratch,
                     std::vector<int>* row_to_col);

}  // namespace panoptes::fusion
