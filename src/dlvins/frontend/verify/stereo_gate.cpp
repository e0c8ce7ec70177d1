#include "dlvins/frontend/verify/stereo_gate.h"

#include <cmath>

#include <Eigen/Dense>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/core/virtual_focal.h"

namespace dlvins::frontend {

void describeOptions(config::OptionScope& s, StereoGateOptions& o) {
  s.add("min_disparity_px", o.min_disparity_px,
        "rays closer than this are not triangulated [px: angle x the virtual focal]")
      .atLeast(0.0);
  s.add("min_depth_m", o.min_depth_m, "nearest depth in cam0 kept [m]").greaterThan(0.0);
  s.add("max_depth_m", o.max_depth_m, "farthest depth in cam0 kept [m]").greaterThan(0.0);
  s.add("max_reprojection_px", o.max_reprojection_px, "reprojection bound in both views [px]").greaterThan(0.0);
  s.check("max_depth_m", [&o] {
    return o.max_depth_m > o.min_depth_m ? std::string() : std::string("must exceed stereo.min_depth_m");
  });
}

const char* toString(StereoVerdict verdict) {
  switch (verdict) {
    case StereoVerdict::Kept:
      return "kept";
    case StereoVerdict::NoDisparity:
      return "no_disparity";
    case StereoVerdict::Depth:
      return "depth";
    case StereoVerdict::Reprojection:
      return "reprojection";
  }
  return "?";
}

StereoGate::StereoGate(const camera::CameraCalibration& cam0, const camera::CameraCalibration& cam1,
                       const StereoGateOptions& options)
    : model0_(cam0.model), model1_(cam1.model), options_(options) {
  if (!model0_ || !model1_) throw InputError("the stereo gate needs two camera models", {"", 0, "cameras"});
  config::validateOptions("stereo", options_);
  const SE3 T_C0_C1 = cam0.T_B_C.inverse() * cam1.T_B_C;
  const SE3 T_C1_C0 = T_C0_C1.inverse();
  R_C0_C1_ = T_C0_C1.rotation();
  t_C0_C1_ = T_C0_C1.translation();
  R_C1_C0_ = T_C1_C0.rotation();
  t_C1_C0_ = T_C1_C0.translation();
}

StereoVerdict StereoGate::check(const Eigen::Vector2d& px0, const Eigen::Vector2d& px1) const {
  Eigen::Vector3d f0, f1;
  if (!model0_->unproject(px0, f0) || !model1_->unproject(px1, f1)) return StereoVerdict::Reprojection;
  f0.normalize();
  const Eigen::Vector3d g = (R_C0_C1_ * f1).normalized();  // cam1's ray in cam0

  const double sin_angle = f0.cross(g).norm();
  const double angle = std::atan2(sin_angle, f0.dot(g));
  if (angle * kVirtualFocalPx < options_.min_disparity_px || sin_angle <= 0.0) return StereoVerdict::NoDisparity;

  // Closest points of the rays l0 * f0 and t + l1 * g (cam0 frame).
  const double B = f0.dot(g), d = f0.dot(t_C0_C1_), e = g.dot(t_C0_C1_);
  const double den = 1.0 - B * B;
  const double l0 = (d - B * e) / den;
  const double l1 = (d * B - e) / den;
  if (!(l0 > 0.0 && l1 > 0.0)) return StereoVerdict::Depth;  // the rays meet behind a camera
  Eigen::Vector3d p = 0.5 * (l0 * f0 + t_C0_C1_ + l1 * g);

  // Two Gauss-Newton steps on both reprojection errors (the midpoint ignores the lens models).
  Eigen::Vector2d uv0, uv1;
  Eigen::Matrix<double, 2, 3> J0, J1;
  for (int it = 0; it < 2; ++it) {
    const Eigen::Vector3d q = R_C1_C0_ * p + t_C1_C0_;
    if (p.z() <= 0.0 || q.z() <= 0.0) return StereoVerdict::Depth;
    if (!model0_->project(p, uv0, &J0) || !model1_->project(q, uv1, &J1)) return StereoVerdict::Reprojection;
    const Eigen::Matrix<double, 2, 3> J1p = J1 * R_C1_C0_;
    const Eigen::Matrix3d H = J0.transpose() * J0 + J1p.transpose() * J1p;
    const Eigen::Vector3d grad = J0.transpose() * (uv0 - px0) + J1p.transpose() * (uv1 - px1);
    const Eigen::Vector3d step = H.ldlt().solve(-grad);
    if (!step.allFinite()) break;
    p += step;
  }
  const Eigen::Vector3d q = R_C1_C0_ * p + t_C1_C0_;
  if (!(p.z() >= options_.min_depth_m && p.z() <= options_.max_depth_m && q.z() > 0.0)) return StereoVerdict::Depth;
  if (!model0_->project(p, uv0) || !model1_->project(q, uv1)) return StereoVerdict::Reprojection;
  const double bound2 = options_.max_reprojection_px * options_.max_reprojection_px;
  if ((uv0 - px0).squaredNorm() > bound2 || (uv1 - px1).squaredNorm() > bound2) return StereoVerdict::Reprojection;
  return StereoVerdict::Kept;
}

}  // namespace dlvins::frontend
