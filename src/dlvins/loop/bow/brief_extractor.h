#pragma once
/// \file
/// BRIEF (Calonder et al., ECCV 2010): 256 intensity comparisons between pixel pairs of a smoothed
/// patch around a point, as VINS-Fusion's loop closure uses them, with a test pattern of our own.
///
/// The pattern: 256 pairs (p, q) of integer offsets from the centre, each coordinate drawn from a
/// Gaussian of sigma patch_size / 5 (BRIEF's "G II" layout), samples outside the patch
/// [-r, r]^2 (r = patch_size / 2, rounded down) drawn again and pairs with p == q rejected; the
/// random numbers come from our SplitMix64 generator with the fixed seed kBriefPatternSeed and a
/// Box-Muller transform, so the pattern depends on patch_size only and is the same on every
/// machine. Bit j is 1 when smoothed(centre + p_j) < smoothed(centre + q_j).
///
/// The image is smoothed first with a Gaussian of smoothing_sigma (kernel radius ceil(3 sigma)).
/// A point is described only when its patch and the smoothing kernel around it lie inside the
/// image (margin() pixels from every border), so a descriptor depends only on real pixels near
/// the point: the same content shifted by whole pixels gives the same bits.

#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/image.h"
#include "dlvins/loop/bow/brief_descriptor.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::loop {

/// Seed of the BRIEF test pattern (SplitMix64); changing it invalidates every vocabulary.
inline constexpr std::uint64_t kBriefPatternSeed = 0x6272696566323536ULL;  // "brief256"

/// Keys `loop.brief.*`. A vocabulary is only meaningful for the pattern and smoothing it was
/// trained with: keep patch_size and smoothing_sigma at their defaults with the default vocabulary.
struct BriefOptions {
  /// Side of the square patch holding the test points [px]; odd, so that the patch is centred.
  int patch_size = 49;
  /// Gaussian smoothing of the image before the comparisons, sigma [px] (0 = none).
  double smoothing_sigma = 2.0;
  /// detectAndCompute: minimum spacing of GFTT corners (OpenCV's minDistance) [px].
  double corner_min_distance_px = 10.0;
  /// detectAndCompute: GFTT quality level, relative to the strongest corner [-].
  double corner_quality = 0.01;
  /// detectAndCompute: GFTT structure-tensor window [px].
  int corner_block_size = 3;
};
void describeOptions(config::OptionScope& scope, BriefOptions& options);

class BriefExtractor {
 public:
  /// InputError naming the option (loop.brief.*) when it is out of range.
  explicit BriefExtractor(BriefOptions options = {});

  /// Descriptors of `image` (8-bit grey) at the pixel positions `px` ((0,0) = centre of the
  /// top-left pixel; positions are rounded to the nearest pixel). Points closer than margin() to
  /// a border (or not finite) get valid[k] = false and a zero descriptor. Thread-safe (the
  /// smoothed image is a per-thread buffer, reused between calls). InputError (field "image")
  /// when the image is not single-channel.
  void compute(const Image8U& image, const std::vector<Eigen::Vector2d>& px, std::vector<BriefDescriptor>& out,
               std::vector<bool>& valid) const;

  /// GFTT (Shi-Tomasi) corners of the image, strongest first, at most `max_corners`, at least
  /// corner_min_distance_px apart and at least margin() from the borders, with their descriptors.
  void detectAndCompute(const Image8U& image, int max_corners, std::vector<Eigen::Vector2d>& px,
                        std::vector<BriefDescriptor>& out) const;

  /// Distance from the border a point needs to be described: patch_size / 2 + the smoothing
  /// kernel radius [px].
  int margin() const { return margin_; }
  /// The 256 test pairs (offsets from the centre, x then y) [px].
  const std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>>& pattern() const { return pattern_; }
  const BriefOptions& options() const { return options_; }

 private:
  BriefOptions options_;
  int kernel_radius_ = 0;
  int margin_ = 0;
  std::vector<std::pair<Eigen::Vector2i, Eigen::Vector2i>> pattern_;
};

}  // namespace dlvins::loop
