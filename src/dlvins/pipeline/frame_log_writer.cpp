#include "dlvins/pipeline/frame_log_writer.h"

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::pipeline {

namespace fs = std::filesystem;

namespace {

constexpr const char* kFeatures = "feature_tracker.csv";
constexpr const char* kMetrics = "estimator_metrics.csv";

std::FILE* openPart(const fs::path& dir, const char* name, const char* header) {
  const fs::path path = dir / (std::string(name) + ".part");
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError(fmt::format("cannot be written: {}", std::strerror(errno)), {path.string(), 0, ""});
  std::fputs(header, f);
  return f;
}

}  // namespace

FrameLogWriter::FrameLogWriter(const fs::path& dir) : dir_(dir) {
  features_ = openPart(dir, kFeatures,
                       "t_ns,features_cam0,features_cam1,frontend_ms,estimator_ms,initialized,detected,temporal_matches,"
                       "temporal_rejected,new_tracks,stereo_matches,stereo_no_disparity,stereo_depth,stereo_reprojection,"
                       "stereo_epipolar,failure,fault\n");
  metrics_ = openPart(dir, kMetrics,
                      "t_ns,initialized,keyframe,window_frames,landmarks,tracked_landmarks,residual_blocks,iterations,"
                      "initial_cost,final_cost,solve_ms,marginalization_ms,parallax_px,speed_mps,ba_x,ba_y,ba_z,bg_x,"
                      "bg_y,bg_z,td_s\n");
}

FrameLogWriter::~FrameLogWriter() {
  if (features_) std::fclose(features_);
  if (metrics_) std::fclose(metrics_);
}

void FrameLogWriter::append(const FrameLog& f) {
  const auto& s = f.stats;
  fmt::print(features_, "{},{},{},{:.3f},{:.3f},{},{},{},{},{},{},{},{},{},{},{},{}\n", f.t_ns, f.features_cam0,
             f.features_cam1, f.frontend_ms, f.estimator_ms, f.initialized ? 1 : 0, s.detected, s.temporal_matches,
             s.temporal_rejected, s.new_tracks, s.stereo_matches, s.stereo_no_disparity, s.stereo_depth,
             s.stereo_reprojection, s.stereo_epipolar, f.failure, f.fault);
  if (!f.estimated) return;
  const auto& e = f.metrics;
  fmt::print(metrics_,
             "{},{},{},{},{},{},{},{},{:.6g},{:.6g},{:.3f},{:.3f},{:.2f},{:.4f},{:.5f},{:.5f},{:.5f},{:.6f},{:.6f},"
             "{:.6f},{:.6f}\n",
             e.t_ns, e.initialized ? 1 : 0, e.keyframe ? 1 : 0, e.window_frames, e.landmarks, e.tracked_landmarks,
             e.residual_blocks, e.iterations, e.initial_cost, e.final_cost, e.solve_ms, e.marginalization_ms,
             e.parallax_px, e.speed_mps, e.ba.x(), e.ba.y(), e.ba.z(), e.bg.x(), e.bg.y(), e.bg.z(), e.td_s);
}

void FrameLogWriter::finish() {
  for (auto [file, name] : {std::pair{&features_, kFeatures}, std::pair{&metrics_, kMetrics}}) {
    const fs::path part = dir_ / (std::string(name) + ".part");
    const bool ok = std::fflush(*file) == 0 && std::ferror(*file) == 0;
    std::fclose(*file);
    *file = nullptr;
    if (!ok) throw InputError("writing failed (disk full?)", {part.string(), 0, ""});
    fs::rename(part, dir_ / name);
  }
}

}  // namespace dlvins::pipeline
