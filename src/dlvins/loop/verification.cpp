#include "dlvins/loop/verification.h"

#include <bit>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/virtual_focal.h"

namespace dlvins::loop {

void describeOptions(config::OptionScope& s, VerificationOptions& o) {
  s.add("ratio", o.ratio, "Lowe's ratio test: best descriptor distance below ratio x the second best").greaterThan(0.0).atMost(1.0);
  s.add("max_hamming", o.max_hamming, "binary descriptors (BRIEF): largest accepted distance [bits of 256]").atLeast(1).atMost(256);
  s.add("min_cosine", o.min_cosine, "float descriptors: smallest accepted cosine similarity").atLeast(-1.0).atMost(1.0);
  s.add("fundamental_px", o.fundamental_px, "fundamental-matrix RANSAC threshold [px at the virtual focal 460]").greaterThan(0.0);
  s.add("pnp_px", o.pnp_px, "PnP RANSAC reprojection threshold [px at the virtual focal 460]").greaterThan(0.0);
  s.add("pnp_iterations", o.pnp_iterations, "PnP RANSAC iterations").atLeast(1);
  s.add("min_inliers", o.min_inliers, "matches, fundamental inliers and PnP inliers needed to accept a loop").atLeast(8);
  s.add("max_translation_m", o.max_translation_m, "a loop edge longer than this is rejected [m]").greaterThan(0.0);
  s.add("max_rotation_rad", o.max_rotation_rad, "a loop edge rotating more than this is rejected [rad]").greaterThan(0.0);
}

namespace {

int hamming(const std::array<std::uint64_t, 4>& a, const std::array<std::uint64_t, 4>& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

}  // namespace

std::vector<std::pair<int, int>> matchDescriptors(const DescriptorSet& candidate, const DescriptorSet& query,
                                                  const VerificationOptions& o) {
  const std::size_t nc = candidate.size(), nq = query.size();
  // For each candidate point its best query point; then each query point keeps its closest candidate.
  std::vector<int> best_for_query(nq, -1);
  std::vector<double> best_distance(nq, std::numeric_limits<double>::infinity());
  std::vector<int> match_of(nc, -1);
  std::vector<double> match_distance(nc, 0.0);
  const bool binary = !candidate.binary.empty();
  if (binary == query.binary.empty() && nq > 0 && nc > 0) return {};  // different kinds: nothing matches
  if (!binary && candidate.dim != query.dim) return {};
  for (std::size_t i = 0; i < nc; ++i) {
    double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
    int j1 = -1;
    for (std::size_t j = 0; j < nq; ++j) {
      double d;
      if (binary) {
        d = hamming(candidate.binary[i], query.binary[j]);
      } else {
        const float* a = candidate.real.data() + i * static_cast<std::size_t>(candidate.dim);
        const float* b = query.real.data() + j * static_cast<std::size_t>(query.dim);
        float dot = 0.0f;
        for (int k = 0; k < candidate.dim; ++k) dot += a[k] * b[k];
        d = 1.0 - dot;  // cosine distance of unit vectors
      }
      if (d < d1) {
        d2 = d1;
        d1 = d;
        j1 = static_cast<int>(j);
      } else if (d < d2) {
        d2 = d;
      }
    }
    if (j1 < 0) continue;
    const bool close = binary ? d1 <= o.max_hamming : 1.0 - d1 >= o.min_cosine;
    if (!close || !(d1 < o.ratio * d2)) continue;
    match_of[i] = j1;
    match_distance[i] = d1;
    if (d1 < best_distance[static_cast<std::size_t>(j1)]) {
      best_distance[static_cast<std::size_t>(j1)] = d1;
      best_for_query[static_cast<std::size_t>(j1)] = static_cast<int>(i);
    }
  }
  std::vector<std::pair<int, int>> pairs;
  for (std::size_t i = 0; i < nc; ++i)
    if (match_of[i] >= 0 && best_for_query[static_cast<std::size_t>(match_of[i])] == static_cast<int>(i))
      pairs.emplace_back(static_cast<int>(i), match_of[i]);
  return pairs;
}

Verdict verifyLoop(const CandidateView& candidate, const QueryView& query, const SE3& T_B_C0,
                   const VerificationOptions& o) {
  Verdict v;
  const auto pairs = matchDescriptors(candidate.descriptors, query.descriptors, o);
  v.matches = static_cast<int>(pairs.size());
  if (v.matches < o.min_inliers) {
    v.reason = "few_matches";
    return v;
  }
  std::vector<cv::Point2f> pc, pq;
  for (const auto& [i, j] : pairs) {
    pc.emplace_back(static_cast<float>(candidate.normalized[static_cast<std::size_t>(i)].x()),
                    static_cast<float>(candidate.normalized[static_cast<std::size_t>(i)].y()));
    pq.emplace_back(static_cast<float>(query.normalized[static_cast<std::size_t>(j)].x()),
                    static_cast<float>(query.normalized[static_cast<std::size_t>(j)].y()));
  }
  // Fundamental matrix on normalized coordinates (the essential matrix up to its constraints):
  // the same outlier test as VINS-Fusion's, 7 DoF so it needs no intrinsics.
  cv::setRNGSeed(7);
  std::vector<std::uint8_t> f_mask;
  const cv::Mat F = cv::findFundamentalMat(pc, pq, cv::FM_RANSAC, o.fundamental_px / kVirtualFocalPx, 0.99, f_mask);
  std::vector<std::size_t> kept;
  if (!F.empty())
    for (std::size_t k = 0; k < f_mask.size(); ++k)
      if (f_mask[k]) kept.push_back(k);
  v.inliers_f = static_cast<int>(kept.size());
  if (v.inliers_f < o.min_inliers) {
    v.reason = "few_fundamental_inliers";
    return v;
  }
  // PnP: the candidate's landmarks, moved into cam0 of the candidate, seen by the query's cam0.
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
  for (const std::size_t k : kept) {
    const Eigen::Vector3d p = candidate.p_B[static_cast<std::size_t>(pairs[k].first)];
    object.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    image.push_back(pq[k]);
  }
  cv::Mat rvec, tvec, inliers;
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  const bool solved = cv::solvePnPRansac(object, image, K, cv::noArray(), rvec, tvec, false, o.pnp_iterations,
                                         static_cast<float>(o.pnp_px / kVirtualFocalPx), 0.99, inliers,
                                         cv::SOLVEPNP_EPNP);
  v.inliers_pnp = solved ? inliers.rows : 0;
  if (v.inliers_pnp < o.min_inliers) {
    v.reason = "few_pnp_inliers";
    return v;
  }
  // Refine on the inliers.
  std::vector<cv::Point3f> object_in;
  std::vector<cv::Point2f> image_in;
  for (int r = 0; r < inliers.rows; ++r) {
    object_in.push_back(object[static_cast<std::size_t>(inliers.at<int>(r))]);
    image_in.push_back(image[static_cast<std::size_t>(inliers.at<int>(r))]);
  }
  const cv::Mat rvec_ransac = rvec.clone(), tvec_ransac = tvec.clone();
  if (!cv::solvePnP(object_in, image_in, K, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE) ||
      !cv::checkRange(rvec) || !cv::checkRange(tvec)) {
    rvec = rvec_ransac;  // keep RANSAC's pose when the refinement fails
    tvec = tvec_ransac;
  }
  if (!cv::checkRange(rvec) || !cv::checkRange(tvec)) {
    v.reason = "non_finite_pose";
    return v;
  }
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Re(r, c) = R.at<double>(r, c);
  const SE3 T_Cq_Bc(Re, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  // T_Bc_Bq = (T_Bq_Cq * T_Cq_Bc)^-1, with T_Bq_Cq = T_B_C0.
  v.T_candidate_query = (T_B_C0 * T_Cq_Bc).inverse();
  const double angle = Eigen::AngleAxisd(v.T_candidate_query.quaternion()).angle();
  if (v.T_candidate_query.translation().norm() > o.max_translation_m || angle > o.max_rotation_rad) {
    v.reason = "implausible_pose";
    return v;
  }
  v.accepted = true;
  v.reason = "accepted";
  return v;
}

}  // namespace dlvins::loop
