#include "dlvins/bench/sweep_runner.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dlvins/bench/process.h"
#include "dlvins/core/error.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/frontend/tracker.h"
#include "dlvins/loop/loop_closer.h"

namespace dlvins::bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

void checkParts(const SweepSpec& spec) {
  const auto where = [&spec](const char* key) { return InputLocation{spec.file.string(), 0, key}; };
  for (const auto& f : spec.frontends) {
    const auto [extractor, tracker] = frontend::splitFrontendName(f);
    if (!frontend::extractorRegistry().has(extractor))
      throw InputError(fmt::format("front-end '{}': no extractor '{}' (known: {})", f, extractor,
                                   fmt::join(frontend::extractorRegistry().names(), ", ")),
                       where("frontends"));
    if (!frontend::trackerRegistry().has(tracker))
      throw InputError(fmt::format("front-end '{}': no tracker '{}' (known: {})", f, tracker,
                                   fmt::join(frontend::trackerRegistry().names(), ", ")),
                       where("frontends"));
  }
  for (const auto& l : spec.loops)
    if (l != "none" && !loop::loopCloserRegistry().has(l))
      throw InputError(fmt::format("no loop closer '{}' (known: none, {})", l,
                                   fmt::join(loop::loopCloserRegistry().names(), ", ")),
                       where("loops"));
}

}  // namespace

std::string formatDuration(double s) {
  const long t = std::lround(std::max(0.0, s));
  if (t >= 3600) return fmt::format("{}h{:02d}m{:02d}s", t / 3600, (t / 60) % 60, t % 60);
  if (t >= 60) return fmt::format("{}m{:02d}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

fs::path runsRoot(const SweepSpec& spec, const fs::path& db) {
  if (!spec.out_dir.empty()) return spec.out_dir;
  const fs::path abs = fs::absolute(db);
  return abs.parent_path() / (abs.stem().string() + "_runs");
}

std::vector<RunRecord> describeSweep(const SweepSpec& spec, const std::vector<RunSpec>& runs) {
  std::vector<RunRecord> records;
  records.reserve(runs.size());
  // Configuration per (dataset, configuration): repeats share it.
  std::map<std::string, RunRecord> by_config;
  for (const auto& run : runs) {
    const std::string key = fmt::format("{}|{}|{}|{}|{}", run.dataset, run.frontend, run.mode, run.loop, run.axesJson());
    auto it = by_config.find(key);
    if (it == by_config.end()) {
      try {
        it = by_config.emplace(key, describeRun(spec, run)).first;
      } catch (const InputError& e) {
        throw InputError(fmt::format("run {} ({}, {}, {}): {}", run.index, spec.datasets[run.dataset].name, run.mode,
                                     run.configurationLabel(), e.detail()),
                         {spec.file.string(), 0, e.where().field});
      }
    }
    RunRecord r = it->second;
    r.repeat = run.repeat;
    r.run_key = runKey(r.config_hash, spec.datasets[run.dataset], run.repeat);
    records.push_back(std::move(r));
  }
  checkParts(spec);
  return records;
}

SweepOutcome runSweep(const SweepSpec& spec, const SweepOptions& o, std::ostream& progress) {
  const auto t0 = Clock::now();
  const std::vector<RunSpec> runs = expandSweep(spec);
  const std::vector<RunRecord> described = describeSweep(spec, runs);
  ResultStore store(o.db);
  const fs::path root = runsRoot(spec, o.db);
  SweepOutcome out;
  out.total = runs.size();

  // Resume: rows present are done; result files of runs that finished without reaching the
  // database (an interrupted sweep, cluster tasks) are ingested.
  std::set<std::string> present = store.keys();
  std::map<std::string, bool> failed_in_db;
  if (o.rerun_failed)
    for (const auto& r : store.all()) failed_in_db[r.run_key] = r.failed;
  std::vector<std::size_t> pending;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const RunRecord& d = described[i];
    if (present.count(d.run_key) && !(o.rerun_failed && failed_in_db[d.run_key])) {
      ++out.already;
      continue;
    }
    const fs::path result = runFolder(root, d) / "result.json";
    if (!o.rerun_failed && fs::exists(result)) {
      try {
        std::ifstream in(result);
        RunRecord r = RunRecord::fromJson(nlohmann::json::parse(in));
        if (r.run_key == d.run_key) {
          store.put(r);
          ++out.ingested;
          continue;
        }
      } catch (const std::exception& e) {
        progress << fmt::format("sweep: ignoring {}: {}\n", result.string(), e.what());
      }
    }
    pending.push_back(i);
  }
  progress << fmt::format("sweep '{}': {} runs ({} datasets x {} front-ends x {} modes x {} loop x {} axis values x "
                          "{} repeats); {} in the database, {} ingested, {} to run{}\n",
                          spec.name, runs.size(), spec.datasets.size(), spec.frontends.size(), spec.modes.size(),
                          spec.loops.size(),
                          runs.size() / std::max<std::size_t>(1, spec.datasets.size() * spec.frontends.size() *
                                                                     spec.modes.size() * spec.loops.size() *
                                                                     spec.repeats),
                          spec.repeats, out.already, out.ingested, pending.size(), o.dry_run ? " (dry run)" : "");
  if (o.dry_run) {
    for (const std::size_t i : pending)
      progress << fmt::format("  {:4d} {} | {} | {} | repeat {}\n", i, described[i].dataset, described[i].mode,
                              described[i].label, runs[i].repeat);
    out.left = pending.size();
    return out;
  }
  if (pending.empty()) return out;
  const fs::path dlvins = o.dlvins.empty() ? selfExecutable() : o.dlvins;

  if (o.remote) {
    o.remote(pending, progress);
    for (const std::size_t i : pending) {
      const fs::path result = runFolder(root, described[i]) / "result.json";
      RunRecord r = described[i];
      if (fs::exists(result)) {
        try {
          std::ifstream in(result);
          r = RunRecord::fromJson(nlohmann::json::parse(in));
        } catch (const std::exception& e) {
          r.failed = true;
          r.failure_reason = fmt::format("unreadable {}: {}", result.string(), e.what());
        }
      } else if (o.cancel && o.cancel->load()) {
        ++out.left;
        continue;
      } else {
        r.failed = true;
        r.failure_reason = "the cluster task wrote no result (see its task log)";
      }
      store.put(r);
      ++out.ran;
      out.failed += r.failed ? 1 : 0;
    }
    out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    out.interrupted = o.cancel && o.cancel->load();
    return out;
  }

  // The local pool.
  std::mutex m;
  std::condition_variable cv;
  std::size_t next = 0, running = 0, finished = 0;
  double run_seconds = 0.0;
  const auto line = [&]() {
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    const std::size_t left = pending.size() - finished - running;
    std::string eta = "?";
    if (finished > 0)
      eta = formatDuration(run_seconds / finished * (static_cast<double>(left) + 0.5 * running) /
                           std::max(1, o.jobs));
    return fmt::format("[sweep] {}/{} done | {} running | {} failed | {} elapsed | ~{} left\n", finished + out.already +
                       out.ingested, out.total, running, out.failed, formatDuration(elapsed), eta);
  };
  const auto worker = [&]() {
    for (;;) {
      std::size_t i = 0;
      {
        std::unique_lock lock(m);
        if (next >= pending.size() || (o.cancel && o.cancel->load())) return;
        i = pending[next++];
        ++running;
      }
      RunRecord r;
      std::string error;
      try {
        r = executeRun(spec, runs[i], root, dlvins, o.cancel);
      } catch (const std::exception& e) {
        r = described[i];
        r.failed = true;
        r.failure_reason = fmt::format("could not run: {}", e.what());
      }
      std::unique_lock lock(m);
      --running;
      if (o.cancel && o.cancel->load()) {
        ++out.left;  // stopped half-way: not a result
        cv.notify_all();
        continue;
      }
      store.put(r);
      ++finished;
      ++out.ran;
      run_seconds += std::isfinite(r.wall_s) ? r.wall_s : 0.0;
      if (r.failed) {
        ++out.failed;
        progress << fmt::format("[sweep] run {} failed ({} {} {}): {}\n", i, r.dataset, r.mode, r.label, r.failure_reason);
      }
      progress << line() << std::flush;
      cv.notify_all();
    }
  };
  std::vector<std::jthread> pool;
  for (int k = 0; k < std::max(1, o.jobs); ++k) pool.emplace_back(worker);
  {
    std::unique_lock lock(m);
    while (finished + out.left < pending.size() && !(o.cancel && o.cancel->load() && running == 0)) {
      if (!cv.wait_for(lock, std::chrono::duration<double>(o.progress_period_s), [&] {
            return finished + out.left >= pending.size() || (o.cancel && o.cancel->load() && running == 0);
          }))
        progress << line() << std::flush;
    }
  }
  pool.clear();
  out.left = pending.size() - finished;
  out.interrupted = o.cancel && o.cancel->load();
  out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace dlvins::bench
