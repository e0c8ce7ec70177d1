#pragma once
/// \file
/// Geometric verification of a loop candidate (both retrieval paths): the candidate keyframe's
/// landmarks (descriptor, keypoint, position in its body frame) are matched to the query keyframe's
/// keypoints by nearest neighbour with Lowe's ratio test, the matches must agree with one
/// fundamental matrix (RANSAC), then the candidate's landmarks must be seen by the query camera
/// at one pose (PnP RANSAC), which gives the loop edge T_candidate_query. Thresholds in pixels are
/// on the normalized image plane times the virtual focal (core/virtual_focal.h).

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/se3.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::loop {

struct VerificationOptions {
  double ratio = 0.8;            ///< Lowe's ratio: best distance below ratio x second best
  int max_hamming = 80;          ///< binary descriptors: a match is at most this many bits apart (of 256)
  double min_cosine = 0.5;       ///< float descriptors: a match has at least this cosine similarity
  double fundamental_px = 3.0;   ///< fundamental-matrix RANSAC threshold [px at the virtual focal]
  double pnp_px = 3.0;           ///< PnP RANSAC reprojection threshold [px at the virtual focal]
  int pnp_iterations = 200;      ///< PnP RANSAC iterations
  int min_inliers = 25;          ///< matches, fundamental inliers and PnP inliers each at least this
  double max_translation_m = 20.0;  ///< a loop edge longer than this is implausible [m]
  double max_rotation_rad = 0.52;  ///< a loop edge rotating more than this is implausible (the views overlap) [rad]
  // The loop edge's covariance: the PnP pose is refined by Gauss-Newton with each inlier weighted by
  // its reprojection's covariance, keypoint noise plus its landmark's uncertainty (depth mostly: a
  // far landmark's depth is poorly known, and the further the query is from the candidate the more
  // it moves the reprojection), and the inverse Hessian is the edge's covariance.
  double keypoint_sigma_px = 1.0;  ///< keypoint noise in both images [px at the virtual focal]
  /// Depth sigma of a candidate's landmark per square metre of its depth, sigma_d = k d^2 [1/m]
  /// (stereo and motion triangulation both lose depth as d^2).
  double depth_sigma_per_m = 0.01;
};
void describeOptions(config::OptionScope& scope, VerificationOptions& options);

/// Descriptors of one keyframe, either binary (BRIEF, 256 bit) or float (learned, L2-normalized).
struct DescriptorSet {
  std::vector<std::array<std::uint64_t, 4>> binary;  ///< one per point, or empty
  std::vector<float> real;                           ///< size() * dim floats, row-major, or empty
  int dim = 0;                                       ///< float descriptor length
  std::size_t size() const { return binary.empty() ? (dim > 0 ? real.size() / static_cast<std::size_t>(dim) : 0) : binary.size(); }
};

/// The query side: every keypoint of the query keyframe's cam0 image with a descriptor.
struct QueryView {
  std::vector<Eigen::Vector2d> normalized;  ///< undistorted bearing / z of each keypoint
  DescriptorSet descriptors;
};

/// The candidate side: its landmarks seen by its cam0.
struct CandidateView {
  std::vector<Eigen::Vector2d> normalized;  ///< undistorted keypoint of each landmark in the candidate image
  std::vector<Eigen::Vector3d> p_B;         ///< the landmark in the candidate's body frame [m]
  DescriptorSet descriptors;
};

struct Verdict {
  int matches = 0;      ///< descriptor matches after the ratio test
  int inliers_f = 0;    ///< of those, fundamental-matrix inliers
  int inliers_pnp = 0;  ///< of those, PnP inliers
  bool accepted = false;
  std::string reason;   ///< "accepted" or why not (few_matches, few_fundamental_inliers, ...)
  SE3 T_candidate_query;  ///< the query body in the candidate body frame (when accepted)
  /// Covariance of T_candidate_query's right perturbation [rho (m), phi (rad)] in the query body frame
  /// (T_candidate_query * Exp(delta)), from the weighted refinement's Hessian (when accepted).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
};

/// Mutual-free NN + ratio matching: pairs (candidate index, query index), each query point used once
/// (the closer candidate wins).
std::vector<std::pair<int, int>> matchDescriptors(const DescriptorSet& candidate, const DescriptorSet& query,
                                                  const VerificationOptions& options);

/// The weighted Gauss-Newton refinement of a PnP pose T_Cq_Bc (maps the candidate body's points into
/// the query camera): `p_B` the candidate's landmarks, `observed` their normalized keypoints in the
/// query image. Returns the refined pose and, in `covariance`, that of its left perturbation
/// [rho, phi] (T_Cq_Bc <- Exp(xi) T_Cq_Bc), scaled up by the fit's variance factor when above 1.
SE3 refinePnp(const SE3& T_Cq_Bc, const std::vector<Eigen::Vector3d>& p_B, const std::vector<Eigen::Vector2d>& observed,
              const SE3& T_B_C0, const VerificationOptions& options, Eigen::Matrix<double, 6, 6>& covariance);

/// `T_B_C0`: cam0 in the body frame (the same rig for both keyframes).
Verdict verifyLoop(const CandidateView& candidate, const QueryView& query, const SE3& T_B_C0,
                   const VerificationOptions& options);


}  // namespace dlvins::loop
