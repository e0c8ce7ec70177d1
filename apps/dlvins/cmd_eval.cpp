// dlvins eval ate | rpe | loops
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/error.h"
#include "dlvins/eval/rpe.h"
#include "dlvins/io/text_table.h"

namespace dlvins::app {
namespace {

struct AteArgs {
  CompareArgs compare;
  std::string est;
  std::string json;
  bool samples = false;
  bool keep_exit_zero = false;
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
  // A failed run is not a result a script should take for one (3: evaluated, and it failed).
  if (r.failed && !a.keep_exit_zero) throw ExitStatus{3};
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

struct LoopsArgs {
  CompareArgs compare;
  std::string loops;
  std::string json;
  double max_distance_m = 2.0;
  double max_angle_deg = 30.0;
  double max_error_m = 0.3;
  double max_error_deg = 5.0;
};

/// Checks the loops of a loops.csv against ground truth. A verified loop (its edge T_candidate_query
/// in the columns after `reason`) is true when the edge agrees with the ground truth's relative
/// pose within max_error_m / max_error_deg; a candidate is a revisit when the two keyframes were
/// within max_distance_m and max_angle_deg (to count the revisits that were missed).
void runLoops(const LoopsArgs& a) {
  const io::Trajectory gt = readGroundTruth(a.compare);
  const io::TextTable table = io::readTextTable(a.loops, io::Delimiter::Comma);
  const Timestamp tolerance = fromSeconds(a.compare.max_diff_s);
  const auto poseAt = [&](Timestamp t, const io::TextRow& row, std::string_view field) {
    const auto it = std::lower_bound(gt.stamps.begin(), gt.stamps.end(), t);
    std::size_t k = static_cast<std::size_t>(it - gt.stamps.begin());
    if (k == gt.stamps.size() || (k > 0 && t - gt.stamps[k - 1] < gt.stamps[k] - t)) --k;
    if (gt.stamps.empty() || std::abs(gt.stamps[k] - t) > tolerance)
      throw InputError(fmt::format("no ground-truth pose within {} s (--max-diff)", a.compare.max_diff_s),
                       table.at(row, field));
    return gt.poses[k];
  };
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  int candidates = 0, accepted = 0, accepted_true = 0, verified = 0, verified_true = 0, rejected_revisits = 0;
  double worst_accepted_m = 0.0;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : table.rows) {
    if (row.line == 1 && !row.fields.empty() && row.fields[0] == "t_query_ns") continue;  // the header
    table.requireColumns(row, 8, "t_query_ns,t_candidate_ns,similarity,matches,inliers_f,inliers_pnp,accepted,reason");
    const Timestamp tq = table.nanoseconds(row, 0, "t_query_ns"), tc = table.nanoseconds(row, 1, "t_candidate_ns");
    const double flag = table.number(row, 6, "accepted");
    if (flag != 0.0 && flag != 1.0) throw InputError("must be 0 or 1", table.at(row, "accepted"));
    const SE3 q = poseAt(tq, row, "t_query_ns"), c = poseAt(tc, row, "t_candidate_ns");
    const SE3 T_c_q = c.inverse() * q;
    const bool revisit = T_c_q.translation().norm() <= a.max_distance_m &&
                         c.quaternion().angularDistance(q.quaternion()) * kDeg <= a.max_angle_deg;
    nlohmann::json j{{"t_query_ns", tq},   {"t_candidate_ns", tc},
                     {"accepted", flag == 1.0}, {"revisit", revisit},
                     {"distance_m", T_c_q.translation().norm()}, {"reason", row.fields[7]}};
    ++candidates;
    const bool has_edge = row.fields.size() >= 15 && !row.fields[8].empty();
    if (has_edge) {
      static constexpr const char* kFields[] = {"tx_m", "ty_m", "tz_m", "qw", "qx", "qy", "qz"};
      double v[7];
      for (std::size_t k = 0; k < 7; ++k) v[k] = table.number(row, 8 + k, kFields[k]);
      const SE3 edge(Eigen::Quaterniond(v[3], v[4], v[5], v[6]), Eigen::Vector3d(v[0], v[1], v[2]));
      const double error_m = (edge.translation() - T_c_q.translation()).norm();
      const double error_deg = edge.quaternion().angularDistance(T_c_q.quaternion()) * kDeg;
      const bool correct = error_m <= a.max_error_m && error_deg <= a.max_error_deg;
      ++verified;
      verified_true += correct ? 1 : 0;
      if (flag == 1.0) {
        ++accepted;
        accepted_true += correct ? 1 : 0;
        worst_accepted_m = std::max(worst_accepted_m, error_m);
      }
      j["edge_error_m"] = error_m;
      j["edge_error_deg"] = error_deg;
      j["true_loop"] = correct;
    } else if (flag == 1.0) {
      throw InputError("an accepted loop without its edge (tx_m..qz columns)", table.at(row, "tx_m"));
    } else if (revisit) {
      ++rejected_revisits;
    }
    rows.push_back(j);
  }
  fmt::print("loops: {} candidates | verified {} (true {}) | accepted {} (true {}, false {}; worst edge error {:.3f} m) "
             "| unverified revisits {} | true loop: edge within {} m and {} deg of the ground truth\n",
             candidates, verified, verified_true, accepted, accepted_true, accepted - accepted_true, worst_accepted_m,
             rejected_revisits, a.max_error_m, a.max_error_deg);
  if (!a.json.empty()) {
    nlohmann::json j;
    j["candidates"] = candidates;
    j["verified"] = verified;
    j["verified_true"] = verified_true;
    j["accepted"] = accepted;
    j["accepted_true"] = accepted_true;
    j["accepted_false"] = accepted - accepted_true;
    j["unverified_revisits"] = rejected_revisits;
    j["worst_accepted_edge_error_m"] = worst_accepted_m;
    j["loops"] = rows;
    j["gt"] = a.compare.gt;
    j["loops_file"] = a.loops;
    writeJson(j, a.json);
  }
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
      "non-finite, or the RMSE exceeds 5% of the ground-truth path length over the associated span; then the "
      "exit status is 3 (unless --keep-exit-zero).");
  addCompareOptions(*ate, ate_args->compare, "se3");
  ate->add_option("--est", ate_args->est, "estimated trajectory file")->required();
  ate->add_option("--json", ate_args->json,
                  "write the result as JSON (pairs, rmse, mean, median, std, min, max, sse, scale, gt_length_m, "
                  "failed, failure_reason, alignment)");
  ate->add_flag("--samples", ate_args->samples, "include per-pose stamps and errors in the JSON");
  ate->add_flag("--keep-exit-zero", ate_args->keep_exit_zero,
                "exit 0 also when the result is FAILED (default: exit 3), for scripts that read --json");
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

  auto loops_args = std::make_shared<LoopsArgs>();
  loops_args->compare.max_diff_s = 0.05;
  CLI::App* loops = eval->add_subcommand(
      "loops", "Classify the loops of a run's loops.csv by ground truth: true revisits vs false loops, accepted or not");
  loops->add_option("--gt", loops_args->compare.gt, "ground-truth trajectory (any format eval reads)")->required();
  loops->add_option("--gt-format", loops_args->compare.gt_format, "format of --gt (default: detected)");
  loops->add_option("--loops", loops_args->loops, "loops.csv of a run with --loop")->required();
  loops->add_option("--max-diff", loops_args->compare.max_diff_s, "largest stamp difference to a ground-truth pose [s]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  loops->add_option("--max-error", loops_args->max_error_m,
                    "a true loop: its edge's translation within this of the ground truth's [m]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  loops->add_option("--max-error-deg", loops_args->max_error_deg,
                    "a true loop: its edge's rotation within this of the ground truth's [deg]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  loops->add_option("--max-distance", loops_args->max_distance_m,
                    "a revisit (to count the missed ones): keyframes this close [m]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  loops->add_option("--max-angle", loops_args->max_angle_deg, "a revisit: orientations this close [deg]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  loops->add_option("--json", loops_args->json, "write the counts and every loop as JSON");
  loops->callback([loops_args] { runLoops(*loops_args); });
}

}  // namespace dlvins::app
