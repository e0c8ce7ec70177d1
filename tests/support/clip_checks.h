#pragma once
/// \file
/// End-to-end checks on the real EuRoC clip (../shared/data/euroc_MH_01_easy_clip) shared by the
/// VIO tests: run the pipeline, require every frame read, most of them estimated, no reset, and an
/// SE3 ATE (50 ms association, as issue 4's table) below a bound.

#include <string>

#include "dlvins/pipeline/runner.h"

namespace dlvins::testing {

/// A run's options as `dlvins run --frontend F --mode M` composes them from configs/ (EuRoC
/// dataset file), with the checkpoints looked for in ../shared/models and no solver time cap (a
/// capped solve depends on the machine's load; tests must not).
pipeline::RunOptions shippedOptions(const std::string& frontend, const std::string& mode);

/// Runs `options` (without the solver time cap) on the clip, checks frames, poses, resets and
/// ATE < `max_ate_m`, records the ATE as a test property and returns it. Call after
/// DLVINS_REQUIRE_SHARED().
double expectClipTracked(pipeline::RunOptions options, double max_ate_m);

/// `expectClipTracked(shippedOptions(frontend, mode), max_ate_m)`, printing the ATE.
double expectShippedClipTracked(const std::string& frontend, const std::string& mode, double max_ate_m);

}  // namespace dlvins::testing
