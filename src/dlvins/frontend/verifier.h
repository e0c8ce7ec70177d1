#pragma once
/// \file
/// Geometric verification of correspondences between two views of one camera (temporal tracks)
/// or of two cameras: given the undistorted bearings of each pair, which pairs are inliers.
/// Chosen by name (`verifier.name`): fm_ransac (fundamental-matrix RANSAC, VINS-Fusion's), magsac
/// (MAGSAC++ essential matrix), none.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/registry.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::frontend {

struct VerifierOptions {
  std::string name = "fm_ransac";  ///< registry name: fm_ransac | magsac | none
  /// Inlier threshold on the virtual focal plane (kVirtualFocalPx), [px].
  double threshold_px = 1.0;
  double confidence = 0.99;  ///< RANSAC confidence [-]
  int min_points = 8;        ///< fewer correspondences are not verified (all kept)
};
void describeOptions(config::OptionScope& scope, VerifierOptions& options);

class Verifier {
 public:
  virtual ~Verifier() = default;
  virtual std::string name() const = 0;
  /// `a[k]` and `b[k]` are the bearings (z > 0) of pair k in the two views. Returns one flag per
  /// pair, or an empty vector when the verifier cannot decide (too few pairs, degenerate): the
  /// caller then keeps every pair.
  virtual std::vector<bool> inliers(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) = 0;
};

using VerifierFactory = std::function<std::unique_ptr<Verifier>(const VerifierOptions&)>;
/// Verifiers by name; built-ins: fm_ransac, magsac, none.
Registry<VerifierFactory>& verifierRegistry();
/// The verifier `options.name`, or nullptr for "none".
std::unique_ptr<Verifier> makeVerifier(const VerifierOptions& options);

}  // namespace dlvins::frontend
