#pragma once
/// \file
/// The visual loop closer (`--loop bow`, `--loop anyloc`), VINS-Fusion's design with our pieces:
/// keyframes leaving the sliding window (final estimates, with their landmarks) enter a keyframe
/// database when they are `loop.min_distance_m` from the last one; each is described by BRIEF at
/// its GFTT corners and its landmarks' keypoints, retrieved against the database without its
/// newest `loop.exclude_recent` entries (BoW or VLAD), verified (loop/verification.h), and a
/// verified loop becomes an edge of the 4-DoF pose graph, whose drift correction T_W_odom flows
/// back to the odometry. An estimator reset starts a new graph segment, joined to the old map by
/// the first loop found between them.

#include <condition_variable>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "dlvins/camera/camera_model.h"
#include "dlvins/loop/bow/brief_extractor.h"
#include "dlvins/loop/loop_closer.h"
#include "dlvins/loop/place_recognizer.h"

namespace dlvins::loop {

class VisualLoopCloser final : public LoopCloser {
 public:
  /// Geometric verification (verifyLoop unless a test replaces it, e.g. to force a false loop).
  using Verifier = std::function<Verdict(const CandidateView& candidate, const QueryView& query, const SE3& T_B_C0,
                                         const VerificationOptions& options, Timestamp t_candidate, Timestamp t_query)>;
  VisualLoopCloser(std::string name, const io::Rig& rig, const LoopOptions& options,
                   std::unique_ptr<PlaceRecognizer> recognizer, Verifier verifier = {});
  ~VisualLoopCloser() override;

  std::string name() const override { return name_; }
  void add(const Keyframe& keyframe) override;
  std::optional<SE3> drift() const override;
  void finish() override;
  LoopReport report() const override;
  std::vector<KeyframeCorrection> corrections() const override;

 private:
  /// A keyframe of the database: what a later query needs to verify against it.
  struct Entry {
    std::uint64_t frame_id = 0;
    Timestamp t_ns = 0;
    SE3 T_odom_B;
    std::size_t segment = 0;
    CandidateView landmarks;
  };
  void insert(const Keyframe& keyframe);
  void requestOptimization();
  void optimizeNow();  ///< with graph_mutex_ held
  void worker(std::stop_token stop);

  std::string name_;
  camera::CameraCalibration cam0_;
  LoopOptions options_;
  std::unique_ptr<PlaceRecognizer> recognizer_;
  Verifier verifier_;
  BriefExtractor brief_;
  std::vector<Entry> entries_;
  bool have_last_ = false;
  Eigen::Vector3d last_position_ = Eigen::Vector3d::Zero();
  bool reset_since_last_ = false;
  std::size_t segment_ = 0;  ///< odometry segment of the newest entry
  TimingRecorder timing_;

  mutable std::mutex graph_mutex_;  ///< the graph and the report
  PoseGraph graph_;
  std::vector<std::size_t> loop_records_;  ///< per graph loop: its row in report_.records
  LoopReport report_;
  std::optional<SE3> drift_;
  std::exception_ptr failure_;  ///< an error of the pose-graph thread, rethrown on the loop thread
  bool pending_ = false;
  std::condition_variable_any wake_;
  std::jthread thread_;  ///< the pose graph's, when not synchronous
};

}  // namespace dlvins::loop
