#include "dlvins/frontend/track/lk_tracker.h"

#include <chrono>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/core/virtual_focal.h"

namespace dlvins::frontend {
namespace {

cv::Mat wrap(const Image8U& image) {
  return cv::Mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.pixels.data()));
}

std::vector<cv::Point2f> toCv(const std::vector<Eigen::Vector2f>& pts) {
  std::vector<cv::Point2f> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.emplace_back(p.x(), p.y());
  return out;
}

}  // namespace

void describeOptions(config::OptionScope& s, LkOptions& o) {
  s.add("window_px", o.window_px, "LK window side (lk tracker) [px]").atLeast(5).oddValue();
  s.add("pyramid_levels", o.pyramid_levels, "LK pyramid levels above the base (lk tracker)").atLeast(0).atMost(8);
  s.add("fb_threshold_px", o.fb_threshold_px, "forward-backward disagreement that drops a track (lk tracker) [px]")
      .greaterThan(0.0);
  s.add("stereo_depth_guess_m", o.stereo_depth_guess_m, "depth where the cam1 search starts (lk tracker) [m]")
      .greaterThan(0.0);
  s.add("stereo_epipolar_px", o.stereo_epipolar_px,
        "stereo epipolar gate (lk tracker) [px on the virtual focal], 0 = off")
      .atLeast(0.0);
}

// LK pyramids with Scharr derivatives, built once per image and reused by every LK call that
// reads the image (cam0's serves the next frame as the previous one): a call given plain images
// builds both pyramids and the derivatives itself, 8 pyramids per stereo frame.
struct LkTracker::Pyramids {
  std::vector<cv::Mat> levels;
};

LkTracker::LkTracker(std::vector<camera::CameraCalibration> cameras, std::unique_ptr<Extractor> extractor,
                     std::unique_ptr<Verifier> verifier, const TrackerOptions& options, const LkOptions& lk)
    : extractor_(std::move(extractor)),
      verifier_(std::move(verifier)),
      lk_(lk),
      book_(std::move(cameras), options),
      prev_(std::make_unique<Pyramids>()),
      cur_(std::make_unique<Pyramids>()),
      right_(std::make_unique<Pyramids>()) {
  config::validateOptions("tracker", lk_);
  if (!extractor_) throw InputError("the LK tracker needs an extractor", {"", 0, "--extractor"});
}

LkTracker::LkTracker(std::vector<camera::CameraCalibration> cameras, std::unique_ptr<Extractor> extractor,
                     const TrackerOptions& options, const LkOptions& lk)
    : LkTracker(std::move(cameras), std::move(extractor), makeVerifier(VerifierOptions{}), options, lk) {}

LkTracker::~LkTracker() = default;

std::vector<bool> LkTracker::trackForwardBackward(const Pyramids& from, const Pyramids& to,
                                                  const std::vector<Eigen::Vector2f>& from_pts,
                                                  std::vector<Eigen::Vector2f>& to_pts, bool guess) const {
  const cv::Size win(lk_.window_px, lk_.window_px);
  const auto criteria = cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  const std::vector<cv::Point2f> a = toCv(from_pts);
  std::vector<cv::Point2f> b = guess ? toCv(to_pts) : std::vector<cv::Point2f>{}, back = a;
  std::vector<uchar> status, back_status;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(from.levels, to.levels, a, b, status, err, win, lk_.pyramid_levels, criteria,
                           guess ? cv::OPTFLOW_USE_INITIAL_FLOW : 0);
  cv::calcOpticalFlowPyrLK(to.levels, from.levels, b, back, back_status, err, win, lk_.pyramid_levels, criteria,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<bool> ok(a.size());
  to_pts.resize(a.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    to_pts[k] = {b[k].x, b[k].y};
    ok[k] = status[k] && back_status[k] && !(cv::norm(back[k] - a[k]) > lk_.fb_threshold_px);
  }
  return ok;
}

FeatureFrame LkTracker::track(Timestamp t_ns, std::uint64_t seq, const std::vector<const Image8U*>& images) {
  const auto& cameras = book_.cameras();
  book_.checkImages(images);
  const int width = images[0]->width, height = images[0]->height;
  const cv::Size win(lk_.window_px, lk_.window_px);
  const auto pyramid = [&](const Image8U& img, Pyramids& pyr) {
    cv::buildOpticalFlowPyramid(wrap(img), pyr.levels, win, lk_.pyramid_levels, true, cv::BORDER_REFLECT_101,
                                cv::BORDER_CONSTANT, false);
  };
  pyramid(*images[0], *cur_);
  const camera::CameraModel& cam0 = book_.camera(0);
  auto& tracks = book_.tracks();
  FrontendStats stats;

  // 1. Temporal tracking, forward-backward checked.
  if (book_.hasPrevious() && !tracks.empty()) {
    std::vector<Eigen::Vector2f> prev_pts, next_pts;
    for (const auto& t : tracks) prev_pts.push_back(t.px);
    const std::vector<bool> ok = trackForwardBackward(*prev_, *cur_, prev_pts, next_pts, false);
    std::vector<TrackBook::Track> kept;
    std::vector<Eigen::Vector2f> kept_prev;
    for (std::size_t k = 0; k < tracks.size(); ++k) {
      if (!ok[k] || !book_.inside(next_pts[k], width, height)) continue;
      TrackBook::Track t = tracks[k];
      t.px = next_pts[k];
      ++t.length;
      t.covariance.reset();  // a flow track: its detection's covariance no longer applies
      kept.push_back(t);
      kept_prev.push_back(prev_pts[k]);
    }
    // 2. Geometric verification on undistorted bearings.
    if (verifier_) {
      std::vector<Eigen::Vector3d> a(kept.size()), b(kept.size());
      std::vector<bool> valid(kept.size(), true);
      for (std::size_t k = 0; k < kept.size(); ++k) {
        valid[k] = cam0.unproject(kept_prev[k].cast<double>(), a[k]) && a[k].z() > 1e-3 &&
                   cam0.unproject(kept[k].px.cast<double>(), b[k]) && b[k].z() > 1e-3;
        if (!valid[k]) a[k] = b[k] = Eigen::Vector3d::UnitZ();
      }
      stats.temporal_matches = static_cast<int>(kept.size());
      const std::vector<bool> inliers = verifier_->inliers(a, b);
      if (inliers.size() == kept.size()) {
        std::vector<TrackBook::Track> filtered;
        for (std::size_t k = 0; k < kept.size(); ++k)
          if (inliers[k] && valid[k]) filtered.push_back(kept[k]);
        stats.temporal_rejected = stats.temporal_matches - static_cast<int>(filtered.size());
        kept = std::move(filtered);
      }
    }
    tracks = std::move(kept);
  }

  // 3. Spacing, then new keypoints where the mask allows, up to the cap.
  const Mask& mask = book_.spaceTracks(width, height);
  if (const int wanted = book_.wanted(); wanted > 0) {
    const auto t_extract = std::chrono::steady_clock::now();
    const Keypoints detected = extractor_->extract(*images[0], wanted, &mask);
    stats.extract_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_extract).count();
    stats.detected = static_cast<int>(detected.size());
    stats.new_tracks = book_.addDetections(detected, width, height);
  }

  // 4. cam0, then the stereo partner.
  FeatureFrame frame = book_.beginFrame(t_ns, seq, images.size());
  book_.addCam0(frame);
  if (book_.options().stereo && images.size() > 1 && !tracks.empty()) {
    const SE3 T_C1_C0 = cameras[1].T_B_C.inverse() * cameras[0].T_B_C;
    const Eigen::Matrix3d E = so3::hat(T_C1_C0.translation()) * T_C1_C0.rotation();
    std::vector<Eigen::Vector2f> left_pts, right_pts;
    for (std::size_t k = 0; k < tracks.size(); ++k) {
      left_pts.push_back(tracks[k].px);
      // Initial guess: the point at the guessed depth seen through cam1's calibration.
      Eigen::Vector2d guess = tracks[k].px.cast<double>();
      const Eigen::Vector3d p1 = T_C1_C0 * (lk_.stereo_depth_guess_m * frame.cameras[0].bearings[k]);
      Eigen::Vector2d uv;
      if (cameras[1].model->project(p1, uv) && cameras[1].model->inImage(uv)) guess = uv;
      right_pts.push_back(guess.cast<float>());
    }
    pyramid(*images[1], *right_);
    const std::vector<bool> ok = trackForwardBackward(*cur_, *right_, left_pts, right_pts, true);
    for (std::size_t k = 0; k < tracks.size(); ++k) {
      if (!ok[k] || !book_.inside(right_pts[k], images[1]->width, images[1]->height)) continue;
      ++stats.stereo_matches;
      if (lk_.stereo_epipolar_px > 0.0) {
        Eigen::Vector3d b1;
        if (!cameras[1].model->unproject(right_pts[k].cast<double>(), b1) || b1.z() <= 1e-3) continue;
        const Eigen::Vector3d line = E * frame.cameras[0].bearings[k];
        const double dist = kVirtualFocalPx * std::abs((b1 / b1.z()).dot(line)) / line.head<2>().norm();
        if (dist > lk_.stereo_epipolar_px) {
          ++stats.stereo_epipolar;
          continue;
        }
      }
      book_.addObservation(frame, 1, tracks[k], right_pts[k]);
    }
  }
  frame.stats = stats;
  book_.endFrame(frame);
  std::swap(prev_, cur_);  // the buffers are reused by the next frame
  return frame;
}

}  // namespace dlvins::frontend
