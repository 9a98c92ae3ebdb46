#pragma once
// MOTChallenge files and the CLEAR-MOT and identity metrics over them.
//
// Matching per frame is as MOTChallenge (TrackEval) does it: Hungarian
// assignment on IoU, pairs with IoU < iou_threshold not matched, a pair
// that was matched in the previous frame preferred over any other. An
// identity switch is a ground-truth object matched to another result id
// than the last one it was matched to. IDF1 uses the global one-to-one
// matching of ground-truth ids to result ids that maximises the number of
// frames in which they overlap with IoU >= iou_threshold (Ristani et al.
// 2016, as TrackEval's Identity metric counts it).
//
// HOTA is computed as TrackEval's HOTA metric does (see MotMetrics::hota).
//
// Ignored ground truth: entries with conf (the "consider" flag) 0 or with
// visibility below min_visibility. They count neither as misses nor as
// objects, and results matched to them (IoU >= threshold, matched first,
// per frame) are dropped rather than counted as false positives.

#include <cstdint>
#include <istream>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/types.hpp>

#include "panoptes/common/expected.hpp"

namespace panoptes::eval {

// One line of a MOTChallenge file: gt.txt
//   frame, id, left, top, width, height, conf, class, visibility
// or a result file
//   frame, id, left, top, width, height, conf, x, y, z.
struct MotEntry {
  int frame = 0;  // 1-based
  long id = 0;
  cv::Rect2d box;
  double conf = 1;
  int object_class = 1;
  double visibility = 1;
};

// Reads a file's lines; blank lines and lines starting with '#' are skipped.
// gt=true reads columns 8 and 9 as class and visibility.
Expected<std::vector<MotEntry>> readMot(std::istream& in, bool gt);

// "frame,id,left,top,width,height,score,-1,-1,-1": one reported box.
std::string motResultLine(int frame, std::uint64_t id, const cv::Rect2d& box, double score);

struct MotOptions {
  double iou_threshold = 0.5;
  double min_visibility = 0.25;
};

struct MotMetrics {
  long gt = 0;           // ground-truth boxes considered
  long results = 0;      // result boxes considered (after dropping those on ignored gt)
  long tp = 0, fp = 0, fn = 0;
  long id_switches = 0;
  long fragmentations = 0;  // a tracked gt object becoming untracked and then tracked again
  long idtp = 0, idfp = 0, idfn = 0;
  int gt_ids = 0;
  int mostly_tracked = 0;   // gt ids matched in >= 80% of their frames
  int mostly_lost = 0;      // < 20%
  double mota = 0;       // 1 - (fn + fp + id_switches) / gt
  double motp = 0;       // mean IoU of the matches (1 = perfect)
  double idf1 = 0, idp = 0, idr = 0;
  double precision = 0, recall = 0;
  // HOTA (Luiten et al. 2021), as TrackEval computes it: the mean over the
  // IoU thresholds alpha = 0.05, 0.10, ..., 0.95 of sqrt(DetA * AssA), each
  // alpha with its own per-frame matching that maximises the global
  // alignment score times IoU. Same ignored ground truth as above.
  double hota = 0, deta = 0, assa = 0, loca = 0;
};

MotMetrics evaluateMot(const std::vector<MotEntry>& gt, const std::vector<MotEntry>& results,
                       const MotOptions& options = {});

// A table row: "MOTA 0.812  MOTP 0.790  IDF1 0.770 ..."
std::string summary(const MotMetrics& m);

}  // namespace panoptes::eval
