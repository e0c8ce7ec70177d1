#include "dlvins/eval/alignment.h"

#include <cmath>
#include <limits>

#include <Eigen/SVD>
#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::eval {
namespace {

std::optional<Similarity> fail(std::string* why, std::string message) {
  if (why) *why = std::move(message);
  return std::nullopt;
}

/// Umeyama (1991), "Least-squares estimation of transformation parameters between two point patterns".
std::optional<Similarity> umeyama(const Eigen::Matrix3Xd& x, const Eigen::Matrix3Xd& y, bool with_scale,
                                  std::string* why) {
  const double n = static_cast<double>(x.cols());
  const Eigen::Vector3d mean_x = x.rowwise().mean();
  const Eigen::Vector3d mean_y = y.rowwise().mean();
  const Eigen::Matrix3Xd xc = x.colwise() - mean_x;
  const Eigen::Matrix3Xd yc = y.colwise() - mean_y;
  const double sigma_x = xc.colwise().squaredNorm().sum() / n;
  const Eigen::Matrix3d cov = yc * xc.transpose() / n;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  const int rank = static_cast<int>((d.array() > std::numeric_limits<double>::epsilon()).count());
  if (rank < 2) return fail(why, "degenerate point set (covariance rank < 2): alignment impossible");
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
  Similarity sim;
  sim.R = svd.matrixU() * S * svd.matrixV().transpose();
  if (with_scale) {
    if (!(sigma_x > 0.0)) return fail(why, "estimate has no spread: scale is undefined");
    sim.scale = (d.asDiagonal() * S).trace() / sigma_x;
  }
  sim.t = mean_y - sim.scale * sim.R * mean_x;
  return sim;
}

/// Rotation about z only, maximizing trace(Rz^T C) over the xy block of C = sum yc xc^T:
/// theta = atan2(C10 - C01, C00 + C11).
std::optional<Similarity> posYaw(const Eigen::Matrix3Xd& x, const Eigen::Matrix3Xd& y) {
  const Eigen::Vector3d mean_x = x.rowwise().mean();
  const Eigen::Vector3d mean_y = y.rowwise().mean();
  const Eigen::Matrix3d C = (y.colwise() - mean_y) * (x.colwise() - mean_x).transpose();
  const double theta = std::atan2(C(1, 0) - C(0, 1), C(0, 0) + C(1, 1));
  Similarity sim;
  sim.R = Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  sim.t = mean_y - sim.R * mean_x;
  return sim;
}

}  // namespace

AlignMode parseAlignMode(std::string_view name) {
  if (name == "none") return AlignMode::None;
  if (name == "se3") return AlignMode::SE3;
  if (name == "sim3") return AlignMode::Sim3;
  if (name == "posyaw") return AlignMode::PosYaw;
  throw InputError(fmt::format("unknown alignment '{}' (known: se3, sim3, posyaw, none)", name), {"", 0, "--align"});
}

std::string_view alignModeName(AlignMode mode) {
  switch (mode) {
    case AlignMode::None: return "none";
    case AlignMode::SE3: return "se3";
    case AlignMode::Sim3: return "sim3";
    case AlignMode::PosYaw: return "posyaw";
  }
  return "?";
}

std::optional<Similarity> align(AlignMode mode, const Eigen::Matrix3Xd& est, const Eigen::Matrix3Xd& gt,
                                std::string* why) {
  if (est.cols() != gt.cols()) return fail(why, "point sets differ in size");
  if (mode == AlignMode::None) return Similarity{};
  if (est.cols() < 2) return fail(why, fmt::format("{} point(s) cannot be aligned", est.cols()));
  if (!est.allFinite() || !gt.allFinite()) return fail(why, "non-finite position");
  switch (mode) {
    case AlignMode::SE3: return umeyama(est, gt, false, why);
    case AlignMode::Sim3: return umeyama(est, gt, true, why);
    case AlignMode::PosYaw: return posYaw(est, gt);
    case AlignMode::None: break;
  }
  return Similarity{};
}

}  // namespace dlvins::eval
