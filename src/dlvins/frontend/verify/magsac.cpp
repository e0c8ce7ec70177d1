#include "dlvins/frontend/verify/magsac.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/virtual_focal.h"

namespace dlvins::frontend {

MagsacVerifier::MagsacVerifier(const VerifierOptions& options) : options_(options) {
  config::validateOptions("verifier", options_);
}

std::vector<bool> MagsacVerifier::inliers(const std::vector<Eigen::Vector3d>& a,
                                          const std::vector<Eigen::Vector3d>& b) {
  const std::size_t n = a.size();
  if (b.size() != n || static_cast<int>(n) < options_.min_points) return {};
  std::vector<cv::Point2d> pa(n), pb(n);
  std::vector<Eigen::Vector3d> xa(n), xb(n);
  for (std::size_t k = 0; k < n; ++k) {
    xa[k] = a[k] / a[k].z();
    xb[k] = b[k] / b[k].z();
    pa[k] = cv::Point2d(xa[k].x(), xa[k].y());
    pb[k] = cv::Point2d(xb[k].x(), xb[k].y());
  }
  cv::UsacParams params;
  params.confidence = options_.confidence;
  params.isParallel = false;  // parallel USAC is not repeatable
  params.maxIterations = kMaxIterations;
  params.randomGeneratorState = kSeed;
  params.sampler = cv::SAMPLING_UNIFORM;
  params.score = cv::SCORE_METHOD_MAGSAC;
  params.loMethod = cv::LOCAL_OPTIM_SIGMA;  // MAGSAC++'s sigma consensus, as cv::USAC_MAGSAC
  params.threshold = options_.threshold_px / kVirtualFocalPx;
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat mask;
  cv::Mat E_cv;
  try {
    E_cv = cv::findEssentialMat(pa, pb, K, K, cv::noArray(), cv::noArray(), mask, params);
  } catch (const cv::Exception&) {
    return {};  // USAC throws on some degenerate inputs instead of returning no model
  }
  if (E_cv.empty() || E_cv.cols != 3 || E_cv.rows < 3) return {};

  // OpenCV may return several stacked solutions; keep the one the gate likes best.
  const double thr = options_.threshold_px / kVirtualFocalPx;
  std::vector<bool> best;
  int best_count = -1;
  for (int s = 0; s + 3 <= E_cv.rows; s += 3) {
    Eigen::Matrix3d E;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) E(r, c) = E_cv.at<double>(s + r, c);
    if (!E.allFinite() || E.norm() == 0.0) continue;
    std::vector<bool> flags(n);
    int count = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Vector3d line_b = E * xa[k];              // in view b
      const Eigen::Vector3d line_a = E.transpose() * xb[k];  // in view a
      const double r = std::abs(xb[k].dot(line_b));
      const double nb = line_b.head<2>().norm(), na = line_a.head<2>().norm();
      const bool ok = nb > 0.0 && na > 0.0 && r <= thr * nb && r <= thr * na;
      flags[k] = ok;
      count += ok ? 1 : 0;
    }
    if (count > best_count) {
      best_count = count;
      best = std::move(flags);
    }
  }
  // A model was found: its verdict stands even when it keeps few pairs (an almost-all-outlier
  // frame must not pass unverified); no finite model at all leaves the decision to the caller.
  if (best_count < 0) return {};
  return best;
}

}  // namespace dlvins::frontend
