#include "dlvins/loop/visual_loop_closer.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include <spdlog/spdlog.h>

namespace dlvins::loop {

namespace {

bool normalizedOf(const camera::CameraModel& model, const Eigen::Vector2d& px, Eigen::Vector2d& n) {
  Eigen::Vector3d bearing;
  if (!model.unproject(px, bearing) || bearing.z() < 1e-3) return false;
  n = bearing.head<2>() / bearing.z();
  return true;
}

/// Appends the `dim` floats at `d`, scaled to unit length (cosine matching).
void appendUnit(const float* d, std::size_t dim, std::vector<float>& out) {
  double norm = 0.0;
  for (std::size_t k = 0; k < dim; ++k) norm += static_cast<double>(d[k]) * d[k];
  const float scale = norm > 0.0 ? static_cast<float>(1.0 / std::sqrt(norm)) : 0.0f;
  for (std::size_t k = 0; k < dim; ++k) out.push_back(d[k] * scale);
}

}  // namespace

VisualLoopCloser::VisualLoopCloser(std::string name, const io::Rig& rig, const LoopOptions& options,
                                   std::unique_ptr<PlaceRecognizer> recognizer, Verifier verifier)
    : name_(std::move(name)),
      cam0_(rig.cameras.at(0)),
      options_(options),
      recognizer_(std::move(recognizer)),
      verifier_(verifier ? std::move(verifier)
                         : Verifier([](const CandidateView& c, const QueryView& q, const SE3& T_B_C0,
                                       const VerificationOptions& o, Timestamp, Timestamp) {
                             return verifyLoop(c, q, T_B_C0, o);
                           })),
      brief_(options.brief),
      graph_(options.pose_graph) {
  if (!options_.synchronous) thread_ = std::jthread([this](std::stop_token stop) { worker(stop); });
}

VisualLoopCloser::~VisualLoopCloser() {
  if (thread_.joinable()) {
    thread_.request_stop();
    wake_.notify_all();
  }
}

void VisualLoopCloser::add(const Keyframe& k) {
  using Kind = estimator::KeyframeEvent::Kind;
  if (k.event.kind == Kind::Discarded) {
    reset_since_last_ = true;
    return;
  }
  // A keyframe joins the database once it leaves the window: its final estimate and landmarks.
  if (k.event.kind != Kind::Marginalized || !k.event.features || k.images.empty()) return;
  const Eigen::Vector3d p = k.event.T_odom_B.translation();
  if (have_last_ && !reset_since_last_ && (p - last_position_).norm() < options_.min_distance_m) return;
  ScopedTimer timer(timing_, "loop_keyframe");
  insert(k);
  have_last_ = true;
  last_position_ = p;
  reset_since_last_ = false;
}

void VisualLoopCloser::insert(const Keyframe& k) {
  const auto& event = k.event;
  const Image8U& image = k.images[0].get();  // grey: the front-end checked it (TrackBook::checkImages)
  const camera::CameraModel& model = *cam0_.model;
  Entry entry;
  entry.frame_id = event.frame_id;
  entry.t_ns = event.t_ns;
  entry.T_odom_B = event.T_odom_B;
  if (reset_since_last_ && !entries_.empty()) ++segment_;
  entry.segment = segment_;
  QueryView query;
  DescriptorSet corners;
  bool learned = false;
  {
    ScopedTimer t(timing_, "loop_describe");
    // The keyframe's landmarks, seen by cam0: keypoints, descriptors, positions in the body frame.
    // A matching front-end hands its own descriptors (float, one per feature): they verify the
    // loop, matched against the query's features. Else (LK) BRIEF on the image, matched against
    // the query's features and GFTT corners.
    std::unordered_map<std::uint64_t, Eigen::Vector3d> p_odom;
    for (const auto& l : event.landmarks) p_odom.emplace(l.id, l.p_odom);
    const auto& cam = event.features->cameras.at(0);
    const auto dim = static_cast<std::size_t>(std::max(cam.descriptor_dim, 0));
    learned = dim > 0 && cam.descriptors.size() == dim * cam.size();
    std::vector<Eigen::Vector2d> px;
    std::vector<Eigen::Vector3d> p_B;
    std::vector<Eigen::Vector2d> normalized;
    std::vector<std::size_t> feature_of;
    const SE3 T_B_odom = event.T_odom_B.inverse();
    for (std::size_t i = 0; i < cam.size(); ++i) {
      const auto it = p_odom.find(cam.ids[i]);
      if (learned) {
        // Every feature is a query point; those with a landmark are also the entry's.
        query.normalized.push_back(cam.normalized[i]);
        appendUnit(cam.descriptors.data() + i * dim, dim, query.descriptors.real);
        if (it == p_odom.end()) continue;
        entry.landmarks.normalized.push_back(cam.normalized[i]);
        entry.landmarks.p_B.push_back(T_B_odom * it->second);
        appendUnit(cam.descriptors.data() + i * dim, dim, entry.landmarks.descriptors.real);
        continue;
      }
      if (it == p_odom.end()) continue;
      px.push_back(cam.keypoints_px[i]);
      normalized.push_back(cam.normalized[i]);
      p_B.push_back(T_B_odom * it->second);
    }
    if (learned) {
      query.descriptors.dim = entry.landmarks.descriptors.dim = static_cast<int>(dim);
    } else {
      std::vector<BriefDescriptor> descriptors;
      std::vector<bool> valid;
      brief_.compute(image, px, descriptors, valid);
      for (std::size_t i = 0; i < px.size(); ++i) {
        if (!valid[i]) continue;
        entry.landmarks.normalized.push_back(normalized[i]);
        entry.landmarks.p_B.push_back(p_B[i]);
        entry.landmarks.descriptors.binary.push_back(descriptors[i]);
        query.normalized.push_back(normalized[i]);
        query.descriptors.binary.push_back(descriptors[i]);
      }
    }
    // GFTT corners: the words of the query, and more points to match a candidate's landmarks to.
    std::vector<Eigen::Vector2d> corner_px;
    std::vector<BriefDescriptor> corner_descriptors;
    brief_.detectAndCompute(image, options_.corners, corner_px, corner_descriptors);
    // Only where the camera's validity mask allows (reader.mask.cam0), as the front-end.
    if (cam0_.mask) {
      std::size_t kept = 0;
      for (std::size_t i = 0; i < corner_px.size(); ++i)
        if (cam0_.usable(corner_px[i].x(), corner_px[i].y())) {
          corner_px[kept] = corner_px[i];
          corner_descriptors[kept++] = corner_descriptors[i];
        }
      corner_px.resize(kept);
      corner_descriptors.resize(kept);
    }
    corners.binary = corner_descriptors;
    // A corner on a landmark's keypoint (LK tracks GFTT corners) would be its near-copy and make
    // Lowe's ratio test reject the true match: corners within 3 px of one are left out.
    for (std::size_t i = 0; i < corner_px.size() && !learned; ++i) {
      bool near = false;
      for (const auto& q : px)
        if ((q - corner_px[i]).squaredNorm() < 9.0) {
          near = true;
          break;
        }
      if (near) continue;
      Eigen::Vector2d n;
      if (!normalizedOf(model, corner_px[i], n)) continue;
      query.normalized.push_back(n);
      query.descriptors.binary.push_back(corner_descriptors[i]);
    }
  }
  // The estimator's extrinsics (its body is the IMU; they may be estimated online).
  const SE3 T_B_C0 = event.T_B_C.empty() ? cam0_.T_B_C : event.T_B_C[0];
  const std::uint64_t id = entries_.size();
  const auto recent = static_cast<std::uint64_t>(options_.exclude_recent);
  const std::uint64_t before = id > recent ? id - recent : 0;
  std::vector<PlaceRecognizer::Candidate> candidates;
  {
    ScopedTimer t(timing_, "loop_retrieval");
    candidates = recognizer_->queryAndAdd(id, image, corners, before, static_cast<std::size_t>(options_.max_candidates));
  }
  std::unique_lock lock(graph_mutex_);
  graph_.addKeyframe(event.frame_id, event.T_odom_B, reset_since_last_ && !entries_.empty());
  if (before > 0) ++report_.queries;
  ++(learned ? report_.learned_descriptors : report_.brief_descriptors);
  for (const auto& c : candidates) {
    const Entry& match = entries_.at(c.entry);
    lock.unlock();
    Verdict v;
    {
      ScopedTimer t(timing_, "loop_verify");
      v = verifier_(match.landmarks, query, T_B_C0, options_.verify, match.t_ns, event.t_ns);
    }
    lock.lock();
    LoopRecord r;
    r.t_query_ns = event.t_ns;
    r.t_candidate_ns = match.t_ns;
    r.similarity = c.similarity;
    r.matches = v.matches;
    r.inliers_f = v.inliers_f;
    r.inliers_pnp = v.inliers_pnp;
    r.accepted = v.accepted;
    r.reason = v.reason;
    r.verified = v.accepted;
    r.T_candidate_query = v.T_candidate_query;
    report_.records.push_back(r);
    if (!v.accepted) continue;
    ++report_.verified;
    const bool with_covariance = v.covariance.allFinite() && v.covariance.diagonal().minCoeff() > 0.0;
    const std::size_t loop =
        graph_.addLoop(match.frame_id, event.frame_id, v.T_candidate_query, with_covariance ? &v.covariance : nullptr);
    loop_records_.push_back(report_.records.size() - 1);
    const Eigen::Matrix4d C = graph_.loopCovariance(loop);
    report_.records.back().sigma_t_m = std::sqrt(C.topLeftCorner<3, 3>().trace() / 3.0);
    report_.records.back().sigma_yaw_rad = std::sqrt(C(3, 3));
    if (graph_.loopState(loop) == LoopState::OdometryGate) {
      // Verified, but more than drift can explain away from the odometry: a look-alike place. The
      // next candidate may be the true one.
      report_.records.back().accepted = false;
      report_.records.back().reason = toString(LoopState::OdometryGate);
      continue;
    }
    requestOptimization();
    break;  // one loop per query keyframe
  }
  entries_.push_back(std::move(entry));
}

void VisualLoopCloser::requestOptimization() {
  if (options_.synchronous) {
    optimizeNow();
    return;
  }
  pending_ = true;
  wake_.notify_one();
}

void VisualLoopCloser::optimizeNow() {
  ScopedTimer t(timing_, "loop_pose_graph");
  graph_.optimize();
  ++report_.optimizations;
  drift_ = graph_.drift();
  for (std::size_t l = 0; l < loop_records_.size(); ++l) {
    LoopRecord& r = report_.records[loop_records_[l]];
    r.accepted = graph_.loopActive(l);
    r.reason = r.accepted ? "accepted" : toString(graph_.loopState(l));
  }
}

void VisualLoopCloser::worker(std::stop_token stop) {
  std::unique_lock lock(graph_mutex_);
  while (!stop.stop_requested()) {
    if (!wake_.wait(lock, stop, [this] { return pending_; })) break;
    pending_ = false;
    try {
      optimizeNow();
    } catch (...) {
      // Handed to the loop thread (the next drift() or finish() rethrows): the runner stops loop
      // closure with the reason and the odometry carries on.
      failure_ = std::current_exception();
      return;
    }
  }
}

std::optional<SE3> VisualLoopCloser::drift() const {
  std::lock_guard lock(graph_mutex_);
  if (failure_) std::rethrow_exception(failure_);
  return drift_;
}

void VisualLoopCloser::finish() {
  if (thread_.joinable()) {
    thread_.request_stop();
    thread_.join();
  }
  std::lock_guard lock(graph_mutex_);
  if (failure_) std::rethrow_exception(failure_);
  if (pending_) {
    pending_ = false;
    optimizeNow();
  }
}

std::vector<KeyframeCorrection> VisualLoopCloser::corrections() const {
  std::lock_guard lock(graph_mutex_);
  std::vector<KeyframeCorrection> out;
  out.reserve(entries_.size());
  for (const Entry& e : entries_) out.push_back({e.t_ns, e.segment, graph_.pose(e.frame_id) * e.T_odom_B.inverse()});
  return out;
}

LoopReport VisualLoopCloser::report() const {
  std::lock_guard lock(graph_mutex_);
  LoopReport r = report_;
  r.keyframes = entries_.size();
  r.accepted = 0;
  r.rejected_by_graph = 0;
  for (const std::size_t index : loop_records_) {
    if (r.records[index].accepted)
      ++r.accepted;
    else
      ++r.rejected_by_graph;
  }
  r.timing = timing_.allStats();
  return r;
}

}  // namespace dlvins::loop
