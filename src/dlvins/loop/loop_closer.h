#pragma once
/// \file
/// The loop-closer seam: keyframes leave the estimator (its KeyframeEvents, with the keyframe's
/// images), a loop closer chosen by name (`loop.name`, `--loop`; built-in: none) consumes them on
/// a thread of its own, and its drift correction T_W_odom flows back into the estimator, whose
/// published states then carry T_W_B = T_W_odom * T_odom_B (the loop-closed trajectory, loop.tum).
/// Place recognition, verification and the pose graph (BoW, AnyLoc) plug in here.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dlvins/core/image.h"
#include "dlvins/core/registry.h"
#include "dlvins/estimator/estimator_events.h"
#include "dlvins/io/source.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::loop {

struct LoopOptions {
  std::string name = "none";  ///< registry name of the loop closer (--loop); none = odometry only
};
void describeOptions(config::OptionScope& scope, LoopOptions& options);

/// A keyframe as the loop closer sees it.
struct Keyframe {
  estimator::KeyframeEvent event;
  /// The keyframe's images, one per camera of the run (decoded on access; empty when the
  /// pipeline no longer had them).
  std::vector<LazyImage> images;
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
};

using LoopCloserFactory = std::function<std::unique_ptr<LoopCloser>(const io::Rig&, const LoopOptions&)>;
/// Loop closers by name; built-in: none (no loop closer).
Registry<LoopCloserFactory>& loopCloserRegistry();
/// The loop closer `options.name`, or nullptr for "none".
std::unique_ptr<LoopCloser> makeLoopCloser(const io::Rig& rig, const LoopOptions& options);

}  // namespace dlvins::loop
