#include "panoptes/eval/mot.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>

#include "panoptes/common/assignment.hpp"
#include "panoptes/geometry/box.hpp"

namespace panoptes::eval {

using geometry::iou;
namespace {

constexpr double kForbidden = kInfeasible;

struct Frame {
  std::vector<const MotEntry*> gt, ignored, results;
};

// Pairs (row, col) of an IoU matching with IoU >= threshold, maximising
// total IoU plus `bonus` for the preferred pairs.
template <class Prefer>
std::vector<std::pair<int, int>> matchFrame(const std::vector<const MotEntry*>& rows,
                                            const std::vector<const MotEntry*>& cols, double threshold,
                                            Prefer prefer) {
  std::vector<std::pair<int, int>> pairs;
  if (rows.empty() || cols.empty()) return pairs;
  const int nr = static_cast<int>(rows.size()), nc = static_cast<int>(cols.size());
  std::vector<double> cost(static_cast<std::size_t>(nr) * nc);
  for (int i = 0; i < nr; ++i) {
    for (int j = 0; j < nc; ++j) {
      const double o = iou(rows[i]->box, cols[j]->box);
      double c = kForbidden;
      if (o >= threshold - 1e-12) c = (prefer(*rows[i], *cols[j]) ? -1000.0 : 0.0) - o;
      cost[static_cast<std::size_t>(i) * nc + j] = c;
    }
  }
  const auto assigned = solveAssignment(cost, nr, nc);
  for (int i = 0; i < nr; ++i) {
    const int j = assigned[i];
    if (j >= 0 && cost[static_cast<std::size_t>(i) * nc + j] < kForbidden / 2) pairs.emplace_back(i, j);
  }
  return pairs;
}

}  // namespace

Expected<std::vector<MotEntry>> readMot(std::istream& in, bool gt) {
  std::vector<MotEntry> entries;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream fields(line);
    MotEntry e;
    if (!(fields >> e.frame >> e.id >> e.box.x >> e.box.y >> e.box.width >> e.box.height)) {
      return Error{"line " + std::to_string(number), "expected frame,id,left,top,width,height: '" + line + "'"};
    }
    double value = 0;
    if (fields >> value) e.conf = value;
    if (gt) {
      if (fields >> value) e.object_class = static_cast<int>(value);
      if (fields >> value) e.visibility = value;
    }
    if (e.box.width < 0 || e.box.height < 0) {
      return Error{"line " + std::to_string(number), "negative box size"};
    }
    entries.push_back(e);
  }
  return entries;
}

std::string motResultLine(int frame, std::uint64_t id, const cv::Rect2d& box, double score) {
  char line[160];
  std::snprintf(line, sizeof line, "%d,%llu,%.2f,%.2f,%.2f,%.2f,%.4f,-1,-1,-1", frame,
                static_cast<unsigned long long>(id), box.x, box.y, box.width, box.height, score);
  return line;
}

MotMetrics evaluateMot(const std::vector<MotEntry>& gt, const std::vector<MotEntry>& results,
                       const MotOptions& options) {
  std::map<int, Frame> frames;
  for (const auto& g : gt) {
    auto& f = frames[g.frame];
    (g.conf == 0 || g.visibility < options.min_visibility ? f.ignored : f.gt).push_back(&g);
  }
  for (const auto& r : results) frames[r.frame].results.push_back(&r);

  MotMetrics m;
  std::map<long, long> last_match;       // gt id -> last result id it was matched to
  std::map<long, long> previous_frame;   // gt id -> result id matched in the previous frame
  std::map<long, int> gt_frames, gt_tracked;
  std::map<long, bool> was_tracked;      // gt id -> tracked in its last frame
  std::map<std::pair<long, long>, long> pair_frames;  // (gt id, result id) -> frames matched
  std::map<long, long> result_boxes;     // result id -> boxes considered
  double iou_sum = 0;

  for (auto& [number, f] : frames) {
    // Results on ignored ground truth are dropped first.
    std::vector<const MotEntry*> results_kept;
    {
      const auto on_ignored = matchFrame(f.ignored, f.results, options.iou_threshold,
                                         [](const MotEntry&, const MotEntry&) { return false; });
      std::vector<char> dropped(f.results.size(), 0);
      for (auto [i, j] : on_ignored) dropped[j] = 1;
      (void)number;
      for (std::size_t j = 0; j < f.results.size(); ++j)
        if (!dropped[j]) results_kept.push_back(f.results[j]);
    }
    const auto pairs = matchFrame(f.gt, results_kept, options.iou_threshold,
                                  [&](const MotEntry& g, const MotEntry& r) {
                                    auto it = previous_frame.find(g.id);
                                    return it != previous_frame.end() && it->second == r.id;
                                  });
    std::map<long, long> this_frame;
    for (auto [i, j] : pairs) {
      const MotEntry& g = *f.gt[i];
      const MotEntry& r = *results_kept[j];
      auto last = last_match.find(g.id);
      if (last != last_match.end() && last->second != r.id) ++m.id_switches;
      last_match[g.id] = r.id;
      this_frame[g.id] = r.id;
      iou_sum += iou(g.box, r.box);
      ++gt_tracked[g.id];
      ++pair_frames[{g.id, r.id}];
    }
    for (const MotEntry* g : f.gt) {
      ++gt_frames[g->id];
      const bool tracked = this_frame.count(g->id) != 0;
      auto w = was_tracked.find(g->id);
      if (tracked && w != was_tracked.end() && !w->second && gt_tracked[g->id] > 1) ++m.fragmentations;
      was_tracked[g->id] = tracked;
    }
    for (const MotEntry* r : results_kept) ++result_boxes[r->id];
    previous_frame = std::move(this_frame);
    m.gt += static_cast<long>(f.gt.size());
    m.results += static_cast<long>(results_kept.size());
    m.tp += static_cast<long>(pairs.size());
  }
  m.fp = m.results - m.tp;
  m.fn = m.gt - m.tp;
  m.gt_ids = static_cast<int>(gt_frames.size());
  for (auto [id, count] : gt_frames) {
    const double ratio = static_cast<double>(gt_tracked[id]) / count;
    if (ratio >= 0.8) ++m.mostly_tracked;
    if (ratio < 0.2) ++m.mostly_lost;
  }
  m.mota = m.gt > 0 ? 1.0 - static_cast<double>(m.fn + m.fp + m.id_switches) / m.gt : 0.0;
  m.motp = m.tp > 0 ? iou_sum / m.tp : 0.0;
  m.precision = m.results > 0 ? static_cast<double>(m.tp) / m.results : 0.0;
  m.recall = m.gt > 0 ? static_cast<double>(m.tp) / m.gt : 0.0;

  // Identity: one-to-one gt id <-> result id maximising frames matched.
  std::vector<long> gt_ids, result_ids;
  for (auto [id, count] : gt_frames) gt_ids.push_back(id);
  for (auto [id, count] : result_boxes) result_ids.push_back(id);
  const int ng = static_cast<int>(gt_ids.size()), nr = static_cast<int>(result_ids.size());
  std::vector<double> cost(static_cast<std::size_t>(ng) * nr, 0.0);
  std::map<long, int> column;
  for (int j = 0; j < nr; ++j) column[result_ids[j]] = j;
  std::map<long, int> row;
  for (int i = 0; i < ng; ++i) row[gt_ids[i]] = i;
  for (auto [key, count] : pair_frames) {
    cost[static_cast<std::size_t>(row[key.first]) * nr + column[key.second]] = -static_cast<double>(count);
  }
  const auto assigned = solveAssignment(cost, ng, nr);
  for (int i = 0; i < ng; ++i) {
    if (assigned[i] >= 0) m.idtp += static_cast<long>(-cost[static_cast<std::size_t>(i) * nr + assigned[i]]);
  }
  m.idfn = m.gt - m.idtp;
  m.idfp = m.results - m.idtp;
  const long denominator = 2 * m.idtp + m.idfp + m.idfn;
  m.idf1 = denominator > 0 ? 2.0 * m.idtp / denominator : 0.0;
  m.idp = m.results > 0 ? static_cast<double>(m.idtp) / m.results : 0.0;
  m.idr = m.gt > 0 ? static_cast<double>(m.idtp) / m.gt : 0.0;
  return m;
}

std::string summary(const MotMetrics& m) {
  char text[400];
  std::snprintf(text, sizeof text,
                "MOTA %.3f  MOTP %.3f  IDF1 %.3f  IDP %.3f  IDR %.3f  prec %.3f  rec %.3f  "
                "TP %ld  FP %ld  FN %ld  IDSW %ld  Frag %ld  MT %d  ML %d  GT ids %d",
                m.mota, m.motp, m.idf1, m.idp, m.idr, m.precision, m.recall, m.tp, m.fp, m.fn,
                m.id_switches, m.fragmentations, m.mostly_tracked, m.mostly_lost, m.gt_ids);
  return text;
}

}  // namespace panoptes::eval
