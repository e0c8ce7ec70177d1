// The learned front-ends (LK and matching) end to end on the real EuRoC clip (MH_01_easy, 400 stereo frames at
// 752x480), composed as `dlvins run --frontend NAME [--set mode=mono]` composes them: no estimator
// reset, most frames with a pose, and an ATE (SE(3)-aligned, 50 ms association) that a working VIO
// reaches easily here (the GFTT front-end reaches ~0.005 m stereo / ~0.01 m mono, VINS-Fusion 0.006 m).

#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dlvins/pipeline/runner.h"
#include "support/clip_checks.h"
#include "support/test_paths.h"

namespace dlvins::pipeline {
namespace {

namespace t = dlvins::testing;

void runClip(const std::string& frontend, const std::string& mode) {
  DLVINS_REQUIRE_SHARED();
  t::expectShippedClipTracked(frontend, mode, 0.03);
}

TEST(LearnedVio, AlikedLkStereo) { runClip("aliked_lk", "stereo"); }
TEST(LearnedVio, AlikedLkMono) { runClip("aliked_lk", "mono"); }
TEST(LearnedVio, XfeatLkMono) { runClip("xfeat_lk", "mono"); }

// The matching front-ends (xfeat_lk reaches ~0.005 m stereo and mono); lg is LighterGlue from the
// shipped weights (the first 3 of its 6 trained layers).
TEST(MatchingVio, XfeatNnStereo) { runClip("xfeat_nn", "stereo"); }
TEST(MatchingVio, XfeatNnMono) { runClip("xfeat_nn", "mono"); }
TEST(MatchingVio, XfeatLgStereo) { runClip("xfeat_lg", "stereo"); }
TEST(MatchingVio, XfeatLgMono) { runClip("xfeat_lg", "mono"); }

}  // namespace
}  // namespace dlvins::pipeline
