#pragma once
/// \file
/// Fundamental-matrix RANSAC (OpenCV's 8-point RANSAC) on bearings projected onto the virtual
/// focal plane, so the pixel threshold means the same for every camera (VINS-Fusion's rejectWithF).

#include "dlvins/frontend/verifier.h"

namespace dlvins::frontend {

class FmRansacVerifier final : public Verifier {
 public:
  explicit FmRansacVerifier(const VerifierOptions& options);
  std::string name() const override { return "fm_ransac"; }
  std::vector<bool> inliers(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) override;

 private:
  VerifierOptions options_;
};

}  // namespace dlvins::frontend
