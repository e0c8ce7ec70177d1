#include "dlvins/pipeline/runner.h"

#include <chrono>
#include <deque>
#include <exception>
#include <functional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/dnn/learned_extractors.h"
#include "dlvins/estimator/estimator_options.h"
#include "dlvins/io/bag/bag_source.h"
#include "dlvins/io/trajectory_io.h"
#include "dlvins/pipeline/estimator_stage.h"
#include "dlvins/pipeline/frame_log_writer.h"
#include "dlvins/pipeline/stages.h"

namespace dlvins::pipeline {

namespace {

/// Decodes now; an error is left for the next get(), which raises it again (LazyImage retries).
void decodeQuietly(const LazyImage& image) {
  try {
    (void)image.get();
  } catch (...) {
  }
}

}  // namespace

void describeOptions(config::OptionScope& s, RunOptions& o) {
  s.add("source", o.source, "input (registry name, see --list-parts), or auto: detected from the dataset path");
  s.add("frontend", o.frontend,
        "front-end <extractor>_<tracker> (gftt_lk, xfeat_lk, aliked_lk, ...; see --list-parts)");
  s.add("mode", o.mode, "stereo (cam0 + cam1) or mono (cam0)").oneOf({"stereo", "mono"});
  s.nested("reader", o.reader);
  s.nested("extractor", o.extractor);
  s.nested("tracker", o.tracker);
  s.nested("tracker", o.lk);
  s.nested("verifier", o.verifier);
  s.nested("matcher", o.matcher);
  s.nested("stereo", o.stereo);
  s.nested("estimator", o.estimator);
  s.nested("loop", o.loop);
  s.nested("imu", o.imu_noise);
  s.add("sequential", o.sequential, "all stages on one thread, no solver time cap: the same output every run");
  s.add("queue_capacity", o.queue_capacity, "threaded runs: front-end -> estimator events in flight").atLeast(1);
  s.add("decode_ahead", o.decode_ahead, "threaded runs: frames decoded ahead on their own thread, 0 = off").atLeast(0);
  s.add("estimate_every", o.estimate_every,
        "the estimator takes every n-th tracked frame (VINS-Fusion's default: 2), the front-end tracks all")
      .atLeast(1);
  s.add("max_bad_frames", o.max_bad_frames,
        "undecodable frames skipped in a row (each counted in summary.json) before the run stops, 0 = stop at the first")
      .atLeast(0);
  s.nested("faults", o.faults);
}

namespace {

/// A run of options already validated.
RunResult run(io::SensorSource& source, const RunOptions& o, const RunHooks& hooks) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool mono = o.mode == "mono";
  const io::Rig& rig = source.rig();
  const std::size_t n_cameras = mono ? 1 : 2;
  if (rig.cameras.size() < n_cameras)
    throw InputError(fmt::format("{} mode needs {} cameras, the source has {}", o.mode, n_cameras, rig.cameras.size()),
                     {"", 0, "mode"});
  const std::vector<camera::CameraCalibration> cameras(rig.cameras.begin(), rig.cameras.begin() + n_cameras);
  dnn::registerLearnedExtractors();
  const auto [extractor_name, tracker_name] = frontend::splitFrontendName(o.frontend);
  const auto tracker =
      frontend::makeFrontend(extractor_name, tracker_name, cameras, {o.extractor, o.tracker, o.lk, o.verifier, o.matcher, o.stereo});
  ImuNoise noise = rig.imu.noise;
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
  loop::LoopOptions loop_options = o.loop;
  loop_options.synchronous = o.sequential;
  // Built before any work starts: a missing vocabulary or network is an error at start-up.
  const std::unique_ptr<loop::LoopCloser> closer = loop::makeLoopCloser(rig, loop_options);
  RunResult r;
  r.odometry.source = "dlvins";
  TimingRecorder timing;
  std::atomic<bool> fault_stop{false};  // a data fault's policy stopped the run
  EstimatorStage estimation(rig, cameras, noise, estimator_options, o.faults, closer != nullptr, timing, r, fault_stop);
  if (hooks.on_pose) estimation.setPoseSink(hooks.on_pose);
  if (hooks.on_progress) estimation.setProgressSink(source.frameCount(), hooks.on_progress);
  if (hooks.on_frame) estimation.setFrameSink(hooks.on_frame);

  std::size_t tracked = 0;  // frames the front-end tracked (declared before the group: its stages use it)
  int bad_in_a_row = 0;     // undecodable frames since the last good one (the front-end's thread)
  StageGroup group(o.sequential ? Schedule::Sequential : Schedule::Threaded);
  std::atomic<bool> interrupted{false};
  Pull<io::Measurement> measurements = [&source, &hooks, &interrupted, &fault_stop]() -> std::optional<io::Measurement> {
    if (hooks.stop && hooks.stop->load()) {
      interrupted = true;
      return std::nullopt;
    }
    if (fault_stop.load()) return std::nullopt;
    return source.next();
  };
  // Decode-ahead: a frame's images are decoded on a thread of their own, then queued with the IMU
  // samples around it (about 16 measurements per frame in EuRoC). A decoding error is left for
  // the front-end to raise again at that frame, in order.
  if (group.schedule() == Schedule::Threaded && o.decode_ahead > 0)
    measurements = group.stage<io::Measurement, io::Measurement>(
        "decode", measurements,
        [](io::Measurement& m, const Emit<io::Measurement>& emit) {
          if (const auto* frame = std::get_if<ImageFrame>(&m))
            for (const auto& im : frame->images) decodeQuietly(im);
          emit(std::move(m));
        },
        16 * static_cast<std::size_t>(o.decode_ahead));
  // Front-end: tracks every frame; IMU samples pass through in order.
  const Pull<FrontendEvent> events = group.stage<io::Measurement, FrontendEvent>(
      "frontend", measurements,
      [&](io::Measurement& m, const Emit<FrontendEvent>& emit) {
        if (const auto* imu = std::get_if<ImuSample>(&m)) {
          FrontendEvent e;
          e.imu = *imu;
          emit(std::move(e));
          return;
        }
        const auto& frame = std::get<ImageFrame>(m);
        ScopedTimer ft(timing, "frontend");
        FrontendEvent e;
        e.features.t_ns = frame.t_ns;
        e.features.seq = frame.seq;
        // A frame the front-end does not track: logged by the estimator's stage, in order.
        const auto untracked = [&](FaultKind kind, FaultAction action, std::string detail) {
          e.fault = DataFault{frame.t_ns, kind, action, std::move(detail)};
          emit(std::move(e));
        };
        std::size_t usable = std::min(n_cameras, frame.images.size());
        if (usable < n_cameras) {
          // A stereo frame without its cam1 image (the source found no partner within its sync tolerance).
          const std::string detail = "no cam1 image within the sync tolerance";
          if (o.faults.stereo_partner == "skip") return untracked(FaultKind::StereoPartnerMissing, FaultAction::Skipped, detail);
          if (o.faults.stereo_partner == "stop") return untracked(FaultKind::StereoPartnerMissing, FaultAction::Stopped, detail);
          e.fault = DataFault{frame.t_ns, FaultKind::StereoPartnerMissing, FaultAction::Mono, detail};
        }
        std::vector<const Image8U*> images;
        try {
          for (std::size_t c = 0; c < usable; ++c) images.push_back(&frame.images[c].get());
        } catch (const InputError& error) {
          // A broken image is a counted skip (the IMU goes on), up to max_bad_frames in a row.
          if (++bad_in_a_row > o.max_bad_frames) throw;
          return untracked(FaultKind::BadFrame, FaultAction::Skipped,
                           fmt::format("{} (skipped: {} in a row, at most {})", error.what(), bad_in_a_row, o.max_bad_frames));
        }
        bad_in_a_row = 0;
        e.features = tracker->track(frame.t_ns, frame.seq, images);
        e.frontend_ms = ft.stop();
        // The runtime table's split: extraction, and the rest of the front-end (tracking or matching).
        timing.record("extract", e.features.stats.extract_ms);
        timing.record("track", e.frontend_ms - e.features.stats.extract_ms);
        e.estimate = tracked++ % static_cast<std::size_t>(o.estimate_every) == 0;
        if (closer) e.images.assign(frame.images.begin(), frame.images.begin() + static_cast<long>(images.size()));
        emit(std::move(e));
      },
      static_cast<std::size_t>(o.queue_capacity));
  // Loop closer: a sink stage fed with the estimator's keyframe events; its drift correction goes
  // back into the estimator from the loop thread.
  // A loop closer that fails mid-run stops, with the reason logged; the odometry carries on.
  std::string loop_stopped;
  if (closer)
    estimation.setKeyframeSink(group.sink<loop::Keyframe>(
        "loop",
        [&](loop::Keyframe& k) {
          if (!loop_stopped.empty()) return;
          try {
            closer->add(k);
            if (const auto drift = closer->drift()) estimation.estimator().setDriftCorrection(*drift);
          } catch (const std::exception& e) {
            loop_stopped = fmt::format("{}: {}", formatSeconds(k.event.t_ns), e.what());
            spdlog::error("loop closure stopped at {}; the odometry goes on", loop_stopped);
          }
        },
        64));
  // Estimator, on the caller's thread (and, sequential, every stage with it).
  const double caller_cpu0 = threadCpuSeconds();
  drain<FrontendEvent>(
      group, events, [&](FrontendEvent& e) { estimation.consume(e); }, [&] { estimation.finish(); });
  r.cpu_s = group.cpuSeconds();
  r.cpu_s[group.schedule() == Schedule::Sequential ? "all_stages" : "estimator"] = threadCpuSeconds() - caller_cpu0;
  if (closer) {
    if (loop_stopped.empty()) {
      try {
        closer->finish();
      } catch (const std::exception& e) {
        loop_stopped = fmt::format("finish: {}", e.what());
        spdlog::error("loop closure stopped at {}", loop_stopped);
      }
    }
    r.loop_closer = closer->name();
    r.loop = closer->report();
    if (loop_stopped.empty()) {
      const auto corrections = closer->corrections();
      if (!corrections.empty()) {
        r.loop_final.stamps = r.odometry.stamps;
        r.loop_final.source = r.odometry.source;
        r.loop_final.poses = loop::correctPath(corrections, r.odometry.stamps, r.odometry.poses);
      }
    }
    r.loop.stopped = loop_stopped;
  }
  r.timing = timing.allStats();
  for (const auto& [stage, stats] : r.loop.timing) r.timing[stage] = stats;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.interrupted = interrupted.load();
  r.source_name = source.name();
  r.source_counters = source.counters();
  return r;
}

}  // namespace

RunResult runPipeline(const std::filesystem::path& dataset, const RunOptions& o, const RunHooks& hooks) {
  config::validateOptions("", o);  // before the source reads anything
  io::SourceOptions source_options = o.reader;
  // The mode decides which cameras the source delivers: cam0 alone in mono.
  if (o.mode == "mono") source_options.max_cameras = 1;
  io::bag::registerBagSources();
  const auto source = io::openSource(o.source, dataset, source_options);
  return run(*source, o, hooks);
}

RunResult runPipeline(io::SensorSource& source, const RunOptions& o, const RunHooks& hooks) {
  config::validateOptions("", o);
  return run(source, o, hooks);
}

void registerRunOptions(RunOptions& o, config::OptionRegistry& r) { r.describe("", o); }

void composeRunOptions(RunOptions& o, const std::filesystem::path& configs_dir, const std::string& dataset,
                       const std::vector<std::string>& extra_files, const std::vector<std::string>& assignments) {
  dnn::registerLearnedExtractors();
  config::OptionRegistry registry;
  registerRunOptions(o, registry);
  // The front-end and mode may themselves be set on the command line: apply those first.
  for (const auto& a : assignments)
    if (a.rfind("frontend=", 0) == 0 || a.rfind("mode=", 0) == 0) registry.setAssignment(a);
  // A dataset config by name (configs/datasets/<name>.yaml) or as a file of the user's.
  const bool is_file = dataset.find('/') != std::string::npos || std::filesystem::path(dataset).extension() == ".yaml";
  const auto dataset_file = is_file ? std::filesystem::path(dataset) : configs_dir / "datasets" / (dataset + ".yaml");
  if (!std::filesystem::exists(dataset_file))
    throw InputError("no such dataset configuration", {dataset_file.string(), 0, "--dataset-config"});
  registry.loadYaml(dataset_file);
  // Relative calibration and mask paths in it resolve beside it.
  o.reader.config_dir = std::filesystem::absolute(dataset_file).parent_path().string();
  // The extractor's settings, the tracker's, those of the pair (when it has any), then the mode's:
  // each file present is read, later keys override earlier ones.
  const auto [extractor, tracker] = frontend::splitFrontendName(o.frontend);
  const std::string frontend = o.frontend, mode = o.mode;
  for (const auto& file : {configs_dir / "extractors" / (extractor + ".yaml"), configs_dir / "trackers" / (tracker + ".yaml"),
                           configs_dir / "frontends" / (frontend + ".yaml"), configs_dir / "modes" / (mode + ".yaml")})
    if (std::filesystem::exists(file)) registry.loadYaml(file);
  for (const auto& f : extra_files) registry.loadYaml(f);
  for (const auto& a : assignments) registry.setAssignment(a);
  registry.validate();
}

std::string describeParts() {
  dnn::registerLearnedExtractors();
  io::bag::registerBagSources();
  std::string out;
  const auto section = [&out](const std::string& title, const auto& registry) {
    out += title + ":\n";
    for (const auto& [name, description] : registry.list()) out += fmt::format("  {:<12} {}\n", name, description);
  };
  section("sources (--source; auto detects from the path)", io::sourceRegistry());
  section("extractors (--extractor)", frontend::extractorRegistry());
  section("trackers (--tracker)", frontend::trackerRegistry());
  section("verifiers (--set verifier.name=...)", frontend::verifierRegistry());
  section("matchers (the lg and nn trackers; dlvins match --matcher)", frontend::matcherRegistry());
  section("loop closers (--loop)", loop::loopCloserRegistry());
  out += "front-ends (--frontend <extractor>_<tracker>): any extractor with any tracker, e.g. gftt_lk, xfeat_lk, xfeat_lg, aliked_nn\n";
  return out;
}

std::vector<std::pair<std::string, std::string>> composedOptionValues(RunOptions options) {
  config::OptionRegistry registry;
  registerRunOptions(options, registry);
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& key : registry.keys()) out.emplace_back(key, registry.value(key));
  return out;
}

void writeRunOutputs(const RunResult& r, const std::filesystem::path& out, const RunProvenance* provenance,
                     bool write_frame_logs) {
  if (!r.odometry.empty()) io::writeTrajectory(r.odometry, out / "odometry.tum", io::TrajectoryFormat::Tum);
  if (!r.loop_closed.empty()) io::writeTrajectory(r.loop_closed, out / "loop.tum", io::TrajectoryFormat::Tum);
  if (!r.loop_final.empty()) io::writeTrajectory(r.loop_final, out / "loop_final.tum", io::TrajectoryFormat::Tum);
  if (!r.loop_closer.empty()) {
    fmt::memory_buffer loops;
    fmt::format_to(std::back_inserter(loops),
                   "t_query_ns,t_candidate_ns,similarity,matches,inliers_f,inliers_pnp,accepted,reason,"
                   "tx_m,ty_m,tz_m,qw,qx,qy,qz,sigma_t_m,sigma_yaw_rad\n");
    // After the eight columns: the verified loop edge T_candidate_query (empty when the
    // candidate failed verification), for checking loops against ground truth (dlvins eval loops).
    for (const auto& l : r.loop.records) {
      fmt::format_to(std::back_inserter(loops), "{},{},{:.4f},{},{},{},{},{}", l.t_query_ns, l.t_candidate_ns,
                     l.similarity, l.matches, l.inliers_f, l.inliers_pnp, l.accepted ? 1 : 0, l.reason);
      if (l.verified) {
        const auto& t = l.T_candidate_query.translation();
        const auto& q = l.T_candidate_query.quaternion();
        fmt::format_to(std::back_inserter(loops), ",{:.5f},{:.5f},{:.5f},{:.7f},{:.7f},{:.7f},{:.7f},{:.5f},{:.6f}\n",
                       t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z(), l.sigma_t_m, l.sigma_yaw_rad);
      } else {
        fmt::format_to(std::back_inserter(loops), ",,,,,,,,,\n");
      }
    }
    writeFileAtomically(out / "loops.csv", std::string_view(loops.data(), loops.size()));
  }
  if (write_frame_logs) {
    FrameLogWriter logs(out);
    for (const auto& f : r.frames) logs.append(f);
    logs.finish();
  }
  nlohmann::json j;
  j["frames_in"] = r.frames_in;
  j["frames_processed"] = r.odometry.size();
  j["wall_s"] = r.wall_s;
  j["fps"] = r.wall_s > 0.0 ? static_cast<double>(r.frames_in) / r.wall_s : 0.0;
  j["init_time_s"] = r.init_time_s;
  j["failures"] = r.failures;
  j["failure_reasons"] = r.reset_reasons;
  j["time_offset_s"] = r.time_offset_s;
  j["loop_keyframes"] = r.loop_keyframes;
  j["interrupted"] = r.interrupted;
  // CPU time per stage thread and its share of the wall time (1 = a core kept busy throughout).
  for (const auto& [stage, cpu] : r.cpu_s)
    j["cpu"][stage] = {{"cpu_s", cpu}, {"utilization", r.wall_s > 0.0 ? cpu / r.wall_s : 0.0}};
  j["bad_frames"] = r.bad_frames.size();
  j["bad_frame_list"] = r.bad_frames;
  j["source"] = {{"name", r.source_name}, {"counters", r.source_counters}};
  // Faults in the data: counted per kind, listed with their time (the first kListedFaults of a kind).
  nlohmann::json faults = nlohmann::json::array();
  for (const auto& f : r.faults)
    faults.push_back({{"t_ns", f.t_ns}, {"kind", name(f.kind)}, {"action", name(f.action)}, {"detail", f.detail}});
  int total = 0;
  for (const auto& [kind, n] : r.fault_counts) total += n;
  j["faults"] = {{"count", total}, {"by_kind", r.fault_counts}, {"list", faults}, {"stopped_by", r.stopped_by_fault}};
  if (!r.loop_closer.empty()) {
    const auto& l = r.loop;
    j["loop"] = {{"closer", r.loop_closer},          {"database_keyframes", l.keyframes},
                 {"queries", l.queries},             {"candidates", l.records.size()},
                 {"verified", l.verified},           {"accepted", l.accepted},
                 {"rejected_by_graph", l.rejected_by_graph}, {"optimizations", l.optimizations},
                 {"keyframes_with_learned_descriptors", l.learned_descriptors},
                 {"keyframes_with_brief", l.brief_descriptors},
                 {"stopped", l.stopped}};
  }
  for (const auto& [stage, s] : r.timing)
    j["timing_ms"][stage] = {{"mean", s.mean_ms}, {"p95", s.p95_ms}, {"max", s.max_ms}, {"count", s.count}};
  if (provenance) {
    nlohmann::ordered_json options = nlohmann::ordered_json::object();
    for (const auto& [key, value] : provenance->options) options[key] = value;
    j["provenance"] = {{"version", provenance->version},
                       {"dataset", provenance->dataset},
                       {"command_line", provenance->command_line},
                       {"options", nlohmann::json::parse(options.dump())}};
  }
  writeFileAtomically(out / "summary.json", j.dump(2) + "\n");
}

}  // namespace dlvins::pipeline
