#pragma once
/// \file
/// MAGSAC++ essential-matrix verification (OpenCV's USAC with the MAGSAC++ score and sigma
/// consensus) of the bearings of two views, then a hard epipolar gate.
///
/// The essential matrix is fitted on normalized coordinates (x / z, identity K) with the
/// threshold threshold_px / kVirtualFocalPx. A pair is an inlier when its symmetric epipolar
/// distance is at most threshold_px: the larger of the distance of b from the epipolar line of a
/// (in view b) and of a from the line of b (in view a), each in pixels of the virtual focal plane
/// (kVirtualFocalPx). The RNG seed is fixed (UsacParams::randomGeneratorState, single-threaded
/// USAC), so the flags are a function of the input alone.

#include "dlvins/frontend/verifier.h"

namespace dlvins::frontend {

class MagsacVerifier final : public Verifier {
 public:
  explicit MagsacVerifier(const VerifierOptions& options);
  std::string name() const override { return "magsac"; }
  /// Empty (caller keeps every pair) when a and b differ in size, hold fewer than min_points
  /// pairs, or OpenCV finds no finite model; otherwise the model's verdict, even when it keeps
  /// few pairs (an almost-all-outlier frame is not let through unverified).
  std::vector<bool> inliers(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) override;

  /// Seed of USAC's random generator (any fixed value makes runs repeatable).
  static constexpr int kSeed = 0;
  /// USAC's iteration cap (UsacParams' default); the confidence stops it far earlier at the usual
  /// outlier shares (25 iterations at 30 % outliers, 0.99).
  static constexpr int kMaxIterations = 5000;

 private:
  VerifierOptions options_;
};

}  // namespace dlvins::frontend
