// dlvins eval ate | rpe
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/error.h"
#include "dlvins/eval/rpe.h"

namespace dlvins::app {
namespace {

struct AteArgs {
  CompareArgs compare;
  std::string est;
  std::string json;
  bool samples = false;
};

struct RpeArgs {
  CompareArgs compare;
  std::string est;
  std::string json;
  double delta = 1.0;
  std::string unit = "f";
  bool all_pairs = false;
  bool pairs_from_reference = false;
};

void runAte(const AteArgs& a) {
  const io::Trajectory gt = readGroundTruth(a.compare);
  const io::Trajectory est = readEstimate(a.compare, a.est);
  const eval::AteOptions o = ateOptions(a.compare);
  const eval::AteResult r = eval::computeAte(gt, est, o);
  if (!a.json.empty()) {
    nlohmann::json j = ateJson(r, o, a.samples);
    j["gt"] = a.compare.gt;
    j["est"] = a.est;
    writeJson(j, a.json);
  }
  if (r.pairs == 0)
    throw InputError(fmt::format("no timestamps match the ground truth {} within {} s (offset {} s): the "
                                 "trajectories do not overlap in time",
                                 a.compare.gt, o.association.max_diff_s, o.association.offset_s),
                     {a.est, 0, "timestamp"});
  fmt::print("ATE ({}) rmse {:.6f} m | mean {:.6f} median {:.6f} std {:.6f} min {:.6f} max {:.6f} | pairs {} | "
             "scale {:.6f} | gt path {:.3f} m | {}\n",
             eval::alignModeName(o.align), r.stats.rmse, r.stats.mean, r.stats.median, r.stats.std, r.stats.min,
             r.stats.max, r.pairs, r.scale, r.gt_length_m, r.failed ? "FAILED: " + r.failure_reason : "ok");
}

void runRpe(const RpeArgs& a) {
  const io::Trajectory gt = readGroundTruth(a.compare);
  const io::Trajectory est = readEstimate(a.compare, a.est);
  const eval::AteOptions ao = ateOptions(a.compare);
  eval::RpeOptions o;
  o.delta = a.delta;
  o.unit = eval::parseDeltaUnit(a.unit);
  o.all_pairs = a.all_pairs;
  o.pairs_from_reference = a.pairs_from_reference;
  o.align = ao.align;
  o.association = ao.association;
  o.n_align = ao.n_align;
  const eval::RpeResult r = eval::computeRpe(gt, est, o);
  const auto stats_json = [](const eval::ErrorStats& s) {
    return nlohmann::json{{"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median}, {"std", s.std},
                          {"min", s.min},   {"max", s.max},   {"sse", s.sse}};
  };
  if (!a.json.empty()) {
    nlohmann::json j;
    j["poses"] = r.poses;
    j["pairs"] = r.id_pairs.size();
    j["delta"] = o.delta;
    j["delta_unit"] = eval::deltaUnitName(o.unit);
    j["all_pairs"] = o.all_pairs;
    j["align"] = eval::alignModeName(o.align);
    j["scale"] = r.scale;
    j["translation_m"] = stats_json(r.translation);
    j["rotation_deg"] = stats_json(r.rotation);
    j["gt"] = a.compare.gt;
    j["est"] = a.est;
    writeJson(j, a.json);
  }
  fmt::print("RPE (delta {} {}, {} pairs, align {}) trans rmse {:.6f} m mean {:.6f} median {:.6f} max {:.6f} | "
             "rot rmse {:.6f} deg mean {:.6f} median {:.6f} max {:.6f}\n",
             o.delta, eval::deltaUnitName(o.unit), r.id_pairs.size(), eval::alignModeName(o.align),
             r.translation.rmse, r.translation.mean, r.translation.median, r.translation.max, r.rotation.rmse,
             r.rotation.mean, r.rotation.median, r.rotation.max);
}

}  // namespace

void registerEval(CLI::App& app) {
  CLI::App* eval = app.add_subcommand("eval", "Evaluate an estimated trajectory against ground truth (evo's definitions)");
  eval->require_subcommand(1);

  auto ate_args = std::make_shared<AteArgs>();
  CLI::App* ate = eval->add_subcommand(
      "ate",
      "Absolute trajectory error: associate stamps (nearest within --max-diff, as evo), align (Umeyama), report "
      "position error statistics. A run is marked failed when fewer than 5 poses associate, an error is "
      "non-finite, or the RMSE exceeds 5% of the ground-truth path length over the associated span.");
  addCompareOptions(*ate, ate_args->compare, "se3");
  ate->add_option("--est", ate_args->est, "estimated trajectory file")->required();
  ate->add_option("--json", ate_args->json,
                  "write the result as JSON (pairs, rmse, mean, median, std, min, max, sse, scale, gt_length_m, "
                  "failed, failure_reason, alignment)");
  ate->add_flag("--samples", ate_args->samples, "include per-pose stamps and errors in the JSON");
  ate->callback([ate_args] { runAte(*ate_args); });

  auto rpe_args = std::make_shared<RpeArgs>();
  CLI::App* rpe = eval->add_subcommand(
      "rpe",
      "Relative pose error over pose pairs a delta apart: translation [m] and rotation angle [deg] of "
      "(Q_i^-1 Q_j)^-1 (P_i^-1 P_j), as evo_rpe.");
  addCompareOptions(*rpe, rpe_args->compare, "none");
  rpe->add_option("--est", rpe_args->est, "estimated trajectory file")->required();
  rpe->add_option("--delta", rpe_args->delta, "distance between the poses of a pair")->capture_default_str();
  rpe->add_option("--delta-unit", rpe_args->unit, "unit of --delta: f (frames), m (metres of path), s (seconds)")
      ->capture_default_str();
  rpe->add_flag("--all-pairs", rpe_args->all_pairs, "use every pair at distance delta, not consecutive pairs");
  rpe->add_flag("--pairs-from-reference", rpe_args->pairs_from_reference,
                "pick the pairs on the ground truth instead of the estimate");
  rpe->add_option("--json", rpe_args->json, "write the result as JSON");
  rpe->callback([rpe_args] { runRpe(*rpe_args); });
}

}  // namespace dlvins::app
