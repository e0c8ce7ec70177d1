#include "dlvins/loop/verification.h"

#include <bit>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/SVD>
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
  s.add("keypoint_sigma_px", o.keypoint_sigma_px, "keypoint noise for the loop edge's weighted refinement and covariance [px at the virtual focal 460]").greaterThan(0.0);
  s.add("depth_sigma_per_m", o.depth_sigma_per_m, "depth sigma of a candidate landmark per square metre of depth, sigma_d = k d^2 [1/m]").atLeast(0.0);
}

namespace {

int hamming(const std::array<std::uint64_t, 4>& a, const std::array<std::uint64_t, 4>& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

}  // namespace

SE3 refinePnp(const SE3& T_Cq_Bc, const std::vector<Eigen::Vector3d>& p_B, const std::vector<Eigen::Vector2d>& observed,
              const SE3& T_B_C0, const VerificationOptions& o, Eigen::Matrix<double, 6, 6>& covariance) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  const double sigma_n = o.keypoint_sigma_px / kVirtualFocalPx;
  // Each landmark's covariance in the candidate body frame: depth along its candidate ray, the
  // keypoint's noise across it.
  const SE3 T_C0_B = T_B_C0.inverse();
  std::vector<Eigen::Matrix3d> Sigma_p(p_B.size());
  for (std::size_t i = 0; i < p_B.size(); ++i) {
    const Eigen::Vector3d p_C = T_C0_B * p_B[i];
    const double d = std::max(p_C.norm(), 1e-3);
    const Eigen::Vector3d u = T_B_C0.rotation() * (p_C / d);
    const double sd = o.depth_sigma_per_m * d * d, sl = sigma_n * d;
    Sigma_p[i] = sd * sd * u * u.transpose() + sl * sl * (Eigen::Matrix3d::Identity() - u * u.transpose());
  }
  Eigen::Matrix3d R = T_Cq_Bc.rotation();
  Eigen::Vector3d t = T_Cq_Bc.translation();
  Mat6 H = Mat6::Zero();
  double chi2 = 0.0;
  int used = 0;
  for (int iteration = 0; iteration < 8; ++iteration) {
    H.setZero();
    Vec6 g = Vec6::Zero();
    chi2 = 0.0;
    used = 0;
    for (std::size_t i = 0; i < p_B.size(); ++i) {
      const Eigen::Vector3d x = R * p_B[i] + t;
      if (x.z() < 1e-3) continue;
      const double iz = 1.0 / x.z();
      Eigen::Matrix<double, 2, 3> Jx;
      Jx << iz, 0.0, -x.x() * iz * iz, 0.0, iz, -x.y() * iz * iz;
      const Eigen::Vector2d r = x.head<2>() * iz - observed[i];
      const Eigen::Matrix2d C = sigma_n * sigma_n * Eigen::Matrix2d::Identity() + Jx * R * Sigma_p[i] * R.transpose() * Jx.transpose();
      const Eigen::Matrix2d W = C.inverse();
      Eigen::Matrix<double, 3, 6> dx;
      dx << Eigen::Matrix3d::Identity(), -skew(x);
      const Eigen::Matrix<double, 2, 6> J = Jx * dx;
      H += J.transpose() * W * J;
      g += J.transpose() * W * r;
      chi2 += r.dot(W * r);
      ++used;
    }
    if (used < 4) break;
    const Vec6 xi = -H.ldlt().solve(g);
    if (!xi.allFinite()) break;
    const Eigen::Vector3d phi = xi.tail<3>();
    const Eigen::Matrix3d dR =
        phi.norm() > 0.0 ? Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
    R = dR * R;
    t = dR * t + xi.head<3>();
    if (xi.norm() < 1e-10) break;
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  R = svd.matrixU() * svd.matrixV().transpose();
  covariance = H.ldlt().solve(Mat6::Identity());
  const int dof = 2 * used - 6;
  if (dof > 0) covariance *= std::max(1.0, chi2 / dof);
  return SE3(R, t);
}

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
  std::vector<Eigen::Vector3d> object_d;
  std::vector<Eigen::Vector2d> image_d;
  for (const std::size_t k : kept) {
    object_d.push_back(candidate.p_B[static_cast<std::size_t>(pairs[k].first)]);
    image_d.push_back(query.normalized[static_cast<std::size_t>(pairs[k].second)]);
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
  SE3 T_Cq_Bc(Re, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  // The weighted refinement on the inliers, and the edge's covariance.
  std::vector<Eigen::Vector3d> p_in;
  std::vector<Eigen::Vector2d> n_in;
  for (int r = 0; r < inliers.rows; ++r) {
    p_in.push_back(object_d[static_cast<std::size_t>(inliers.at<int>(r))]);
    n_in.push_back(image_d[static_cast<std::size_t>(inliers.at<int>(r))]);
  }
  Eigen::Matrix<double, 6, 6> cov_xi;
  const SE3 refined = refinePnp(T_Cq_Bc, p_in, n_in, T_B_C0, o, cov_xi);
  if (refined.translation().allFinite() && refined.quaternion().coeffs().allFinite() && cov_xi.allFinite())
    T_Cq_Bc = refined;
  else
    cov_xi.setZero();
  // T_Bc_Bq = (T_Bq_Cq * T_Cq_Bc)^-1, with T_Bq_Cq = T_B_C0; a left perturbation xi of T_Cq_Bc is
  // the right perturbation -Ad(T_B_C0) xi of T_Bc_Bq.
  v.T_candidate_query = (T_B_C0 * T_Cq_Bc).inverse();
  Eigen::Matrix<double, 6, 6> Ad = Eigen::Matrix<double, 6, 6>::Zero();
  Ad.topLeftCorner<3, 3>() = T_B_C0.rotation();
  Ad.topRightCorner<3, 3>() = skew(T_B_C0.translation()) * T_B_C0.rotation();
  Ad.bottomRightCorner<3, 3>() = T_B_C0.rotation();
  v.covariance = Ad * cov_xi * Ad.transpose();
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
