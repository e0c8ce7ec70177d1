#pragma once
/// \file
/// The loop-closer seam: keyframes leave the estimator (its KeyframeEvents, with the keyframe's
/// images), a loop closer chosen by name (`loop.name`, `--loop`; built-in: none) consumes them on
/// a thread of its own, and its drift correction T_W_odom flows back into the estimator, whose
/// published states then carry T_W_B = T_W_odom * T_odom_B (the loop-closed trajectory, loop.tum).
/// Place recognition, verification and the pose graph (BoW, AnyLoc) plug in here.

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dlvins/core/image.h"
#include "dlvins/core/registry.h"
#include "dlvins/core/timing.h"
#include "dlvins/dnn/dinov2.h"
#include "dlvins/estimator/estimator_events.h"
#include "dlvins/io/source.h"
#include "dlvins/loop/bow/brief_extractor.h"
#include "dlvins/loop/pose_graph/pose_graph.h"
#include "dlvins/loop/verification.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::loop {

struct LoopOptions {
  std::string name = "none";  ///< registry name of the loop closer (--loop); none = odometry only
  // Keyframe database.
  double min_distance_m = 0.05;  ///< a keyframe enters the database this far from the last one that did [m]
  int exclude_recent = 50;       ///< the newest database keyframes not retrieved (they are odometry's business)
  int corners = 500;             ///< GFTT corners per keyframe with BRIEF descriptors (query and matching)
  int max_candidates = 3;        ///< retrieved candidates verified per query, best first
  // Retrieval.
  std::string vocabulary;        ///< bow: vocabulary file ("" = brief_k10l5.voc found in the model roots)
  double min_score = 0.015;      ///< bow: smallest L1 score of a candidate
  std::string dinov2;            ///< anyloc: DINOv2 ViT-S/14 checkpoint ("" = the catalog's, in the model roots)
  std::string vlad;              ///< anyloc: VLAD centres file ("" = the default, in the model roots)
  double tau_sim = 0.60;         ///< anyloc: smallest cosine similarity of a candidate
  dnn::Dinov2Options anyloc;     ///< loop.anyloc.*: DINOv2 input width, layer, facet, threads
  std::string models_dir;        ///< searched first for the vocabulary and the networks
  BriefOptions brief;            ///< loop.brief.*: BRIEF and its GFTT corners (the default vocabulary assumes the defaults)
  VerificationOptions verify;    ///< loop.verify.*
  PoseGraphOptions pose_graph;   ///< loop.pose_graph.*
  /// Run the pose graph on the loop thread after each loop (deterministic; from --sequential),
  /// else on a thread of its own.
  bool synchronous = false;
};
void describeOptions(config::OptionScope& scope, LoopOptions& options);

/// A keyframe as the loop closer sees it.
struct Keyframe {
  estimator::KeyframeEvent event;
  /// The keyframe's images, one per camera of the run (decoded on access; empty when the
  /// pipeline no longer had them).
  std::vector<LazyImage> images;
};

/// One row of loops.csv: a query keyframe and one candidate it was verified against.
struct LoopRecord {
  Timestamp t_query_ns = 0;
  Timestamp t_candidate_ns = 0;
  double similarity = 0.0;  ///< the retrieval score (BoW L1 score, or VLAD cosine)
  int matches = 0;
  int inliers_f = 0;
  int inliers_pnp = 0;
  bool accepted = false;  ///< verified and kept by the pose graph
  std::string reason;     ///< accepted, or why not
  bool verified = false;  ///< passed geometric verification: T_candidate_query holds its measurement
  SE3 T_candidate_query;  ///< the query body in the candidate body frame, from PnP
  double sigma_t_m = 0.0;      ///< the loop edge's translation sigma in the graph, sqrt(trace / 3) [m] (when verified)
  double sigma_yaw_rad = 0.0;  ///< its yaw sigma [rad]
};

/// A keyframe's correction by the final pose graph: T_W_odom = T_W_B (graph) * T_odom_B^-1, 4 DoF.
struct KeyframeCorrection {
  Timestamp t_ns = 0;
  std::size_t segment = 0;  ///< odometry segment (an estimator reset starts a new one)
  SE3 T_W_odom;
};

/// What a loop closer did, for loops.csv and summary.json.
struct LoopReport {
  std::vector<LoopRecord> records;
  std::size_t keyframes = 0;         ///< keyframes in the database
  std::size_t queries = 0;           ///< keyframes that were queried (the database had old enough ones)
  std::size_t verified = 0;          ///< candidates that passed geometric verification
  std::size_t accepted = 0;          ///< loop edges the pose graph kept
  std::size_t rejected_by_graph = 0; ///< verified loop edges the pose graph's consistency check switched off
  std::size_t optimizations = 0;     ///< pose-graph solves
  std::size_t learned_descriptors = 0;  ///< database keyframes verified with the front-end's descriptors
  std::size_t brief_descriptors = 0;    ///< database keyframes verified with BRIEF (LK front-ends)
  std::string stopped;               ///< why loop closure stopped mid-run ("" = it did not)
  std::map<std::string, TimingStats> timing;  ///< loop stages [ms]
};

class LoopCloser {
 public:
  virtual ~LoopCloser() = default;
  virtual std::string name() const = 0;
  /// Every keyframe event in order (Entered, then Marginalized or Discarded), on the loop thread.
  virtual void add(const Keyframe& keyframe) = 0;
  /// The drift correction T_W_odom after the last add, once a loop has closed.
  virtual std::optional<SE3> drift() const = 0;
  /// The input has ended (every keyframe was added): a final optimization may run here.
  virtual void finish() {}
  /// What it did (after finish()).
  virtual LoopReport report() const { return {}; }
  /// The final graph's correction of every keyframe it holds, in time order (after finish(); empty
  /// when it has none): the whole path as the final graph sees it, as VINS-Fusion rewrites it.
  virtual std::vector<KeyframeCorrection> corrections() const { return {}; }
};

/// The odometry path corrected by the final graph (loop_final.tum): each pose T_odom_B at time t gets
/// the correction of the keyframes around t, interpolated in time (yaw and translation linearly),
/// that of the nearest keyframe where the two lie in different segments, the first's before the
/// first keyframe and the last's after the last. `poses` is left as it is when `corrections` is empty.
std::vector<SE3> correctPath(const std::vector<KeyframeCorrection>& corrections, const std::vector<Timestamp>& stamps,
                             const std::vector<SE3>& poses);

using LoopCloserFactory = std::function<std::unique_ptr<LoopCloser>(const io::Rig&, const LoopOptions&)>;
/// Loop closers by name; built-in: none (no loop closer), bow, anyloc.
Registry<LoopCloserFactory>& loopCloserRegistry();
/// The loop closer `options.name`, or nullptr for "none".
std::unique_ptr<LoopCloser> makeLoopCloser(const io::Rig& rig, const LoopOptions& options);

}  // namespace dlvins::loop
