// The Estimator's optimization, outlier rejection and window sliding (marginalization).
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "dlvins/estimator/estimator.h"
#include "dlvins/core/virtual_focal.h"
#include "dlvins/estimator/estimator_frame.h"
#include "dlvins/estimator/factors/gauge_factor.h"
#include "dlvins/estimator/factors/imu_factor.h"
#include "dlvins/estimator/factors/projection_core.h"
#include "dlvins/estimator/factors/projection_factor.h"
#include "dlvins/estimator/covariance_weighting.h"
#include "dlvins/estimator/online_gain.h"
#include "dlvins/estimator/pose_manifold.h"

namespace dlvins::estimator {
namespace {

const PoseManifold& poseManifold() {
  static const PoseManifold m;
  return m;
}

/// A visual residual with its parameter blocks and which of them belong to the anchor frame.
struct VisualTerm {
  std::shared_ptr<ceres::CostFunction> cost;
  std::vector<double*> blocks;
  std::vector<int> anchor_blocks;  ///< indices of the anchor pose and the inverse depth
};

bool inOptimization(const Landmark& l, int min_observations) {
  return l.inverse_depth > 0.0 &&
         (static_cast<int>(l.observations.size()) >= min_observations || l.observations.front().stereo);
}

}  // namespace

namespace detail_terms {

/// How the visual factors are weighted: isotropically, or by each observed point's covariance
/// (plus, with `anchor`, its landmark's anchor observation's, mapped at the current states).
struct VisualWeights {
  double isotropic;     ///< kVirtualFocalPx / pixel_sigma
  double gain = 1.0;    ///< lambda; only with covariances
  bool anchor = false;  ///< covariance_anchor
  /// Null pose blocks: the identity (same-frame stereo).
  Eigen::Matrix2d of(const PlaneObservation& anchor_obs, const PlaneObservation& observed, const double* pose_i,
                     const double* pose_j, const double* ex_anchor, const double* ex_observer,
                     double inverse_depth) const {
    std::optional<Eigen::Matrix2d> sigma = observed.covariance;
    if (sigma && anchor && anchor_obs.covariance && inverse_depth > 0.0) {
      const detail::Pose identity{Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity()};
      const Eigen::Matrix2d A = detail::anchorJacobian(
          pose_i ? detail::readPose(pose_i) : identity, pose_j ? detail::readPose(pose_j) : identity,
          detail::readPose(ex_anchor), detail::readPose(ex_observer), inverse_depth, anchor_obs);
      if (A.allFinite()) *sigma += A * *anchor_obs.covariance * A.transpose();
    }
    return sqrtInformation(sigma, gain, isotropic);
  }
};

/// The residuals of one landmark; each is whitened by the covariance of the observation it
/// compares with (the anchor is the landmark's ray, as in VINS-Fusion).
std::vector<VisualTerm> visualTerms(Landmark& l, std::deque<std::unique_ptr<Estimator::Frame>>& window, double (&ex)[2][7],
                                    double* td, const VisualWeights& w) {
  std::vector<VisualTerm> terms;
  const int i = l.start_frame;
  const auto& anchor = l.observations.front().cam0;
  double* pose_i = window[static_cast<std::size_t>(i)]->pose;
  for (std::size_t k = 0; k < l.observations.size(); ++k) {
    const auto& obs = l.observations[k];
    double* pose_j = window[static_cast<std::size_t>(i) + k]->pose;
    if (k > 0)
      terms.push_back({std::make_shared<ProjectionFactor>(
                           anchor, obs.cam0, w.of(anchor, obs.cam0, pose_i, pose_j, ex[0], ex[0], l.inverse_depth)),
                       {pose_i, pose_j, ex[0], &l.inverse_depth, td},
                       {0, 3}});
    if (!obs.stereo) continue;
    if (k == 0) {
      terms.push_back({std::make_shared<SameFrameStereoFactor>(
                           anchor, obs.cam1, w.of(anchor, obs.cam1, nullptr, nullptr, ex[0], ex[1], l.inverse_depth)),
                       {ex[0], ex[1], &l.inverse_depth, td},
                       {2}});
    } else {
      terms.push_back({std::make_shared<StereoProjectionFactor>(
                           anchor, obs.cam1, w.of(anchor, obs.cam1, pose_i, pose_j, ex[0], ex[1], l.inverse_depth)),
                       {pose_i, pose_j, ex[0], ex[1], &l.inverse_depth, td},
                       {0, 4}});
    }
  }
  return terms;
}

}  // namespace detail_terms

namespace {

std::unique_ptr<ceres::LossFunction> robustLoss(const EstimatorOptions& o) {
  if (o.robust_loss == "cauchy") return std::make_unique<ceres::CauchyLoss>(o.huber_threshold);
  return std::make_unique<ceres::HuberLoss>(o.huber_threshold);
}

}  // namespace

void Estimator::optimize() {
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  auto* manifold = const_cast<PoseManifold*>(&poseManifold());
  for (auto& f : window_) {
    problem.AddParameterBlock(f->pose, 7, manifold);
    problem.AddParameterBlock(f->sb, 9);
  }
  for (int c = 0; c < (stereo() ? 2 : 1); ++c) {
    problem.AddParameterBlock(ex_[c], 7, manifold);
    if (!options_.estimate_extrinsics) problem.SetParameterBlockConstant(ex_[c]);
  }
  problem.AddParameterBlock(&td_, 1);
  // Keep-alive for the factors of this solve (the problem does not own them).
  std::vector<std::shared_ptr<ceres::CostFunction>> keep;
  if (prior_) {
    keep.push_back(std::make_shared<MarginalizationFactor>(prior_));
    problem.AddResidualBlock(keep.back().get(), nullptr, prior_->keptBlocks());
    // Position and yaw of the oldest frame stay where they are (the gauge; see GaugeFactor).
    // 60 s simulations, ATE % of path before -> after, stereo: MH_01 0.078 -> 0.037, V1_01
    // 0.053 -> 0.028, KAIST circle 0.186 -> 0.127; mono: V1_01 0.080 -> 0.040, TUM-VI room1
    // 0.068 -> 0.029, UDel gore 0.275 -> 0.088.
    const double* b = window_.front()->pose;
    keep.push_back(std::make_shared<GaugeFactor>(Eigen::Vector3d(b[0], b[1], b[2]),
                                                 Eigen::Quaterniond(b[6], b[3], b[4], b[5]), 1e-4, 1e-4));
    problem.AddResidualBlock(keep.back().get(), nullptr, window_.front()->pose);
  } else {
    problem.SetParameterBlockConstant(window_.front()->pose);  // fix the gauge until a prior exists
  }
  if (ba_prior_) problem.AddResidualBlock(ba_prior_.get(), nullptr, window_.front()->sb);
  for (std::size_t k = 1; k < window_.size(); ++k) {
    const auto* pre = window_[k]->pre.get();
    if (!pre || pre->dt() > 10.0) continue;
    keep.push_back(std::make_shared<ImuFactor>(pre, options_.gravity));
    problem.AddResidualBlock(keep.back().get(), nullptr, window_[k - 1]->pose, window_[k - 1]->sb, window_[k]->pose,
                             window_[k]->sb);
  }
  ceres::LossFunction* loss = robustLoss(options_).release();  // owned by the problem
  const detail_terms::VisualWeights weights{kVirtualFocalPx / options_.pixel_sigma, covariance_gain_.value(),
                                               options_.covariance.covariance_anchor};
  double speed_sum = 0.0;  // of the cam0 observations on the normalized plane [1/s]
  std::size_t speed_count = 0;
  for (auto& [id, l] : features_.landmarks()) {
    if (!inOptimization(l, options_.min_track_observations)) continue;
    for (auto& t : detail_terms::visualTerms(l, window_, ex_, &td_, weights)) {
      keep.push_back(t.cost);
      problem.AddResidualBlock(t.cost.get(), loss, t.blocks);
    }
    for (const auto& obs : l.observations) speed_sum += obs.cam0.velocity.norm();
    speed_count += l.observations.size();
  }
  const double image_speed_px_s = speed_count ? kVirtualFocalPx * speed_sum / static_cast<double>(speed_count) : 0.0;
  if (!options_.estimate_td || image_speed_px_s < options_.td_min_image_speed_px_s) problem.SetParameterBlockConstant(&td_);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.trust_region_strategy_type = ceres::DOGLEG;
  so.max_num_iterations = options_.max_iterations;
  if (options_.max_solver_time_s > 0.0) so.max_solver_time_in_seconds = options_.max_solver_time_s;
  so.num_threads = 1;
  so.function_tolerance = options_.function_tolerance;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  metrics_.landmarks = 0;
  metrics_.tracked_landmarks = 0;
  const int newest = static_cast<int>(window_.size()) - 1;
  for (const auto& [id, l] : features_.landmarks()) {
    if (!inOptimization(l, options_.min_track_observations)) continue;
    ++metrics_.landmarks;
    metrics_.tracked_landmarks += l.endFrame() == newest;
  }
  metrics_.residual_blocks = summary.num_residual_blocks;
  metrics_.iterations = static_cast<int>(summary.iterations.size()) - 1;
  metrics_.initial_cost = summary.initial_cost;
  metrics_.final_cost = summary.final_cost;
  metrics_.solve_ms = 1e3 * summary.total_time_in_seconds;
  solve_gain_ = weights.gain;
  metrics_.covariance_gain = options_.covariance.covariance_weighting ? weights.gain : 0.0;
  if (options_.covariance.covariance_weighting && options_.covariance.online()) updateCovarianceGain();
}

void Estimator::updateCovarianceGain() {
  const std::vector<SE3> T_W_B = [&] {
    std::vector<SE3> out;
    for (const auto& f : window_) out.push_back(poseOf(*f));
    return out;
  }();
  const SE3 T_B_C[2] = {extrinsics(0), extrinsics(stereo() ? 1 : 0)};
  double chi2 = 0.0, redundancy = 0.0;
  const double gain = covariance_gain_.value();
  for (const auto& [id, l] : features_.landmarks()) {
    if (!inOptimization(l, options_.min_track_observations)) continue;
    PointObservations obs;
    for (std::size_t k = 0; k < l.observations.size(); ++k) {
      const auto& o = l.observations[k];
      const SE3& T = T_W_B[static_cast<std::size_t>(l.start_frame) + k];
      for (int c = 0; c < (o.stereo && stereo() ? 2 : 1); ++c) {
        const PlaneObservation& p = c == 0 ? o.cam0 : o.cam1;
        if (!p.covariance) continue;
        obs.T_W_C.push_back(T * T_B_C[c]);
        obs.xy.push_back(p.point.head<2>());
        obs.sigma_n.push_back(*p.covariance);
      }
    }
    if (obs.xy.size() < 3) continue;
    Eigen::Vector3d p_W = T_W_B[static_cast<std::size_t>(l.start_frame)] *
                          (T_B_C[0] * (l.observations.front().cam0.point / l.inverse_depth));
    const auto c2 = pointChi2(obs, p_W);
    if (!c2) continue;
    const double dof = 2.0 * static_cast<double>(obs.xy.size()) - 3.0;
    // Outliers (by the current gain, 4 sigma on average) would bias the estimate down.
    if (gain * *c2 > 16.0 * dof) continue;
    chi2 += *c2;
    redundancy += dof;
  }
  covariance_gain_.update(chi2, redundancy);
}

void Estimator::removeOutliers() {
  const std::vector<SE3> T_W_C = cameraPoses();
  std::vector<std::uint64_t> bad;
  for (const auto& [id, l] : features_.landmarks()) {
    if (l.inverse_depth == -1.0) continue;  // not triangulated yet
    if (l.inverse_depth <= 0.0) {
      bad.push_back(id);
      continue;
    }
    if (l.observations.size() < 2) continue;
    const Eigen::Vector3d p_W =
        T_W_C[static_cast<std::size_t>(l.start_frame)] * (l.observations.front().cam0.point / l.inverse_depth);
    double err = 0.0;
    for (std::size_t k = 1; k < l.observations.size(); ++k) {
      const Eigen::Vector3d p_C = T_W_C[static_cast<std::size_t>(l.start_frame) + k].inverse() * p_W;
      err += p_C.z() > 0 ? (p_C.head<2>() / p_C.z() - l.observations[k].cam0.point.head<2>()).norm() : 1.0;
    }
    if (kVirtualFocalPx * err / static_cast<double>(l.observations.size() - 1) > options_.outlier_threshold_px)
      bad.push_back(id);
  }
  features_.remove(bad);
}

void Estimator::marginalizeAndSlide(bool keyframe) {
  const std::shared_ptr<ceres::LossFunction> loss = robustLoss(options_);
  // The same weights as the solve that just ran (the gain is updated after it).
  const detail_terms::VisualWeights weights{kVirtualFocalPx / options_.pixel_sigma, solve_gain_,
                                               options_.covariance.covariance_anchor};
  if (keyframe) {
    Frame& f0 = *window_[0];
    Frame& f1 = *window_[1];
    auto marg = std::make_shared<Marginalization>();
    if (prior_) {
      MarginalizationTerm t{std::make_shared<MarginalizationFactor>(prior_), nullptr, prior_->keptBlocks(), {}};
      for (std::size_t k = 0; k < t.parameters.size(); ++k)
        if (t.parameters[k] == f0.pose || t.parameters[k] == f0.sb) t.dropped.push_back(static_cast<int>(k));
      marg->add(std::move(t));
    }
    if (ba_prior_) {
      marg->add({ba_prior_, nullptr, {f0.sb}, {0}});
      ba_prior_.reset();
    }
    if (f1.pre && f1.pre->dt() <= 10.0)
      marg->add({std::make_shared<ImuFactor>(f1.pre.get(), options_.gravity), nullptr, {f0.pose, f0.sb, f1.pose, f1.sb}, {0, 1}});
    for (auto& [id, l] : features_.landmarks()) {
      if (l.start_frame != 0 || !inOptimization(l, options_.min_track_observations)) continue;
      for (auto& t : detail_terms::visualTerms(l, window_, ex_, &td_, weights))
        marg->add({t.cost, loss, t.blocks, t.anchor_blocks});
    }
    if (marg->marginalize()) prior_ = marg;
    const std::vector<SE3> T_W_C = cameraPoses();
    features_.removeOldest(T_W_C[0], T_W_C[1]);
    // The IMU term 0 -> 1 now lives in the prior: frame 1's preintegration is not needed.
    window_.pop_front();
    window_.front()->pre.reset();
    return;
  }
  // Drop the second-newest frame; its IMU interval joins the newest one.
  const std::size_t s = window_.size() - 2;
  Frame& second = *window_[s];
  Frame& newest = *window_[s + 1];
  if (prior_) {
    bool touches = false;
    MarginalizationTerm t{std::make_shared<MarginalizationFactor>(prior_), nullptr, prior_->keptBlocks(), {}};
    for (std::size_t k = 0; k < t.parameters.size(); ++k)
      if (t.parameters[k] == second.pose || t.parameters[k] == second.sb) {
        t.dropped.push_back(static_cast<int>(k));
        touches = true;
      }
    if (touches) {
      auto marg = std::make_shared<Marginalization>();
      marg->add(std::move(t));
      if (marg->marginalize()) prior_ = marg;
    }
  }
  if (second.pre && newest.pre) {
    auto merged = std::make_unique<imu::Preintegration>(second.pre->samples().front(), second.pre->linearizedBa(),
                                                        second.pre->linearizedBg(), options_.imu);
    for (std::size_t k = 1; k < second.pre->samples().size(); ++k) merged->push(second.pre->samples()[k]);
    for (std::size_t k = 1; k < newest.pre->samples().size(); ++k) merged->push(newest.pre->samples()[k]);
    newest.pre = std::move(merged);
  }
  features_.removeSecondNewest(static_cast<int>(s + 1));
  window_.erase(window_.begin() + static_cast<long>(s));
}

}  // namespace dlvins::estimator
