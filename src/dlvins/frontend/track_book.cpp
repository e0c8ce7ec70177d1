#include "dlvins/frontend/track_book.h"

#include <algorithm>
#include <limits>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"

namespace dlvins::frontend {

void describeOptions(config::OptionScope& s, TrackerOptions& o) {
  s.add("max_features", o.max_features, "keypoint cap per frame (cam0)").atLeast(1);
  s.add("min_distance_px", o.min_distance_px, "new keypoints keep this far from live tracks [px]").atLeast(0.0);
  s.add("border_px", o.border_px, "tracks nearer the image edge are dropped [px]").atLeast(0);
  s.add("min_tracks", o.min_tracks, "fewer cam0 tracks are reported as a front-end failure").atLeast(0);
  s.add("stereo", o.stereo, "track into cam1 when the mode has it");
  s.add("match_candidates", o.match_candidates,
        "matching trackers: keypoints detected per frame to match against, 0 = max_features")
      .atLeast(0);
}

TrackBook::TrackBook(std::vector<camera::CameraCalibration> cameras, const TrackerOptions& options)
    : cameras_(std::move(cameras)), options_(options) {
  config::validateOptions("tracker", options_);
  if (cameras_.empty()) throw InputError("no cameras", {"", 0, "cameras"});
  prev_normalized_.resize(cameras_.size());
}

void TrackBook::checkImages(const std::vector<const Image8U*>& images) const {
  if (images.empty() || images.size() > cameras_.size())
    throw InputError(fmt::format("{} images for {} cameras", images.size(), cameras_.size()), {"", 0, "images"});
  for (std::size_t c = 0; c < images.size(); ++c) {
    const auto& m = *cameras_[c].model;
    if (images[c]->width != m.width() || images[c]->height != m.height() || images[c]->channels != 1)
      throw InputError(fmt::format("camera {} image is {}x{}x{}, calibration says {}x{} grey", c, images[c]->width,
                                   images[c]->height, images[c]->channels, m.width(), m.height()),
                       {"", 0, "images"});
  }
}

bool TrackBook::inside(const Eigen::Vector2f& p, int width, int height) const {
  const float b = static_cast<float>(options_.border_px);
  return p.x() >= b && p.y() >= b && p.x() < static_cast<float>(width) - b && p.y() < static_cast<float>(height) - b;
}

const Mask& TrackBook::spaceTracks(int width, int height) {
  std::stable_sort(tracks_.begin(), tracks_.end(), [](const Track& a, const Track& b) { return a.length > b.length; });
  mask_.width = width;
  mask_.height = height;
  // New keypoints only where cam0's validity mask allows (reader.mask.cam0), away from live tracks.
  const auto& valid = cameras_[0].mask;
  if (valid && valid->width == width && valid->height == height) {
    mask_.pixels.resize(valid->pixels.size());
    for (std::size_t i = 0; i < valid->pixels.size(); ++i) mask_.pixels[i] = valid->pixels[i] != 0 ? 255 : 0;
  } else {
    mask_.pixels.assign(static_cast<std::size_t>(width) * height, 255);
  }
  cv::Mat mask(height, width, CV_8UC1, mask_.pixels.data());
  const int radius = static_cast<int>(options_.min_distance_px);
  std::vector<Track> spaced;
  for (const auto& t : tracks_) {
    const cv::Point2f p(t.px.x(), t.px.y());
    // Clamped: with border_px = 0 a track may round onto the row / column past the last one.
    const int x = std::clamp(cvRound(p.x), 0, width - 1), y = std::clamp(cvRound(p.y), 0, height - 1);
    if (mask.at<uchar>(y, x) == 0) continue;
    spaced.push_back(t);
    cv::circle(mask, p, radius, 0, -1);
  }
  tracks_ = std::move(spaced);
  return mask_;
}

int TrackBook::addDetections(const Keypoints& kp, int width, int height, const std::vector<bool>* allowed) {
  int added = 0;
  for (std::size_t k = 0; k < kp.size(); ++k) {
    if (allowed && !(*allowed)[k]) continue;
    const Eigen::Vector2f p(static_cast<float>(kp.px[k].x()), static_cast<float>(kp.px[k].y()));
    if (!inside(p, width, height) || !cameras_[0].usable(p.x(), p.y())) continue;
    Track t{next_id_++, p, 1, kp.scores[k], {}, 0.0f, 0.0f, std::nullopt};
    if (kp.descriptors.cols() > 0) t.descriptor = kp.descriptors.row(static_cast<Eigen::Index>(k)).transpose();
    if (k < kp.scales.size()) t.scale = kp.scales[k];
    if (k < kp.orientations.size()) t.orientation = kp.orientations[k];
    if (k < kp.covariances.size()) t.covariance = kp.covariances[k];
    tracks_.push_back(std::move(t));
    ++added;
  }
  return added;
}

FeatureFrame TrackBook::beginFrame(Timestamp t_ns, std::uint64_t seq, std::size_t cameras) const {
  FeatureFrame frame;
  frame.t_ns = t_ns;
  frame.seq = seq;
  frame.cameras.resize(cameras);
  return frame;
}

bool TrackBook::addObservation(FeatureFrame& frame, std::size_t c, const Track& t, const Eigen::Vector2f& px,
                               const std::optional<Eigen::Matrix2f>& covariance) const {
  Eigen::Vector3d bearing;
  if (!cameras_[c].usable(px.x(), px.y())) return false;  // outside the camera's validity mask
  if (!cameras_[c].model->unproject({px.x(), px.y()}, bearing) || bearing.z() <= 1e-3) return false;
  CameraFeatures& f = frame.cameras[c];
  const Eigen::Vector2d n = bearing.head<2>() / bearing.z();
  const auto prev = prev_normalized_[c].find(t.id);
  const double dt = has_previous_ ? toSeconds(frame.t_ns - t_prev_) : 0.0;
  f.ids.push_back(t.id);
  f.keypoints_px.emplace_back(px.x(), px.y());
  f.bearings.push_back(bearing);
  f.normalized.push_back(n);
  f.velocities.push_back(prev != prev_normalized_[c].end() && dt > 0.0 ? Eigen::Vector2d((n - prev->second) / dt)
                                                                       : Eigen::Vector2d::Zero());
  f.scores.push_back(t.score);
  f.track_lengths.push_back(t.length);
  // Covariances: one per observation once any is known (NaN: unknown, weighted isotropically).
  const std::optional<Eigen::Matrix2f>& cov = c == 0 ? t.covariance : covariance;
  if (cov || !f.covariances.empty()) {
    f.covariances.resize(f.size() - 1, Eigen::Matrix2f::Constant(std::numeric_limits<float>::quiet_NaN()));
    f.covariances.push_back(cov ? *cov : Eigen::Matrix2f::Constant(std::numeric_limits<float>::quiet_NaN()));
  }
  const auto dim = static_cast<int>(t.descriptor.size());
  if (c == 0 && dim > 0 && (f.descriptor_dim == 0 || f.descriptor_dim == dim) &&
      f.descriptors.size() == static_cast<std::size_t>(dim) * (f.size() - 1)) {
    f.descriptor_dim = dim;
    f.descriptors.insert(f.descriptors.end(), t.descriptor.data(), t.descriptor.data() + dim);
  }
  return true;
}

void TrackBook::addCam0(FeatureFrame& frame) {
  std::vector<Track> valid;
  for (const auto& t : tracks_)
    if (addObservation(frame, 0, t, t.px)) valid.push_back(t);
  tracks_ = std::move(valid);
}

void TrackBook::endFrame(FeatureFrame& frame) {
  if (static_cast<int>(frame.cameras[0].size()) < options_.min_tracks)
    frame.failure = fmt::format("too few tracks: {}", frame.cameras[0].size());
  t_prev_ = frame.t_ns;
  has_previous_ = true;
  for (std::size_t c = 0; c < frame.cameras.size(); ++c) {
    prev_normalized_[c].clear();
    for (std::size_t k = 0; k < frame.cameras[c].size(); ++k)
      prev_normalized_[c][frame.cameras[c].ids[k]] = frame.cameras[c].normalized[k];
  }
}

}  // namespace dlvins::frontend
