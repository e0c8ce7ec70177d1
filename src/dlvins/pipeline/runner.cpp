#include "dlvins/pipeline/runner.h"

#include <chrono>
#include <deque>
#include <exception>
#include <functional>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/learned_extractors.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/pipeline/bounded_queue.h"

namespace dlvins::pipeline {

namespace {

/// What the front-end hands the estimator, in time order.
struct Event {
  std::optional<ImuSample> imu;
  frontend::FeatureFrame features;
  double frontend_ms = 0.0;
  bool estimate = true;  // false: tracked and logged only (estimate_every)
};

/// Decodes now; an error is left for the next get(), which raises it again (LazyImage retries).
void decodeQuietly(const LazyImage& image) {
  try {
    (void)image.get();
  } catch (...) {
  }
}

}  // namespace

RunResult runPipeline(const std::filesystem::path& dataset, const RunOptions& o) {
  if (o.mode != "stereo" && o.mode != "mono")
    throw InputError(fmt::format("unknown mode '{}' (known: mono, stereo)", o.mode), {"", 0, "--mode"});
  if (o.decode_ahead < 0)
    throw InputError(fmt::format("decode_ahead must be >= 0, got {}", o.decode_ahead), {"", 0, "decode_ahead"});
  if (o.estimate_every < 1)
    throw InputError(fmt::format("estimate_every must be >= 1, got {}", o.estimate_every), {"", 0, "estimate_every"});
  const bool mono = o.mode == "mono";
  dnn::registerLearnedExtractors();
  const std::string suffix = "_lk";
  const auto known = [] {
    std::string s;
    for (const auto& name : frontend::extractorNames()) s += (s.empty() ? "" : ", ") + name + "_lk";
    return s;
  };
  if (o.frontend.size() <= suffix.size() || o.frontend.compare(o.frontend.size() - suffix.size(), suffix.size(), suffix) != 0)
    throw InputError(fmt::format("unknown front-end '{}' (known: {})", o.frontend, known()), {"", 0, "--frontend"});
  const auto t0 = std::chrono::steady_clock::now();
  io::EurocReaderOptions reader_options = o.reader;
  if (mono) reader_options.max_cameras = 1;
  io::EurocReader reader(dataset, reader_options);
  if (!mono && reader.cameras().size() < 2) throw InputError("stereo mode needs cam0 and cam1", {dataset.string(), 0, "--mode"});
  frontend::LkTracker tracker(reader.cameras(), frontend::makeExtractor(o.frontend.substr(0, o.frontend.size() - 3), o.extractor),
                              o.tracker);
  ImuNoise noise = reader.imu().noise;
  const auto override_with = [](double& value, double given) {
    if (given > 0.0) value = given;
  };
  override_with(noise.gyro_noise_density, o.imu_noise.gyro_noise_density);
  override_with(noise.gyro_random_walk, o.imu_noise.gyro_random_walk);
  override_with(noise.accel_noise_density, o.imu_noise.accel_noise_density);
  override_with(noise.accel_random_walk, o.imu_noise.accel_random_walk);
  estimator::EstimatorOptions estimator_options = o.estimator;
  // A time cap makes the result depend on the machine's load: a sequential run is the
  // reproducible one, capped by iterations only.
  if (o.sequential) estimator_options.max_solver_time_s = 0.0;
  estimator::Estimator estimator(reader.cameras(), noise, estimator_options);
  RunResult r;
  TimingRecorder timing;
  r.odometry.source = "dlvins";
  Timestamp first = -1;

  // Stage 1: read and track. `source` is the reader, or in threaded runs the decode-ahead stage,
  // whose queue holds about 16 measurements per frame (EuRoC: 10 IMU samples and the frame).
  BoundedQueue<io::Measurement> decoded(16 * static_cast<std::size_t>(std::max(1, o.decode_ahead)));
  std::exception_ptr loader_error;
  std::function<std::optional<io::Measurement>()> source = [&] { return reader.next(); };
  std::size_t tracked = 0;
  const auto produce = [&](const auto& emit) {
    while (auto m = source()) {
      if (const auto* imu = std::get_if<ImuSample>(&*m)) {
        if (!emit(Event{*imu, {}, 0.0})) return;
        continue;
      }
      const auto& frame = std::get<ImageFrame>(*m);
      ScopedTimer ft(timing, "frontend");
      Event e;
      std::vector<const Image8U*> images;
      for (const auto& im : frame.images) images.push_back(&im.get());
      e.features = tracker.process(frame.t_ns, frame.seq, images);
      e.frontend_ms = ft.stop();
      e.estimate = tracked++ % static_cast<std::size_t>(o.estimate_every) == 0;
      if (!emit(std::move(e))) return;
    }
  };
  // Stage 2: estimate. A frame waits until the IMU reaches its IMU time (stamp + td).
  std::deque<Event> waiting;
  const auto estimate = [&](Event& e) {
    const auto& features = e.features;
    ++r.frames_in;
    if (first < 0) first = features.t_ns;
    FrameLog log;
    log.t_ns = features.t_ns;
    log.frontend_ms = e.frontend_ms;
    log.features_cam0 = features.cameras[0].size();
    log.features_cam1 = features.cameras.size() > 1 ? features.cameras[1].size() : 0;
    log.failure = features.failure;
    if (!e.estimate) {
      log.estimated = false;
      r.frames.push_back(log);
      return;
    }
    ScopedTimer et(timing, "estimator");
    const auto state = estimator.addFrame(features);
    log.estimator_ms = et.stop();
    log.initialized = state.has_value();
    log.metrics = estimator.lastMetrics();
    if (estimator.resets() > r.failures) {
      r.failures = estimator.resets();
      r.reset_reasons.push_back(fmt::format("{}: {}", formatSeconds(features.t_ns), estimator.lastFailure()));
      log.failure = "estimator reset: " + estimator.lastFailure();
    }
    if (state) {
      r.odometry.stamps.push_back(state->t_ns);
      r.odometry.poses.push_back(state->T_odom_B);
      if (r.init_time_s < 0.0) r.init_time_s = toSeconds(features.t_ns - first);
    }
    r.frames.push_back(log);
  };
  const auto consume = [&](Event& e) {
    if (e.imu) estimator.addImu(*e.imu);
    else waiting.push_back(std::move(e));
    while (!waiting.empty() && estimator.imuReaches(waiting.front().features.t_ns)) {
      estimate(waiting.front());
      waiting.pop_front();
    }
  };
  const auto finish = [&] {
    for (auto& e : waiting) estimate(e);  // the IMU ended first
    waiting.clear();
  };

  if (o.sequential) {
    produce([&](Event e) {
      consume(e);
      return true;
    });
    finish();
  } else {
    BoundedQueue<Event> queue(std::max<std::size_t>(1, o.queue_capacity));
    // Decode-ahead: a frame's images are decoded here, then queued with the IMU samples around
    // it. A decoding error is left for the front-end to raise again at that frame, in order.
    std::jthread loader;
    if (o.decode_ahead > 0) {
      loader = std::jthread([&] {
        try {
          while (auto m = reader.next()) {
            if (const auto* frame = std::get_if<ImageFrame>(&*m))
              for (const auto& im : frame->images) decodeQuietly(im);
            if (!decoded.push(std::move(*m))) break;
          }
        } catch (...) {
          loader_error = std::current_exception();
        }
        decoded.close();
      });
      source = [&]() -> std::optional<io::Measurement> {
        auto m = decoded.pop();
        if (!m && loader_error) std::rethrow_exception(loader_error);
        return m;
      };
    }
    std::exception_ptr producer_error;
    std::jthread producer([&] {
      try {
        produce([&](Event e) { return queue.push(std::move(e)); });
      } catch (...) {
        producer_error = std::current_exception();
      }
      decoded.close();  // unblocks the loader, which then ends
      queue.close();
    });
    try {
      while (auto e = queue.pop()) consume(*e);
    } catch (...) {
      queue.close();  // unblocks the producer, which then ends
      throw;
    }
    producer.join();
    if (producer_error) std::rethrow_exception(producer_error);
    finish();
  }
  r.timing = timing.allStats();
  for (int c = 0; c < (mono ? 1 : 2); ++c) r.extrinsics.push_back(estimator.extrinsics(c));
  r.time_offset_s = estimator.timeOffset();
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void registerRunOptions(RunOptions& o, config::OptionRegistry& r) {
  r.add("frontend", &o.frontend, "front-end: <extractor>_lk (gftt_lk, xfeat_lk, superpoint_lk, aliked_lk, raco_lk)");
  r.add("mode", &o.mode, "mono or stereo");
  r.add("decode_ahead", &o.decode_ahead, "threaded runs: frames decoded ahead on their own thread, 0 = off");
  r.add("sequential", &o.sequential, "all stages on one thread, no solver time cap: the same output every run");
  r.add("estimate_every", &o.estimate_every,
        "the estimator takes every n-th tracked frame (VINS-Fusion's default: 2), the front-end tracks all");
  r.add("reader.start_s", &o.reader.start_s, "skip this much of the sequence [s]");
  r.add("reader.end_s", &o.reader.end_s, "stop this far into the sequence [s], 0 = end");
  r.add("reader.stride", &o.reader.stride, "use every n-th frame");
  r.add("extractor.model", &o.extractor.model, "learned extractor checkpoint variant, \"\" = default");
  r.add("extractor.models_dir", &o.extractor.models_dir, "checkpoints are looked for here first");
  r.add("extractor.device", &o.extractor.device, "cpu or cuda");
  r.add("extractor.threads", &o.extractor.threads, "LibTorch intra-op threads, 0 = default");
  r.add("extractor.preprocess", &o.extractor.preprocess, "letterbox (paper) or official");
  r.add("extractor.descriptors", &o.extractor.descriptors, "run the descriptor head");
  r.add("tracker.max_features", &o.tracker.max_features, "keypoint cap");
  r.add("tracker.min_distance_px", &o.tracker.min_distance_px, "spacing of keypoints [px]");
  r.add("tracker.window_px", &o.tracker.window_px, "LK window [px]");
  r.add("tracker.pyramid_levels", &o.tracker.pyramid_levels, "LK pyramid levels");
  r.add("tracker.fb_threshold_px", &o.tracker.fb_threshold_px, "forward-backward check [px]");
  r.add("tracker.ransac", &o.tracker.ransac, "fundamental-matrix RANSAC on temporal tracks");
  r.add("tracker.ransac_threshold_px", &o.tracker.ransac_threshold_px, "RANSAC threshold [px]");
  r.add("tracker.stereo_epipolar_px", &o.tracker.stereo_epipolar_px, "stereo epipolar gate [px], 0 = off");
  r.add("tracker.stereo_depth_guess_m", &o.tracker.stereo_depth_guess_m, "depth of the stereo search start [m]");
  r.add("imu.gyro_noise_density", &o.imu_noise.gyro_noise_density, "[rad/s/sqrt(Hz)], 0 = the dataset's");
  r.add("imu.gyro_random_walk", &o.imu_noise.gyro_random_walk, "[rad/s^2/sqrt(Hz)], 0 = the dataset's");
  r.add("imu.accel_noise_density", &o.imu_noise.accel_noise_density, "[m/s^2/sqrt(Hz)], 0 = the dataset's");
  r.add("imu.accel_random_walk", &o.imu_noise.accel_random_walk, "[m/s^3/sqrt(Hz)], 0 = the dataset's");
  r.add("estimator.window_size", &o.estimator.window_size, "keyframes in the window");
  r.add("estimator.max_iterations", &o.estimator.max_iterations, "solver iterations per frame");
  r.add("estimator.max_solver_time_s", &o.estimator.max_solver_time_s, "solver time cap [s], 0 = none; --sequential runs without it");
  r.add("estimator.function_tolerance", &o.estimator.function_tolerance,
        "a solve stops when the cost changes by less than this fraction");
  r.add("estimator.pixel_sigma", &o.estimator.pixel_sigma, "reprojection noise [px]");
  r.add("estimator.huber_threshold", &o.estimator.huber_threshold, "robust loss scale (whitened residual)");
  r.add("estimator.max_keyframe_interval_s", &o.estimator.max_keyframe_interval_s,
        "a keyframe at least this often after initialization [s], 0 = by parallax only");
  r.add("estimator.robust_loss", &o.estimator.robust_loss, "huber | cauchy");
  r.add("estimator.outlier_threshold_px", &o.estimator.outlier_threshold_px, "landmark outlier threshold [px]");
  r.add("estimator.max_velocity_jump_mps", &o.estimator.max_velocity_jump_mps, "reset above this velocity change per frame [m/s]");
  r.add("estimator.max_position_jump_m", &o.estimator.max_position_jump_m, "reset above this position change per frame [m]");
  r.add("estimator.max_rotation_jump_deg", &o.estimator.max_rotation_jump_deg, "reset above this attitude change per frame [deg]");
  r.add("estimator.min_tracked_landmarks", &o.estimator.min_tracked_landmarks, "reset below this many tracked landmarks");
  r.add("estimator.min_track_observations", &o.estimator.min_track_observations, "frames a mono landmark needs");
  r.add("estimator.init_retry_interval_s", &o.estimator.init_retry_interval_s,
        "mono: wait this long after a failed initialization attempt [s]");
  r.add("estimator.init_accel_bias", &o.estimator.alignment.estimate_accel_bias, "estimate b_a in the initial alignment");
  r.add("estimator.init_accel_bias_sigma", &o.estimator.alignment.accel_bias_prior_sigma, "prior on that b_a [m/s^2]");
  r.add("estimator.accel_bias_prior_sigma", &o.estimator.accel_bias_prior_sigma, "b_a prior after initialization [m/s^2], 0 = none");
  r.add("estimator.min_parallax_px", &o.estimator.features.min_parallax_px, "keyframe parallax [px]");
  r.add("estimator.max_accel_bias", &o.estimator.max_accel_bias, "reset above [m/s^2]");
  r.add("estimator.max_gyro_bias", &o.estimator.max_gyro_bias, "reset above [rad/s]");
  r.add("estimator.estimate_extrinsics", &o.estimator.estimate_extrinsics, "estimate T_B_C online");
  r.add("estimator.estimate_td", &o.estimator.estimate_td,
        "estimate the camera-IMU time offset td online (image stamp + td = IMU time)");
  r.add("estimator.td", &o.estimator.td, "initial (or fixed) camera-IMU time offset td [s]; poses are stamped image stamp + td");
}

void composeRunOptions(RunOptions& o, const std::filesystem::path& configs_dir, const std::string& dataset,
                       const std::vector<std::string>& extra_files, const std::vector<std::string>& assignments) {
  config::OptionRegistry registry;
  registerRunOptions(o, registry);
  // The front-end and mode may themselves be set on the command line: apply those first.
  for (const auto& a : assignments)
    if (a.rfind("frontend=", 0) == 0 || a.rfind("mode=", 0) == 0) registry.setAssignment(a);
  const auto dataset_file = configs_dir / "datasets" / (dataset + ".yaml");
  if (!std::filesystem::exists(dataset_file))
    throw InputError("no such dataset configuration", {dataset_file.string(), 0, "--dataset-config"});
  registry.loadYaml(dataset_file);
  const std::string frontend = o.frontend, mode = o.mode;
  for (const auto& file : {configs_dir / "frontends" / (frontend + ".yaml"), configs_dir / "modes" / (mode + ".yaml")})
    if (std::filesystem::exists(file)) registry.loadYaml(file);
  for (const auto& f : extra_files) registry.loadYaml(f);
  for (const auto& a : assignments) registry.setAssignment(a);
}

void writeRunOutputs(const RunResult& r, const std::filesystem::path& out) {
  if (!r.odometry.empty()) io::writeTrajectory(r.odometry, out / "odometry.tum", io::TrajectoryFormat::Tum);
  fmt::memory_buffer csv;
  fmt::format_to(std::back_inserter(csv), "t_ns,features_cam0,features_cam1,frontend_ms,estimator_ms,initialized,failure\n");
  for (const auto& f : r.frames)
    fmt::format_to(std::back_inserter(csv), "{},{},{},{:.3f},{:.3f},{},{}\n", f.t_ns, f.features_cam0, f.features_cam1,
                   f.frontend_ms, f.estimator_ms, f.initialized ? 1 : 0, f.failure);
  writeFileAtomically(out / "feature_tracker.csv", std::string_view(csv.data(), csv.size()));
  fmt::memory_buffer m;
  fmt::format_to(std::back_inserter(m),
                 "t_ns,initialized,keyframe,window_frames,landmarks,tracked_landmarks,residual_blocks,iterations,"
                 "initial_cost,final_cost,solve_ms,marginalization_ms,parallax_px,speed_mps,ba_x,ba_y,ba_z,bg_x,bg_y,bg_z,"
                 "td_s\n");
  for (const auto& f : r.frames) {
    if (!f.estimated) continue;
    const auto& e = f.metrics;
    fmt::format_to(std::back_inserter(m), "{},{},{},{},{},{},{},{},{:.6g},{:.6g},{:.3f},{:.3f},{:.2f},{:.4f},{:.5f},{:.5f},{:.5f},{:.6f},{:.6f},{:.6f},{:.6f}\n",
                   e.t_ns, e.initialized ? 1 : 0, e.keyframe ? 1 : 0, e.window_frames, e.landmarks, e.tracked_landmarks,
                   e.residual_blocks, e.iterations, e.initial_cost, e.final_cost, e.solve_ms, e.marginalization_ms,
                   e.parallax_px, e.speed_mps, e.ba.x(), e.ba.y(), e.ba.z(), e.bg.x(), e.bg.y(), e.bg.z(), e.td_s);
  }
  writeFileAtomically(out / "estimator_metrics.csv", std::string_view(m.data(), m.size()));
  nlohmann::json j;
  j["frames_in"] = r.frames_in;
  j["frames_processed"] = r.odometry.size();
  j["wall_s"] = r.wall_s;
  j["fps"] = r.wall_s > 0.0 ? static_cast<double>(r.frames_in) / r.wall_s : 0.0;
  j["init_time_s"] = r.init_time_s;
  j["failures"] = r.failures;
  j["failure_reasons"] = r.reset_reasons;
  j["time_offset_s"] = r.time_offset_s;
  for (const auto& [stage, s] : r.timing)
    j["timing_ms"][stage] = {{"mean", s.mean_ms}, {"p95", s.p95_ms}, {"max", s.max_ms}, {"count", s.count}};
  writeFileAtomically(out / "summary.json", j.dump(2) + "\n");
}

}  // namespace dlvins::pipeline
