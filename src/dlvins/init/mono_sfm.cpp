#include "dlvins/init/mono_sfm.h"
#include "dlvins/core/virtual_focal.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <ceres/autodiff_cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/manifold.h>
#include <ceres/problem.h>
#include <ceres/rotation.h>
#include <ceres/solver.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace dlvins::init {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

/// World(r)-to-camera transform of one frame while the structure is built.
struct CameraState {
  bool known = false;
  Eigen::Quaterniond q_c_r = Eigen::Quaterniond::Identity();
  Vector3d t_c_r = Vector3d::Zero();
  Vector3d toCamera(const Vector3d& p) const { return q_c_r * p + t_c_r; }
};

struct TrackState {
  const SfmTrack* track = nullptr;
  bool triangulated = false;
  Vector3d p_r = Vector3d::Zero();
  const Vector2d* in(int frame) const {
    for (const auto& [f, x] : track->observations)
      if (f == frame) return &x;
    return nullptr;
  }
};

std::optional<Vector3d> triangulateTwo(const CameraState& a, const Vector2d& xa, const CameraState& b, const Vector2d& xb) {
  Eigen::Matrix4d A;
  const auto rows = [](const CameraState& c, const Vector2d& x, Eigen::Ref<Eigen::Matrix<double, 2, 4>> out) {
    Eigen::Matrix<double, 3, 4> P;
    P.leftCols<3>() = c.q_c_r.toRotationMatrix();
    P.col(3) = c.t_c_r;
    out.row(0) = x.x() * P.row(2) - P.row(0);
    out.row(1) = x.y() * P.row(2) - P.row(1);
  };
  rows(a, xa, A.topRows<2>());
  rows(b, xb, A.bottomRows<2>());
  const Eigen::Vector4d h = Eigen::JacobiSVD<Eigen::Matrix4d>(A, Eigen::ComputeFullV).matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return std::nullopt;
  const Vector3d p = h.head<3>() / h.w();
  if (a.toCamera(p).z() <= 0.0 || b.toCamera(p).z() <= 0.0) return std::nullopt;
  return p;
}

void triangulateFrames(std::vector<TrackState>& tracks, const std::vector<CameraState>& cams, int fa, int fb) {
  if (fa == fb) return;
  for (auto& t : tracks) {
    if (t.triangulated) continue;
    const Vector2d* xa = t.in(fa);
    const Vector2d* xb = t.in(fb);
    if (!xa || !xb) continue;
    if (const auto p = triangulateTwo(cams[static_cast<std::size_t>(fa)], *xa, cams[static_cast<std::size_t>(fb)], *xb)) {
      t.p_r = *p;
      t.triangulated = true;
    }
  }
}

/// Pose of `frame` from the triangulated tracks it sees, starting from `guess`.
bool solvePnp(const std::vector<TrackState>& tracks, int frame, CameraState& cam, const SfmOptions& o) {
  std::vector<cv::Point3d> world;
  std::vector<cv::Point2d> image;
  for (const auto& t : tracks) {
    if (!t.triangulated) continue;
    if (const Vector2d* x = t.in(frame)) {
      world.emplace_back(t.p_r.x(), t.p_r.y(), t.p_r.z());
      image.emplace_back(x->x(), x->y());
    }
  }
  if (static_cast<int>(world.size()) < o.min_pnp_points) return false;
  cv::Mat R, rvec, tvec;
  cv::eigen2cv(Matrix3d(cam.q_c_r.toRotationMatrix()), R);
  cv::Rodrigues(R, rvec);
  cv::eigen2cv(cam.t_c_r, tvec);
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  if (!cv::solvePnP(world, image, K, cv::noArray(), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE)) return false;
  cv::Rodrigues(rvec, R);
  Matrix3d Re;
  Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(tvec, te);
  if (!Re.allFinite() || !te.allFinite()) return false;
  cam.q_c_r = Eigen::Quaterniond(Re).normalized();
  cam.t_c_r = te;
  cam.known = true;
  return true;
}

struct ReprojectionCost {
  Vector2d x;
  template <typename T>
  bool operator()(const T* q, const T* t, const T* p, T* r) const {
    // q: Eigen order (x, y, z, w)
    const Eigen::Quaternion<T> qq(q[3], q[0], q[1], q[2]);
    const Eigen::Matrix<T, 3, 1> pc = qq * Eigen::Matrix<T, 3, 1>(p[0], p[1], p[2]) + Eigen::Matrix<T, 3, 1>(t[0], t[1], t[2]);
    r[0] = pc[0] / pc[2] - T(x.x());
    r[1] = pc[1] / pc[2] - T(x.y());
    return true;
  }
};

}  // namespace

std::optional<SE3> relativePoseFivePoint(const std::vector<Vector2d>& a, const std::vector<Vector2d>& b, const SfmOptions& o,
                                         int* inliers) {
  if (inliers) *inliers = 0;
  if (a.size() != b.size() || a.size() < 8) return std::nullopt;
  std::vector<cv::Point2d> pa, pb;
  for (std::size_t k = 0; k < a.size(); ++k) {
    pa.emplace_back(a[k].x(), a[k].y());
    pb.emplace_back(b[k].x(), b[k].y());
  }
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat mask;
  // Points of b map into a: x_a ~ R x_b + t, so b is OpenCV's "first" camera.
  const cv::Mat E = cv::findEssentialMat(pb, pa, K, cv::RANSAC, 0.999, o.ransac_threshold_px / kVirtualFocalPx, mask);
  if (E.rows != 3 || E.cols != 3) return std::nullopt;
  cv::Mat R, t;
  const int good = cv::recoverPose(E, pb, pa, K, R, t, mask);
  if (inliers) *inliers = good;
  if (good < o.min_inliers) return std::nullopt;
  Matrix3d Re;
  Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(t, te);
  return SE3(Eigen::Quaterniond(Re).normalized(), te.normalized());
}

std::optional<SfmResult> solveMonoSfm(const std::vector<SfmTrack>& input, int num_frames, const SfmOptions& o) {
  if (num_frames < 3) return std::nullopt;
  const int n = num_frames - 1;
  std::vector<TrackState> tracks;
  for (const auto& t : input)
    if (t.observations.size() >= 2) tracks.push_back({&t, false, Vector3d::Zero()});

  // Reference frame l: the oldest with enough shared tracks and parallax against the newest.
  int l = -1;
  SE3 T_l_n;
  for (int f = 0; f < n && l < 0; ++f) {
    std::vector<Vector2d> a, b;
    double parallax = 0.0;
    for (const auto& t : tracks) {
      const Vector2d* xa = t.in(f);
      const Vector2d* xb = t.in(n);
      if (!xa || !xb) continue;
      a.push_back(*xa);
      b.push_back(*xb);
      parallax += (*xa - *xb).norm();
    }
    if (static_cast<int>(a.size()) < o.min_correspondences) continue;
    if (kVirtualFocalPx * parallax / static_cast<double>(a.size()) < o.min_parallax_px) continue;
    if (const auto T = relativePoseFivePoint(a, b, o)) {
      l = f;
      T_l_n = *T;
    }
  }
  if (l < 0) return std::nullopt;

  std::vector<CameraState> cams(static_cast<std::size_t>(num_frames));
  cams[static_cast<std::size_t>(l)].known = true;
  const SE3 T_n_l = T_l_n.inverse();
  auto& cn = cams[static_cast<std::size_t>(n)];
  cn.known = true;
  cn.q_c_r = T_n_l.quaternion();
  cn.t_c_r = T_n_l.translation();

  triangulateFrames(tracks, cams, l, n);
  for (int f = l + 1; f < n; ++f) {
    cams[static_cast<std::size_t>(f)].q_c_r = cams[static_cast<std::size_t>(f - 1)].q_c_r;
    cams[static_cast<std::size_t>(f)].t_c_r = cams[static_cast<std::size_t>(f - 1)].t_c_r;
    if (!solvePnp(tracks, f, cams[static_cast<std::size_t>(f)], o)) return std::nullopt;
    triangulateFrames(tracks, cams, f, n);
  }
  for (int f = l + 1; f < n; ++f) triangulateFrames(tracks, cams, l, f);
  for (int f = l - 1; f >= 0; --f) {
    cams[static_cast<std::size_t>(f)].q_c_r = cams[static_cast<std::size_t>(f + 1)].q_c_r;
    cams[static_cast<std::size_t>(f)].t_c_r = cams[static_cast<std::size_t>(f + 1)].t_c_r;
    if (!solvePnp(tracks, f, cams[static_cast<std::size_t>(f)], o)) return std::nullopt;
    triangulateFrames(tracks, cams, f, l);
  }
  // The rest: from the first and the last frame that see the track.
  for (auto& t : tracks) {
    if (t.triangulated) continue;
    const auto& [fa, xa] = t.track->observations.front();
    const auto& [fb, xb] = t.track->observations.back();
    if (const auto p = triangulateTwo(cams[static_cast<std::size_t>(fa)], xa, cams[static_cast<std::size_t>(fb)], xb)) {
      t.p_r = *p;
      t.triangulated = true;
    }
  }

  // Bundle adjustment; gauge: frame l's pose, scale: frame n's position.
  std::vector<std::array<double, 4>> q(static_cast<std::size_t>(num_frames));
  std::vector<std::array<double, 3>> tr(static_cast<std::size_t>(num_frames));
  ceres::Problem problem;
  for (int f = 0; f < num_frames; ++f) {
    const auto& c = cams[static_cast<std::size_t>(f)];
    q[static_cast<std::size_t>(f)] = {c.q_c_r.x(), c.q_c_r.y(), c.q_c_r.z(), c.q_c_r.w()};
    tr[static_cast<std::size_t>(f)] = {c.t_c_r.x(), c.t_c_r.y(), c.t_c_r.z()};
  }
  int residuals = 0;
  std::vector<std::array<double, 3>> pts(tracks.size());
  for (std::size_t k = 0; k < tracks.size(); ++k) {
    const auto& t = tracks[k];
    if (!t.triangulated) continue;
    pts[k] = {t.p_r.x(), t.p_r.y(), t.p_r.z()};
    for (const auto& [f, x] : t.track->observations) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 4, 3, 3>(new ReprojectionCost{x}),
                               new ceres::HuberLoss(3.0 / kVirtualFocalPx), q[static_cast<std::size_t>(f)].data(),
                               tr[static_cast<std::size_t>(f)].data(), pts[k].data());
      ++residuals;
    }
  }
  if (residuals < 2 * o.min_correspondences) return std::nullopt;
  for (int f = 0; f < num_frames; ++f) {
    if (!problem.HasParameterBlock(q[static_cast<std::size_t>(f)].data())) return std::nullopt;  // a frame sees nothing
    problem.SetManifold(q[static_cast<std::size_t>(f)].data(), new ceres::EigenQuaternionManifold);
  }
  problem.SetParameterBlockConstant(q[static_cast<std::size_t>(l)].data());
  problem.SetParameterBlockConstant(tr[static_cast<std::size_t>(l)].data());
  problem.SetParameterBlockConstant(tr[static_cast<std::size_t>(n)].data());
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = 50;
  so.max_solver_time_in_seconds = 0.5;
  so.function_tolerance = o.ba_function_tolerance;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  SfmResult out;
  out.reference_frame = l;
  double sq = 0.0;
  int count = 0;
  for (std::size_t k = 0; k < tracks.size(); ++k) {
    if (!tracks[k].triangulated) continue;
    const Vector3d p(pts[k][0], pts[k][1], pts[k][2]);
    bool in_front = true;
    for (const auto& [f, x] : tracks[k].track->observations) {
      const auto& qf = q[static_cast<std::size_t>(f)];
      const auto& tf = tr[static_cast<std::size_t>(f)];
      const Vector3d pc = Eigen::Quaterniond(qf[3], qf[0], qf[1], qf[2]) * p + Vector3d(tf[0], tf[1], tf[2]);
      if (pc.z() <= 0.0) {
        in_front = false;
        continue;
      }
      sq += (pc.head<2>() / pc.z() - x).squaredNorm();
      ++count;
    }
    if (in_front) out.points_r[tracks[k].track->id] = p;
  }
  out.rms_px = count > 0 ? kVirtualFocalPx * std::sqrt(sq / count) : 1e9;
  if (!(out.rms_px <= o.max_ba_rms_px)) return std::nullopt;
  for (int f = 0; f < num_frames; ++f) {
    const auto& qf = q[static_cast<std::size_t>(f)];
    const auto& tf = tr[static_cast<std::size_t>(f)];
    const SE3 T_c_r(Eigen::Quaterniond(qf[3], qf[0], qf[1], qf[2]).normalized(), Vector3d(tf[0], tf[1], tf[2]));
    out.T_r_C.push_back(T_c_r.inverse());
  }
  return out;
}

}  // namespace dlvins::init
