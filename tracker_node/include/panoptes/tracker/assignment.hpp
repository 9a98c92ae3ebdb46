#pragma once
// Minimum-cost assignment (Hungarian algorithm, shortest augmenting paths,
// O(n^2 m)), used by the tracker to associate detections with tracks and by
// the MOT metrics to match ground truth with results.

#include <vector>

namespace panoptes::tracker {

// cost is row-major, rows x cols, finite. Returns for each row the column
// assigned to it, or -1 when there are more rows than columns and the row
// got none. Every column is used when cols <= rows and vice versa. Callers
// that gate pairs give them a large cost and drop such pairs afterwards.
std::vector<int> minCostAssignment(const std::vector<double>& cost, int rows, int cols);

}  // namespace panoptes::tracker
