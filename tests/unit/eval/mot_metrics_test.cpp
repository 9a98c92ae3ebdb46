#include <sstream>

#include <gtest/gtest.h>

#include "panoptes/eval/mot.hpp"

namespace panoptes::eval {
namespace {

std::vector<MotEntry> parse(const std::string& text, bool gt) {
  std::istringstream in(text);
  auto r = readMot(in, gt);
  EXPECT_TRUE(r.ok()) << r.error().str();
  return r.ok() ? r.value() : std::vector<MotEntry>{};
}

// Two objects over four frames.
//   gt 1 at (0,0,10,10); gt 2 at (100,0,10,10); frames 1..4.
//   result 7 follows gt 1 (frame 1 shifted by 1 px: IoU 90/110);
//   result 8 follows gt 2 in frames 1-2, result 9 in frame 3 (a switch),
//   nothing on gt 2 in frame 4 (a miss); result 10 in frame 2 is far from
//   anything (a false positive).
// TP 7, FP 1, FN 1, IDSW 1 -> MOTA = 1 - 3/8 = 0.625.
// IDF1: best one-to-one ids 1<->7 (4 frames), 2<->8 (2 frames): IDTP 6,
// 8 gt and 8 result boxes, IDF1 = 12 / 16 = 0.75.
// MOTP = (6 + 90/110) / 7.
const char* kGt =
    "1,1,0,0,10,10,1,1,1\n2,1,0,0,10,10,1,1,1\n3,1,0,0,10,10,1,1,1\n4,1,0,0,10,10,1,1,1\n"
    "1,2,100,0,10,10,1,1,1\n2,2,100,0,10,10,1,1,1\n3,2,100,0,10,10,1,1,1\n4,2,100,0,10,10,1,1,1\n";
const char* kResult =
    "# frame,id,left,top,width,height,conf,x,y,z\n"
    "1,7,1,0,10,10,1,-1,-1,-1\n2,7,0,0,10,10,1,-1,-1,-1\n3,7,0,0,10,10,1,-1,-1,-1\n4,7,0,0,10,10,1,-1,-1,-1\n"
    "1,8,100,0,10,10,1,-1,-1,-1\n2,8,100,0,10,10,1,-1,-1,-1\n3,9,100,0,10,10,1,-1,-1,-1\n"
    "2,10,200,200,10,10,1,-1,-1,-1\n";

TEST(EvalMot, KnownValuesOnTinyFiles) {
  const auto m = evaluateMot(parse(kGt, true), parse(kResult, false));
  EXPECT_EQ(m.gt, 8);
  EXPECT_EQ(m.results, 8);
  EXPECT_EQ(m.tp, 7);
  EXPECT_EQ(m.fp, 1);
  EXPECT_EQ(m.fn, 1);
  EXPECT_EQ(m.id_switches, 1);
  EXPECT_DOUBLE_EQ(m.mota, 0.625);
  EXPECT_NEAR(m.motp, (6 + 90.0 / 110) / 7, 1e-12);
  EXPECT_EQ(m.idtp, 6);
  EXPECT_DOUBLE_EQ(m.idf1, 0.75);
  EXPECT_DOUBLE_EQ(m.precision, 7.0 / 8);
  EXPECT_DOUBLE_EQ(m.recall, 7.0 / 8);
  EXPECT_EQ(m.gt_ids, 2);
  EXPECT_EQ(m.mostly_tracked, 1);  // gt 1: 4/4; gt 2: 3/4 < 0.8
}

// HOTA, DetA, AssA and LocA of the files above as TrackEval 1.0 (its
// HOTA metric class on the same data) computes them.
TEST(EvalMot, HotaAsTrackEvalComputesIt) {
  const auto m = evaluateMot(parse(kGt, true), parse(kResult, false));
  EXPECT_NEAR(m.hota, 0.730369, 1e-6);
  EXPECT_NEAR(m.deta, 0.749708, 1e-6);
  EXPECT_NEAR(m.assa, 0.711842, 1e-6);
  EXPECT_NEAR(m.loca, 0.978127, 1e-6);
}

// IDF1 counts every overlapping pair of a frame, not only its CLEAR match:
// result 5 lies on gt 1 in both frames but loses frame 2's CLEAR match to
// result 6, which continues it (IoU 1 > 0.68); identity still pairs 1<->5
// over 2 frames (TrackEval: IDTP 2 of 2 gt and 3 result boxes, IDF1 0.8).
TEST(EvalMot, IdentityCountsEveryOverlap) {
  const auto m = evaluateMot(parse("1,1,0,0,10,10,1,1,1\n2,1,0,0,10,10,1,1,1\n", true),
                             parse("1,5,0,0,10,10,1\n2,5,0,1,10,9,1\n2,6,0,0,10,10,1\n", false));
  EXPECT_EQ(m.idtp, 2);
  EXPECT_NEAR(m.idf1, 0.8, 1e-12);
}

TEST(EvalMot, PerfectResultScoresOne) {
  const auto gt = parse(kGt, true);
  const auto m = evaluateMot(gt, gt);
  EXPECT_DOUBLE_EQ(m.mota, 1.0);
  EXPECT_DOUBLE_EQ(m.idf1, 1.0);
  EXPECT_DOUBLE_EQ(m.motp, 1.0);
  EXPECT_DOUBLE_EQ(m.hota, 1.0);
  EXPECT_EQ(m.id_switches, 0);
}

TEST(EvalMot, IouBelowHalfIsMissAndFalsePositive) {
  // IoU of (0,0,10,10) and (5,0,10,10) = 50/150 < 0.5.
  const auto m = evaluateMot(parse("1,1,0,0,10,10,1,1,1\n", true), parse("1,3,5,0,10,10,1\n", false));
  EXPECT_EQ(m.tp, 0);
  EXPECT_EQ(m.fp, 1);
  EXPECT_EQ(m.fn, 1);
  EXPECT_DOUBLE_EQ(m.mota, -1.0);
}

TEST(EvalMot, IgnoredGroundTruthCountsNeither) {
  // gt 2 is 10 % visible, gt 3 is marked conf 0: no misses for them, and
  // the result on gt 2 is dropped, not a false positive.
  const auto m = evaluateMot(parse("1,1,0,0,10,10,1,1,1\n1,2,50,0,10,10,1,1,0.1\n1,3,90,0,10,10,0,1,1\n", true),
                             parse("1,5,0,0,10,10,1\n1,6,50,0,10,10,1\n", false));
  EXPECT_EQ(m.gt, 1);
  EXPECT_EQ(m.results, 1);
  EXPECT_EQ(m.fp, 0);
  EXPECT_EQ(m.fn, 0);
  EXPECT_DOUBLE_EQ(m.mota, 1.0);
  // With the visibility threshold off, gt 2 counts and is found.
  MotOptions all;
  all.min_visibility = 0;
  const auto m2 = evaluateMot(parse("1,1,0,0,10,10,1,1,1\n1,2,50,0,10,10,1,1,0.1\n", true),
                              parse("1,5,0,0,10,10,1\n1,6,50,0,10,10,1\n", false), all);
  EXPECT_EQ(m2.gt, 2);
  EXPECT_EQ(m2.tp, 2);
}

TEST(EvalMot, ContinuingMatchIsKeptOverABetterOverlap) {
  // Frame 1: gt 1 matched to result 5 (IoU 0.67). Frame 2: result 6 sits
  // exactly on gt 1 but 5 still overlaps 0.67: MOTChallenge keeps 5 (no
  // switch) and counts 6 as a false positive.
  const auto m = evaluateMot(parse("1,1,0,0,10,10,1,1,1\n2,1,0,0,10,10,1,1,1\n", true),
                             parse("1,5,2,0,10,10,1\n2,5,2,0,10,10,1\n2,6,0,0,10,10,1\n", false));
  EXPECT_EQ(m.id_switches, 0);
  EXPECT_EQ(m.tp, 2);
  EXPECT_EQ(m.fp, 1);
}

TEST(EvalMot, SwitchBackCountsTwice) {
  // gt 1 matched to 5, then 6, then 5 again: two switches.
  const auto m = evaluateMot(parse("1,1,0,0,10,10,1,1,1\n2,1,0,0,10,10,1,1,1\n3,1,0,0,10,10,1,1,1\n", true),
                             parse("1,5,0,0,10,10,1\n2,6,0,0,10,10,1\n3,5,0,0,10,10,1\n", false));
  EXPECT_EQ(m.id_switches, 2);
  EXPECT_NEAR(m.mota, 1.0 - 2.0 / 3, 1e-12);
  EXPECT_NEAR(m.idf1, 2.0 * 2 / (2 * 2 + 1 + 1), 1e-12);
}

TEST(EvalMot, BadLineIsAnError) {
  std::istringstream in("1,1,0,0,10\n");
  EXPECT_FALSE(readMot(in, true).ok());
}

TEST(EvalMot, ResultLineRoundTrips) {
  std::istringstream in(motResultLine(3, 42, {10.5, 20.25, 30, 60}, 0.875) + "\n");
  auto entries = readMot(in, false);
  ASSERT_TRUE(entries.ok());
  ASSERT_EQ(entries->size(), 1u);
  EXPECT_EQ((*entries)[0].frame, 3);
  EXPECT_EQ((*entries)[0].id, 42);
  EXPECT_DOUBLE_EQ((*entries)[0].box.x, 10.5);
  EXPECT_DOUBLE_EQ((*entries)[0].box.height, 60);
  EXPECT_DOUBLE_EQ((*entries)[0].conf, 0.875);
}

}  // namespace
}  // namespace panoptes::eval
