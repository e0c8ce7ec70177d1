#include "dlvins/estimator/feature_manager.h"
#include "dlvins/core/virtual_focal.h"

#include <Eigen/SVD>

namespace dlvins::estimator {

bool FeatureManager::addFrame(int frame_index, const frontend::FeatureFrame& f, double td,
                              const std::vector<std::vector<std::optional<Eigen::Matrix2d>>>& covariances) {
  const auto covarianceOf = [&](std::size_t c, std::size_t k) -> std::optional<Eigen::Matrix2d> {
    return c < covariances.size() && k < covariances[c].size() ? covariances[c][k] : std::nullopt;
  };
  std::map<std::uint64_t, std::size_t> right;  // id -> index in cam1
  if (f.cameras.size() > 1)
    for (std::size_t k = 0; k < f.cameras[1].size(); ++k) right[f.cameras[1].ids[k]] = k;
  int continued = 0;
  const auto& c0 = f.cameras.at(0);
  for (std::size_t k = 0; k < c0.size(); ++k) {
    FeatureObservation obs;
    obs.cam0.point = Eigen::Vector3d(c0.normalized[k].x(), c0.normalized[k].y(), 1.0);
    obs.cam0.velocity = c0.velocities[k];
    obs.cam0.td = td;
    obs.cam0.covariance = covarianceOf(0, k);
    const auto r = right.find(c0.ids[k]);
    if (r != right.end()) {
      obs.stereo = true;
      const auto& n = f.cameras[1].normalized[r->second];
      obs.cam1.point = Eigen::Vector3d(n.x(), n.y(), 1.0);
      obs.cam1.velocity = f.cameras[1].velocities[r->second];
      obs.cam1.td = td;
      obs.cam1.covariance = covarianceOf(1, r->second);
    }
    auto it = landmarks_.find(c0.ids[k]);
    if (it == landmarks_.end()) {
      Landmark l;
      l.id = c0.ids[k];
      l.start_frame = frame_index;
      l.observations.push_back(obs);
      landmarks_.emplace(l.id, std::move(l));
    } else if (it->second.endFrame() == frame_index - 1) {
      // The previous observation's velocity (a backward difference, half a frame late) becomes
      // the central difference now that the next image is here (same-length intervals).
      FeatureObservation& last = it->second.observations.back();
      if (last.cam0.velocity != Eigen::Vector2d::Zero() && obs.cam0.velocity != Eigen::Vector2d::Zero())
        last.cam0.velocity = 0.5 * (last.cam0.velocity + obs.cam0.velocity);
      if (last.stereo && obs.stereo && last.cam1.velocity != Eigen::Vector2d::Zero() &&
          obs.cam1.velocity != Eigen::Vector2d::Zero())
        last.cam1.velocity = 0.5 * (last.cam1.velocity + obs.cam1.velocity);
      it->second.observations.push_back(obs);
      ++continued;
    } else {
      // A gap in the observations (e.g. after a dropped frame): restart the landmark here.
      Landmark l;
      l.id = c0.ids[k];
      l.start_frame = frame_index;
      l.observations.push_back(obs);
      it->second = std::move(l);
    }
  }
  if (frame_index < 2 || continued < options_.min_tracked_for_keyframe) {
    last_parallax_px_ = 0.0;
    return true;
  }
  // Parallax between frames index-2 and index-1 of the landmarks seen in both (VINS's rule).
  double sum = 0.0;
  int n = 0;
  for (const auto& [id, l] : landmarks_) {
    if (l.start_frame > frame_index - 2 || l.endFrame() < frame_index - 1) continue;
    const auto& a = l.observations[static_cast<std::size_t>(frame_index - 2 - l.start_frame)].cam0.point;
    const auto& b = l.observations[static_cast<std::size_t>(frame_index - 1 - l.start_frame)].cam0.point;
    sum += (a.head<2>() - b.head<2>()).norm();
    ++n;
  }
  last_parallax_px_ = n > 0 ? kVirtualFocalPx * sum / n : 0.0;
  return n == 0 || last_parallax_px_ >= options_.min_parallax_px;
}

std::optional<Eigen::Vector3d> triangulateDlt(const std::vector<SE3>& T_W_C, const std::vector<Eigen::Vector3d>& pts) {
  if (T_W_C.size() < 2 || T_W_C.size() != pts.size()) return std::nullopt;
  Eigen::MatrixXd A(2 * T_W_C.size(), 4);
  for (std::size_t k = 0; k < T_W_C.size(); ++k) {
    const Eigen::Matrix4d T_C_W = T_W_C[k].inverse().matrix();
    const Eigen::Vector3d x = pts[k] / pts[k].z();
    A.row(static_cast<Eigen::Index>(2 * k)) = x.x() * T_C_W.row(2) - T_C_W.row(0);
    A.row(static_cast<Eigen::Index>(2 * k + 1)) = x.y() * T_C_W.row(2) - T_C_W.row(1);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return std::nullopt;
  const Eigen::Vector3d p = h.head<3>() / h.w();
  for (const auto& T : T_W_C)
    if ((T.inverse() * p).z() <= 0.0) return std::nullopt;
  return p;
}

void FeatureManager::triangulate(const std::vector<SE3>& T_W_C0, const SE3& T_C0_C1) {
  for (auto& [id, l] : landmarks_) {
    if (l.inverse_depth > 0.0) continue;
    const auto& first = l.observations.front();
    const SE3& anchor = T_W_C0[static_cast<std::size_t>(l.start_frame)];
    std::optional<Eigen::Vector3d> p_W;
    if (first.stereo) p_W = triangulateDlt({anchor, anchor * T_C0_C1}, {first.cam0.point, first.cam1.point});
    if (!p_W && l.observations.size() >= 2) {
      std::vector<SE3> poses;
      std::vector<Eigen::Vector3d> pts;
      for (std::size_t k = 0; k < l.observations.size(); ++k) {
        poses.push_back(T_W_C0[static_cast<std::size_t>(l.start_frame) + k]);
        pts.push_back(l.observations[k].cam0.point);
      }
      p_W = triangulateDlt(poses, pts);
    }
    if (!p_W) continue;
    const double depth = (anchor.inverse() * *p_W).z();
    if (depth >= options_.min_depth_m && depth <= options_.max_depth_m) l.inverse_depth = 1.0 / depth;
  }
}

void FeatureManager::removeOldest(const SE3& T_W_C0_old, const SE3& T_W_C0_new) {
  dropOldestFrame(&T_W_C0_old, &T_W_C0_new);
}

void FeatureManager::removeOldestWithoutDepth() { dropOldestFrame(nullptr, nullptr); }

void FeatureManager::dropOldestFrame(const SE3* T_W_C0_old, const SE3* T_W_C0_new) {
  // With poses, landmarks keep their depth (re-anchored in the next frame) and need two
  // observations to stay useful; without, depths are dropped and any observation keeps them.
  const std::size_t keep_min = T_W_C0_old ? 2 : 1;
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& l = it->second;
    if (l.start_frame != 0) {
      --l.start_frame;
      ++it;
      continue;
    }
    const Eigen::Vector3d p_old = l.observations.front().cam0.point;
    l.observations.erase(l.observations.begin());
    if (l.observations.size() < keep_min) {
      it = landmarks_.erase(it);
      continue;
    }
    if (!T_W_C0_old) {
      l.inverse_depth = -1.0;
    } else if (l.inverse_depth > 0.0) {
      const Eigen::Vector3d p_W = *T_W_C0_old * (p_old / l.inverse_depth);
      const double depth = (T_W_C0_new->inverse() * p_W).z();
      l.inverse_depth = depth > options_.min_depth_m ? 1.0 / depth : -1.0;
    }
    ++it;
  }
}

void FeatureManager::removeSecondNewest(int newest_index) {
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& l = it->second;
    if (l.start_frame == newest_index) {
      l.start_frame = newest_index - 1;  // it started in the newest frame, which moves down
      ++it;
      continue;
    }
    const int second = newest_index - 1;
    if (l.endFrame() >= second) {
      const int erased = second - l.start_frame;
      if (erased == 0) l.inverse_depth = -1.0;  // its anchor is gone: triangulate again
      l.observations.erase(l.observations.begin() + erased);
      if (l.observations.empty()) {
        it = landmarks_.erase(it);
        continue;
      }
    }
    ++it;
  }
}

void FeatureManager::remove(const std::vector<std::uint64_t>& ids) {
  for (const auto id : ids) landmarks_.erase(id);
}

std::size_t FeatureManager::usableCount(int min_observations) const {
  std::size_t n = 0;
  for (const auto& [id, l] : landmarks_) n += static_cast<int>(l.observations.size()) >= min_observations;
  return n;
}

}  // namespace dlvins::estimator
