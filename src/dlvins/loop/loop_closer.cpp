#include "dlvins/loop/loop_closer.h"

#include <algorithm>

#include "dlvins/config/option_registry.h"
#include "dlvins/loop/place_recognizer.h"
#include "dlvins/loop/pose_graph/four_dof_factor.h"
#include "dlvins/loop/visual_loop_closer.h"

namespace dlvins::loop {

void describeOptions(config::OptionScope& s, LoopOptions& o) {
  s.add("name", o.name, "loop closer (registry name, --loop; see --list-parts), none = odometry only");
  s.add("min_distance_m", o.min_distance_m,
        "a marginalized keyframe enters the loop database this far from the last one that did [m]")
      .atLeast(0.0);
  s.add("exclude_recent", o.exclude_recent, "the newest database keyframes left out of retrieval").atLeast(1);
  s.add("corners", o.corners, "GFTT corners with BRIEF per loop keyframe (retrieval words and matching)").atLeast(10);
  s.add("max_candidates", o.max_candidates, "retrieved candidates verified per query keyframe, best first").atLeast(1);
  s.add("vocabulary", o.vocabulary, "bow: vocabulary file (dlvins vocab train); empty = the default in the model roots");
  s.add("min_score", o.min_score, "bow: smallest BoW L1 score of a candidate").atLeast(0.0).atMost(1.0);
  s.add("dinov2", o.dinov2, "anyloc: DINOv2 ViT-S/14 checkpoint (official layout); empty = the catalog's file");
  s.add("vlad", o.vlad, "anyloc: VLAD centres (dlvins vocab train --vlad); empty = the default in the model roots");
  s.add("tau_sim", o.tau_sim, "anyloc: smallest VLAD cosine similarity of a candidate").atLeast(-1.0).atMost(1.0);
  s.nested("anyloc", o.anyloc);
  s.add("models_dir", o.models_dir, "searched first for the vocabulary, DINOv2 and the VLAD centres");
  s.nested("brief", o.brief);
  s.nested("verify", o.verify);
  s.nested("pose_graph", o.pose_graph);
  s.internal("synchronous", "set from --sequential");
}

Registry<LoopCloserFactory>& loopCloserRegistry() {
  static Registry<LoopCloserFactory> r("loop closer", "loop.name", [](Registry<LoopCloserFactory>& reg) {
    reg.add(
        "none", [](const io::Rig&, const LoopOptions&) { return std::unique_ptr<LoopCloser>(); }, "odometry only");
    reg.add(
        "bow",
        [](const io::Rig& rig, const LoopOptions& o) -> std::unique_ptr<LoopCloser> {
          return std::make_unique<VisualLoopCloser>("bow", rig, o, makeBowRecognizer(o));
        },
        "BoW over BRIEF (VINS-Fusion's), verification, 4-DoF pose graph");
    reg.add(
        "anyloc",
        [](const io::Rig& rig, const LoopOptions& o) -> std::unique_ptr<LoopCloser> {
          return std::make_unique<VisualLoopCloser>("anyloc", rig, o, makeVladRecognizer(o));
        },
        "DINOv2 ViT-S/14 + VLAD retrieval (AnyLoc), verification, 4-DoF pose graph");
  });
  return r;
}

std::vector<SE3> correctPath(const std::vector<KeyframeCorrection>& corrections, const std::vector<Timestamp>& stamps,
                             const std::vector<SE3>& poses) {
  if (corrections.empty()) return poses;
  std::vector<SE3> out;
  out.reserve(poses.size());
  for (std::size_t i = 0; i < poses.size() && i < stamps.size(); ++i) {
    const Timestamp t = stamps[i];
    const auto it = std::lower_bound(corrections.begin(), corrections.end(), t,
                                     [](const KeyframeCorrection& c, Timestamp v) { return c.t_ns < v; });
    SE3 C;
    if (it == corrections.begin()) {
      C = it->T_W_odom;
    } else if (it == corrections.end()) {
      C = corrections.back().T_W_odom;
    } else {
      const KeyframeCorrection& a = *(it - 1);
      const KeyframeCorrection& b = *it;
      if (a.segment != b.segment) {
        C = (t - a.t_ns <= b.t_ns - t ? a : b).T_W_odom;
      } else {
        const double s = b.t_ns > a.t_ns ? static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns) : 0.0;
        const double ya = yawOf(a.T_W_odom.rotation()), yb = yawOf(b.T_W_odom.rotation());
        const double yaw = ya + s * wrapAngle(yb - ya);
        C = SE3(rotationZ(yaw), (1.0 - s) * a.T_W_odom.translation() + s * b.T_W_odom.translation());
      }
    }
    out.push_back(C * poses[i]);
  }
  return out;
}

std::unique_ptr<LoopCloser> makeLoopCloser(const io::Rig& rig, const LoopOptions& options) {
  return loopCloserRegistry().get(options.name)(rig, options);
}

}  // namespace dlvins::loop
