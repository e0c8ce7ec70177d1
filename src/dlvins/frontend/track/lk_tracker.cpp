#include "dlvins/frontend/track/lk_tracker.h"

#include <algorithm>
#include <numeric>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"

namespace dlvins::frontend {
namespace {

cv::Mat wrap(const Image8U& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
}

struct Track {
  std::uint64_t id;
  cv::Point2f px;
  int length;
  float score;
};

}  // namespace

void LkTrackerOptions::validate() const {
  if (max_features < 1) throw InputError("must be >= 1", {"", 0, "max_features"});
  if (min_distance_px < 0.0) throw InputError("must be >= 0", {"", 0, "min_distance_px"});
  if (window_px < 5 || window_px % 2 == 0) throw InputError("must be odd and >= 5", {"", 0, "window_px"});
  if (pyramid_levels < 0 || pyramid_levels > 8) throw InputError("must be in [0, 8]", {"", 0, "pyramid_levels"});
  if (fb_threshold_px <= 0.0) throw InputError("must be > 0", {"", 0, "fb_threshold_px"});
}

struct LkTracker::State {
  bool has_previous = false;
  Timestamp t_prev = 0;
  // LK pyramids with Scharr derivatives, built once per image and reused by every LK call that
  // reads the image (cam0's serves the next frame as the previous one): a call given plain
  // images builds both pyramids and the derivatives itself, 8 pyramids per stereo frame.
  std::vector<cv::Mat> prev_pyr, cur_pyr, right_pyr;
  std::vector<Track> tracks;
  std::uint64_t next_id = 0;
  // Normalized coordinates of each id in the previous frame, per camera, for velocities.
  std::vector<std::map<std::uint64_t, Eigen::Vector2d>> prev_normalized;
};

LkTracker::LkTracker(std::vector<camera::CameraCalibration> cameras, std::unique_ptr<Extractor> extractor,
                     const LkTrackerOptions& options)
    : cameras_(std::move(cameras)), extractor_(std::move(extractor)), options_(options),
      state_(std::make_unique<State>()) {
  options_.validate();
  if (cameras_.empty()) throw InputError("no cameras", {"", 0, "cameras"});
  state_->prev_normalized.resize(cameras_.size());
}

LkTracker::~LkTracker() = default;

FeatureFrame LkTracker::process(Timestamp t_ns, std::uint64_t seq, const std::vector<const Image8U*>& images) {
  if (images.empty() || images.size() > cameras_.size())
    throw InputError(fmt::format("{} images for {} cameras", images.size(), cameras_.size()), {"", 0, "images"});
  for (std::size_t c = 0; c < images.size(); ++c) {
    const auto& m = *cameras_[c].model;
    if (images[c]->width != m.width() || images[c]->height != m.height() || images[c]->channels != 1)
      throw InputError(fmt::format("camera {} image is {}x{}x{}, calibration says {}x{} grey", c, images[c]->width,
                                   images[c]->height, images[c]->channels, m.width(), m.height()),
                       {"", 0, "images"});
  }
  State& s = *state_;
  const cv::Mat cur = wrap(*images[0]);
  const cv::Size win(options_.window_px, options_.window_px);
  const auto pyramid = [&](const cv::Mat& img, std::vector<cv::Mat>& pyr) {
    cv::buildOpticalFlowPyramid(img, pyr, win, options_.pyramid_levels, true, cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT,
                                false);
  };
  pyramid(cur, s.cur_pyr);
  const auto criteria = cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  const auto inside = [&](const cv::Point2f& p, const cv::Mat& img) {
    const float b = static_cast<float>(options_.border_px);
    return p.x >= b && p.y >= b && p.x < static_cast<float>(img.cols) - b && p.y < static_cast<float>(img.rows) - b;
  };
  const camera::CameraModel& cam0 = *cameras_[0].model;

  // 1. Temporal tracking, forward-backward checked.
  if (s.has_previous && !s.tracks.empty()) {
    std::vector<cv::Point2f> prev_pts, next_pts, back_pts;
    for (const auto& t : s.tracks) prev_pts.push_back(t.px);
    std::vector<uchar> status, back_status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(s.prev_pyr, s.cur_pyr, prev_pts, next_pts, status, err, win, options_.pyramid_levels,
                             criteria);
    back_pts = prev_pts;
    cv::calcOpticalFlowPyrLK(s.cur_pyr, s.prev_pyr, next_pts, back_pts, back_status, err, win, options_.pyramid_levels,
                             criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
    std::vector<Track> kept;
    std::vector<cv::Point2f> kept_prev;
    for (std::size_t k = 0; k < s.tracks.size(); ++k) {
      if (!status[k] || !back_status[k] || !inside(next_pts[k], cur)) continue;
      if (cv::norm(back_pts[k] - prev_pts[k]) > options_.fb_threshold_px) continue;
      Track t = s.tracks[k];
      t.px = next_pts[k];
      ++t.length;
      kept.push_back(t);
      kept_prev.push_back(prev_pts[k]);
    }
    // 2. Fundamental-matrix RANSAC on undistorted points (on a virtual 460 px focal plane).
    if (options_.ransac && kept.size() >= 8) {
      std::vector<cv::Point2f> a, b;
      std::vector<bool> valid(kept.size(), true);
      for (std::size_t k = 0; k < kept.size(); ++k) {
        Eigen::Vector3d fa, fb;
        valid[k] = cam0.unproject({kept_prev[k].x, kept_prev[k].y}, fa) && fa.z() > 1e-3 &&
                   cam0.unproject({kept[k].px.x, kept[k].px.y}, fb) && fb.z() > 1e-3;
        if (!valid[k]) {
          fa = fb = Eigen::Vector3d::UnitZ();
        }
        a.emplace_back(static_cast<float>(460.0 * fa.x() / fa.z()), static_cast<float>(460.0 * fa.y() / fa.z()));
        b.emplace_back(static_cast<float>(460.0 * fb.x() / fb.z()), static_cast<float>(460.0 * fb.y() / fb.z()));
      }
      std::vector<uchar> inliers;
      cv::findFundamentalMat(a, b, cv::FM_RANSAC, options_.ransac_threshold_px, 0.99, inliers);
      if (inliers.size() == kept.size()) {
        std::vector<Track> filtered;
        for (std::size_t k = 0; k < kept.size(); ++k)
          if (inliers[k] && valid[k]) filtered.push_back(kept[k]);
        kept = std::move(filtered);
      }
    }
    s.tracks = std::move(kept);
  } else if (!s.has_previous) {
    s.tracks.clear();
  }

  // 3. Longest tracks first; drop tracks crowding a longer one; mask around the survivors.
  std::stable_sort(s.tracks.begin(), s.tracks.end(), [](const Track& a, const Track& b) { return a.length > b.length; });
  Mask mask;
  mask.width = cur.cols;
  mask.height = cur.rows;
  mask.pixels.assign(static_cast<std::size_t>(cur.cols) * cur.rows, 255);
  cv::Mat mask_mat = wrap(mask);
  const int radius = static_cast<int>(options_.min_distance_px);
  {
    std::vector<Track> spaced;
    for (const auto& t : s.tracks) {
      if (mask_mat.at<uchar>(cvRound(t.px.y), cvRound(t.px.x)) == 0) continue;
      spaced.push_back(t);
      cv::circle(mask_mat, t.px, radius, 0, -1);
    }
    s.tracks = std::move(spaced);
  }

  // 4. New keypoints where the mask allows, up to the cap.
  const int wanted = options_.max_features - static_cast<int>(s.tracks.size());
  if (wanted > 0) {
    const Keypoints kp = extractor_->extract(*images[0], wanted, &mask);
    for (std::size_t k = 0; k < kp.size(); ++k) {
      const cv::Point2f p(static_cast<float>(kp.px[k].x()), static_cast<float>(kp.px[k].y()));
      if (!inside(p, cur)) continue;
      s.tracks.push_back({s.next_id++, p, 1, kp.scores[k]});
    }
  }

  // 5. Fill cam0, then the stereo partner.
  FeatureFrame frame;
  frame.t_ns = t_ns;
  frame.seq = seq;
  frame.cameras.resize(images.size());
  const double dt = s.has_previous ? toSeconds(t_ns - s.t_prev) : 0.0;
  const auto add = [&](std::size_t c, const Track& t, const cv::Point2f& px) {
    Eigen::Vector3d bearing;
    if (!cameras_[c].model->unproject({px.x, px.y}, bearing) || bearing.z() <= 1e-3) return false;
    CameraFeatures& f = frame.cameras[c];
    const Eigen::Vector2d n = bearing.head<2>() / bearing.z();
    const auto prev = s.prev_normalized[c].find(t.id);
    f.ids.push_back(t.id);
    f.keypoints_px.emplace_back(px.x, px.y);
    f.bearings.push_back(bearing);
    f.normalized.push_back(n);
    f.velocities.push_back(prev != s.prev_normalized[c].end() && dt > 0.0 ? Eigen::Vector2d((n - prev->second) / dt)
                                                                           : Eigen::Vector2d::Zero());
    f.scores.push_back(t.score);
    f.track_lengths.push_back(t.length);
    return true;
  };
  {
    std::vector<Track> valid;
    for (const auto& t : s.tracks)
      if (add(0, t, t.px)) valid.push_back(t);
    s.tracks = std::move(valid);
  }
  if (options_.stereo && images.size() > 1 && !s.tracks.empty()) {
    const cv::Mat right = wrap(*images[1]);
    const SE3 T_C1_C0 = cameras_[1].T_B_C.inverse() * cameras_[0].T_B_C;
    const Eigen::Matrix3d E = so3::hat(T_C1_C0.translation()) * T_C1_C0.rotation();
    std::vector<cv::Point2f> left_pts, right_pts, back_pts;
    for (std::size_t k = 0; k < s.tracks.size(); ++k) {
      left_pts.push_back(s.tracks[k].px);
      // Initial guess: the point at the guessed depth seen through cam1's calibration.
      Eigen::Vector2d guess(s.tracks[k].px.x, s.tracks[k].px.y);
      const Eigen::Vector3d p1 = T_C1_C0 * (options_.stereo_depth_guess_m * frame.cameras[0].bearings[k]);
      Eigen::Vector2d uv;
      if (cameras_[1].model->project(p1, uv) && cameras_[1].model->inImage(uv)) guess = uv;
      right_pts.emplace_back(static_cast<float>(guess.x()), static_cast<float>(guess.y()));
    }
    std::vector<uchar> status, back_status;
    std::vector<float> err;
    pyramid(right, s.right_pyr);
    cv::calcOpticalFlowPyrLK(s.cur_pyr, s.right_pyr, left_pts, right_pts, status, err, win, options_.pyramid_levels,
                             criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
    back_pts = left_pts;
    cv::calcOpticalFlowPyrLK(s.right_pyr, s.cur_pyr, right_pts, back_pts, back_status, err, win, options_.pyramid_levels,
                             criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
    for (std::size_t k = 0; k < s.tracks.size(); ++k) {
      if (!status[k] || !back_status[k] || !inside(right_pts[k], right)) continue;
      if (cv::norm(back_pts[k] - left_pts[k]) > options_.fb_threshold_px) continue;
      if (options_.stereo_epipolar_px > 0.0) {
        Eigen::Vector3d b1;
        if (!cameras_[1].model->unproject({right_pts[k].x, right_pts[k].y}, b1) || b1.z() <= 1e-3) continue;
        const Eigen::Vector3d line = E * frame.cameras[0].bearings[k];
        const double dist = 460.0 * std::abs((b1 / b1.z()).dot(line)) / line.head<2>().norm();
        if (dist > options_.stereo_epipolar_px) continue;
      }
      add(1, s.tracks[k], right_pts[k]);
    }
  }
  if (static_cast<int>(frame.cameras[0].size()) < options_.min_tracks)
    frame.failure = fmt::format("too few tracks: {}", frame.cameras[0].size());

  // 6. Remember this frame.
  std::swap(s.prev_pyr, s.cur_pyr);  // the buffers are reused by the next frame
  s.t_prev = t_ns;
  s.has_previous = true;
  for (std::size_t c = 0; c < frame.cameras.size(); ++c) {
    s.prev_normalized[c].clear();
    for (std::size_t k = 0; k < frame.cameras[c].size(); ++k)
      s.prev_normalized[c][frame.cameras[c].ids[k]] = frame.cameras[c].normalized[k];
  }
  return frame;
}

}  // namespace dlvins::frontend
