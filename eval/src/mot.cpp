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

// HOTA over the frames' considered ground truth and results (TrackEval's
// hota.py, step for step).
void addHota(const std::vector<std::pair<std::vector<const MotEntry*>, std::vector<const MotEntry*>>>& frames,
             MotMetrics& m) {
  std::map<long, int> gi, ti;
  for (const auto& [g, r] : frames) {
    for (const MotEntry* e : g) gi.emplace(e->id, static_cast<int>(gi.size()));
    for (const MotEntry* e : r) ti.emplace(e->id, static_cast<int>(ti.size()));
  }
  const int ng = static_cast<int>(gi.size()), nt = static_cast<int>(ti.size());
  if (ng == 0 || nt == 0) {
    m.loca = 1;
    return;
  }
  auto at = [nt](int g, int t) { return static_cast<std::size_t>(g) * static_cast<std::size_t>(nt) + static_cast<std::size_t>(t); };
  std::vector<double> potential(static_cast<std::size_t>(ng) * static_cast<std::size_t>(nt), 0.0);
  std::vector<double> gt_count(static_cast<std::size_t>(ng), 0.0), tr_count(static_cast<std::size_t>(nt), 0.0);
  constexpr double kEps = 2.220446049250313e-16;  // numpy's float eps, as TrackEval
  std::vector<std::vector<double>> similarity(frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const auto& [g, r] = frames[f];
    auto& s = similarity[f];
    s.assign(g.size() * r.size(), 0.0);
    std::vector<double> rows(g.size(), 0.0), cols(r.size(), 0.0);
    for (std::size_t i = 0; i < g.size(); ++i)
      for (std::size_t j = 0; j < r.size(); ++j) {
        s[i * r.size() + j] = iou(g[i]->box, r[j]->box);
        rows[i] += s[i * r.size() + j];
        cols[j] += s[i * r.size() + j];
      }
    for (std::size_t i = 0; i < g.size(); ++i)
      for (std::size_t j = 0; j < r.size(); ++j) {
        const double denom = rows[i] + cols[j] - s[i * r.size() + j];
        if (denom > kEps) potential[at(gi[g[i]->id], ti[r[j]->id])] += s[i * r.size() + j] / denom;
      }
    for (const MotEntry* e : g) gt_count[static_cast<std::size_t>(gi[e->id])] += 1;
    for (const MotEntry* e : r) tr_count[static_cast<std::size_t>(ti[e->id])] += 1;
  }
  std::vector<double> global(potential.size(), 0.0);
  for (int a = 0; a < ng; ++a)
    for (int b = 0; b < nt; ++b) {
      const double d = gt_count[static_cast<std::size_t>(a)] + tr_count[static_cast<std::size_t>(b)] - potential[at(a, b)];
      global[at(a, b)] = d > 0 ? potential[at(a, b)] / d : 0.0;
    }
  constexpr int kAlphas = 19;
  std::vector<double> tp(kAlphas, 0), fn(kAlphas, 0), fp(kAlphas, 0), loc(kAlphas, 0);
  std::vector<std::vector<double>> matches(kAlphas, std::vector<double>(potential.size(), 0.0));
  AssignmentScratch scratch;
  std::vector<int> assignment;
  std::vector<double> cost;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const auto& [g, r] = frames[f];
    if (g.empty() || r.empty()) {
      for (int k = 0; k < kAlphas; ++k) {
        fp[static_cast<std::size_t>(k)] += static_cast<double>(r.size());
        fn[static_cast<std::size_t>(k)] += static_cast<double>(g.size());
      }
      continue;
    }
    const auto& s = similarity[f];
    cost.assign(s.size(), 0.0);
    for (std::size_t i = 0; i < g.size(); ++i)
      for (std::size_t j = 0; j < r.size(); ++j)
        cost[i * r.size() + j] = -global[at(gi[g[i]->id], ti[r[j]->id])] * s[i * r.size() + j];
    solveAssignment(cost, static_cast<int>(g.size()), static_cast<int>(r.size()), &scratch, &assignment);
    for (int k = 0; k < kAlphas; ++k) {
      const double alpha = 0.05 * (k + 1);
      double n = 0;
      for (std::size_t i = 0; i < g.size(); ++i) {
        const int j = assignment[i];
        if (j < 0) continue;
        const double sim = s[i * r.size() + static_cast<std::size_t>(j)];
        if (sim < alpha - kEps) continue;
        n += 1;
        loc[static_cast<std::size_t>(k)] += sim;
        matches[static_cast<std::size_t>(k)][at(gi[g[i]->id], ti[r[static_cast<std::size_t>(j)]->id])] += 1;
      }
      tp[static_cast<std::size_t>(k)] += n;
      fn[static_cast<std::size_t>(k)] += static_cast<double>(g.size()) - n;
      fp[static_cast<std::size_t>(k)] += static_cast<double>(r.size()) - n;
    }
  }
  double hota = 0, deta = 0, assa = 0, loca = 0;
  for (int k = 0; k < kAlphas; ++k) {
    const auto& mc = matches[static_cast<std::size_t>(k)];
    double ass = 0;
    for (int a = 0; a < ng; ++a)
      for (int b = 0; b < nt; ++b) {
        const double c = mc[at(a, b)];
        if (c == 0) continue;
        ass += c * c / std::max(1.0, gt_count[static_cast<std::size_t>(a)] + tr_count[static_cast<std::size_t>(b)] - c);
      }
    const double t = tp[static_cast<std::size_t>(k)];
    const double ass_a = ass / std::max(1.0, t);
    const double det_a = t / std::max(1.0, t + fn[static_cast<std::size_t>(k)] + fp[static_cast<std::size_t>(k)]);
    hota += std::sqrt(det_a * ass_a);
    deta += det_a;
    assa += ass_a;
    loca += std::max(1e-10, loc[static_cast<std::size_t>(k)]) / std::max(1e-10, t);
  }
  m.hota = hota / kAlphas;
  m.deta = deta / kAlphas;
  m.assa = assa / kAlphas;
  m.loca = loca / kAlphas;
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
  std::vector<std::pair<std::vector<const MotEntry*>, std::vector<const MotEntry*>>> considered;  // for HOTA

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
    }
    // Identity counts every pair that overlaps enough in a frame, not only
    // the frame's CLEAR matches (TrackEval's Identity metric does so).
    for (const MotEntry* g : f.gt)
      for (const MotEntry* r : results_kept)
        if (iou(g->box, r->box) >= options.iou_threshold - 1e-12) ++pair_frames[{g->id, r->id}];
    for (const MotEntry* g : f.gt) {
      ++gt_frames[g->id];
      const bool tracked = this_frame.count(g->id) != 0;
      auto w = was_tracked.find(g->id);
      if (tracked && w != was_tracked.end() && !w->second && gt_tracked[g->id] > 1) ++m.fragmentations;
      was_tracked[g->id] = tracked;
    }
    for (const MotEntry* r : results_kept) ++result_boxes[r->id];
    considered.emplace_back(f.gt, results_kept);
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

  // Identity: one-to-one gt id <-> result id maximising the frames in which
  // they overlap (IoU >= threshold).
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
  addHota(considered, m);
  return m;
}

std::string summary(const MotMetrics& m) {
  char text[400];
  std::snprintf(text, sizeof text,
                "MOTA %.3f  MOTP %.3f  IDF1 %.3f  HOTA %.3f (DetA %.3f AssA %.3f)  IDP %.3f  IDR %.3f  prec %.3f  "
                "rec %.3f  TP %ld  FP %ld  FN %ld  IDSW %ld  Frag %ld  MT %d  ML %d  GT ids %d",
                m.mota, m.motp, m.idf1, m.hota, m.deta, m.assa, m.idp, m.idr, m.precision, m.recall, m.tp, m.fp,
                m.fn, m.id_switches, m.fragmentations, m.mostly_tracked, m.mostly_lost, m.gt_ids);
  return text;
}

}  // namespace panoptes::eval
