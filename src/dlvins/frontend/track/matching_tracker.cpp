#include "dlvins/frontend/track/matching_tracker.h"

#include <algorithm>
#include <chrono>
#include <unordered_map>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "dlvins/core/error.h"

namespace dlvins::frontend {

MatchingTracker::MatchingTracker(std::string name, std::vector<camera::CameraCalibration> cameras,
                                 std::unique_ptr<Extractor> extractor, std::unique_ptr<Matcher> matcher,
                                 std::unique_ptr<Verifier> verifier, const TrackerOptions& options,
                                 const StereoGateOptions& stereo)
    : name_(std::move(name)),
      extractor_(std::move(extractor)),
      matcher_(std::move(matcher)),
      verifier_(std::move(verifier)),
      book_(std::move(cameras), options) {
  if (!extractor_) throw InputError("the matching tracker needs an extractor", {"", 0, "--extractor"});
  if (!matcher_) throw InputError("the matching tracker needs a matcher", {"", 0, "--tracker"});
  if (book_.cameras().size() > 1) gate_.emplace(book_.cameras()[0], book_.cameras()[1], stereo);
}

MatchingTracker::~MatchingTracker() = default;

FeatureFrame MatchingTracker::track(Timestamp t_ns, std::uint64_t seq, const std::vector<const Image8U*>& images) {
  book_.checkImages(images);
  const int width = images[0]->width, height = images[0]->height;
  const bool stereo = book_.options().stereo && images.size() > 1 && gate_.has_value();
  FrontendStats stats;

  // 1. Detection in cam0 (and cam1), one batch.
  std::vector<const Image8U*> batch{images[0]};
  if (stereo) batch.push_back(images[1]);
  const int candidates = std::max(book_.options().max_features, book_.options().match_candidates);
  const auto t_extract = std::chrono::steady_clock::now();
  const std::vector<Keypoints> detections = extractor_->extractBatch(batch, candidates, {});
  stats.extract_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_extract).count();
  const Keypoints& det = detections[0];
  if (det.size() > 0 && det.descriptors.rows() != static_cast<Eigen::Index>(det.size()))
    throw InputError(fmt::format("extractor '{}' gives no descriptors: a matching tracker needs them "
                                 "(extractor.descriptors must be true)",
                                 extractor_->name()),
                     {"", 0, "extractor.descriptors"});
  stats.detected = static_cast<int>(det.size());
  const MatchFeatures cur = toMatchFeatures(det, width, height);
  MatchFeatures right;
  if (stereo) right = toMatchFeatures(detections[1], images[1]->width, images[1]->height);

  // 2. The temporal pair and the stereo pair in one call.
  auto& tracks = book_.tracks();
  const bool temporal = book_.hasPrevious() && !tracks.empty() && prev_.size() == tracks.size();
  std::vector<std::pair<const MatchFeatures*, const MatchFeatures*>> pairs;
  if (temporal) pairs.emplace_back(&prev_, &cur);
  if (stereo) pairs.emplace_back(&cur, &right);
  const std::vector<std::vector<Match>> matched =
      pairs.empty() ? std::vector<std::vector<Match>>{} : matcher_->matchBatch(pairs);

  // 3. Tracks continue where their previous feature matched a detection, if the verifier agrees.
  std::vector<bool> used(det.size(), false);
  std::unordered_map<std::uint64_t, int> detection_of;  // track id -> row in `det`
  if (temporal) {
    const camera::CameraModel& cam0 = book_.camera(0);
    std::vector<TrackBook::Track> kept;
    std::vector<int> rows;
    std::vector<Eigen::Vector3d> a, b;
    for (const Match& m : matched[0]) {
      const Eigen::Vector2d& px = det.px[static_cast<std::size_t>(m.j)];
      const Eigen::Vector2f pxf = px.cast<float>();
      if (!book_.inside(pxf, width, height)) continue;
      Eigen::Vector3d ba, bb;
      if (!cam0.unproject(tracks[static_cast<std::size_t>(m.i)].px.cast<double>(), ba) || ba.z() <= 1e-3 ||
          !cam0.unproject(px, bb) || bb.z() <= 1e-3)
        continue;
      TrackBook::Track t = tracks[static_cast<std::size_t>(m.i)];
      t.px = pxf;
      ++t.length;
      t.score = det.scores[static_cast<std::size_t>(m.j)];
      t.descriptor = det.descriptors.row(m.j).transpose();
      if (static_cast<std::size_t>(m.j) < det.scales.size()) t.scale = det.scales[static_cast<std::size_t>(m.j)];
      if (static_cast<std::size_t>(m.j) < det.orientations.size())
        t.orientation = det.orientations[static_cast<std::size_t>(m.j)];
      t.covariance.reset();
      if (static_cast<std::size_t>(m.j) < det.covariances.size()) t.covariance = det.covariances[static_cast<std::size_t>(m.j)];
      kept.push_back(std::move(t));
      rows.push_back(m.j);
      a.push_back(ba);
      b.push_back(bb);
    }
    stats.temporal_matches = static_cast<int>(kept.size());
    std::vector<bool> inliers;
    if (verifier_) inliers = verifier_->inliers(a, b);
    std::vector<TrackBook::Track> verified;
    for (std::size_t k = 0; k < kept.size(); ++k) {
      if (inliers.size() == kept.size() && !inliers[k]) {
        ++stats.temporal_rejected;
        continue;
      }
      used[static_cast<std::size_t>(rows[k])] = true;
      detection_of[kept[k].id] = rows[k];
      verified.push_back(std::move(kept[k]));
    }
    tracks = std::move(verified);
  } else {
    tracks.clear();  // nothing to continue (first frame, or after a frame without tracks)
  }

  // 4. Spacing (longest first), then unmatched detections where the mask allows, up to the cap.
  // The mask is copied: each accepted detection blocks its own neighbourhood for the next ones.
  mask_ = book_.spaceTracks(width, height);
  cv::Mat mask(height, width, CV_8UC1, mask_.pixels.data());
  const int radius = static_cast<int>(book_.options().min_distance_px);
  int wanted = book_.wanted();
  std::vector<bool> allowed(det.size(), false);
  std::vector<int> new_rows;
  for (std::size_t k = 0; k < det.size() && wanted > 0; ++k) {
    if (used[k]) continue;
    const Eigen::Vector2f p = det.px[k].cast<float>();
    if (!book_.inside(p, width, height)) continue;
    const int x = std::min(width - 1, static_cast<int>(p.x() + 0.5f));
    const int y = std::min(height - 1, static_cast<int>(p.y() + 0.5f));
    if (mask.at<std::uint8_t>(y, x) == 0) continue;
    if (radius > 0) cv::circle(mask, cv::Point2f(p.x(), p.y()), radius, 0, -1);
    allowed[k] = true;
    new_rows.push_back(static_cast<int>(k));
    --wanted;
  }
  const std::size_t first_new = tracks.size();
  stats.new_tracks = book_.addDetections(det, width, height, &allowed);
  for (std::size_t k = 0; k < new_rows.size() && first_new + k < tracks.size(); ++k)
    detection_of[tracks[first_new + k].id] = new_rows[k];

  // 5. cam0, then the stereo partners that pass the gate.
  FeatureFrame frame = book_.beginFrame(t_ns, seq, images.size());
  book_.addCam0(frame);
  if (stereo) {
    const std::vector<Match>& lr = matched.back();
    std::unordered_map<int, int> right_of;  // row in det -> row in right
    for (const Match& m : lr) right_of[m.i] = m.j;
    for (const auto& t : book_.tracks()) {
      const auto d = detection_of.find(t.id);
      if (d == detection_of.end()) continue;
      const auto r = right_of.find(d->second);
      if (r == right_of.end()) continue;
      ++stats.stereo_matches;
      const Eigen::Vector2d& px1 = right.px[static_cast<std::size_t>(r->second)];
      switch (gate_->check(t.px.cast<double>(), px1)) {
        case StereoVerdict::Kept:
          if (!book_.addObservation(frame, 1, t, px1.cast<float>(),
                                    static_cast<std::size_t>(r->second) < detections[1].covariances.size()
                                        ? std::optional<Eigen::Matrix2f>(
                                              detections[1].covariances[static_cast<std::size_t>(r->second)])
                                        : std::nullopt))
            ++stats.stereo_reprojection;
          break;
        case StereoVerdict::NoDisparity: ++stats.stereo_no_disparity; break;
        case StereoVerdict::Depth: ++stats.stereo_depth; break;
        case StereoVerdict::Reprojection: ++stats.stereo_reprojection; break;
      }
    }
  }
  frame.stats = stats;
  book_.endFrame(frame);

  // 6. What the next frame matches against: the tracks as they stand, in order.
  const auto& live = book_.tracks();
  prev_.px.resize(live.size());
  prev_.scales.clear();
  prev_.orientations.clear();
  prev_.width = width;
  prev_.height = height;
  const Eigen::Index dim = live.empty() ? 0 : live.front().descriptor.size();
  prev_.descriptors.resize(static_cast<Eigen::Index>(live.size()), dim);
  const bool sift = !det.scales.empty();
  for (std::size_t k = 0; k < live.size(); ++k) {
    prev_.px[k] = live[k].px.cast<double>();
    prev_.descriptors.row(static_cast<Eigen::Index>(k)) = live[k].descriptor.transpose();
    if (sift) {
      prev_.scales.push_back(live[k].scale);
      prev_.orientations.push_back(live[k].orientation);
    }
  }
  return frame;
}

}  // namespace dlvins::frontend
