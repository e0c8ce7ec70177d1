#include "dlvins/bench/sweep_runner.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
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
    r.run_key = runKey(r.config_hash, spec, spec.datasets[run.dataset], run.repeat);
    records.push_back(std::move(r));
  }
  checkParts(spec);
  return records;
}

namespace {

/// A result file's record when it is this run's and worth keeping (not a failure to rerun).
std::optional<RunRecord> readResult(const fs::path& file, const RunRecord& expected, std::ostream& progress) {
  if (!fs::exists(file)) return std::nullopt;
  try {
    std::ifstream in(file);
    RunRecord r = RunRecord::fromJson(nlohmann::json::parse(in));
    if (r.run_key == expected.run_key) return r;
    progress << fmt::format("sweep: ignoring {}: another run's result (its configuration changed since)\n", file.string());
  } catch (const std::exception& e) {
    progress << fmt::format("sweep: ignoring {}: {}\n", file.string(), e.what());
  }
  return std::nullopt;
}

/// Slurm states after which a task without a result is a failed run (it ran and did not finish);
/// any other (CANCELLED, PREEMPTED, NODE_FAIL, BOOT_FAIL, still PENDING, ...) leaves the run to do.
bool taskRanAndFailed(const std::string& state) {
  return state == "FAILED" || state == "TIMEOUT" || state == "OUT_OF_MEMORY" || state == "COMPLETED" ||
         state == "DEADLINE";
}

}  // namespace

SweepOutcome runSweep(const SweepSpec& spec, const SweepOptions& o, std::ostream& progress) {
  const auto t0 = Clock::now();
  const std::vector<RunSpec> runs = expandSweep(spec);
  const std::vector<RunRecord> described = describeSweep(spec, runs);
  // Two runs with one identity would share a folder and a row: a front-end or value listed twice.
  std::map<std::string, std::size_t> first_of;
  for (std::size_t i = 0; i < described.size(); ++i)
    if (const auto [it, added] = first_of.emplace(described[i].run_key, i); !added)
      throw InputError(fmt::format("runs {} and {} are the same run ({}, {}, {}, repeat {}): is something listed twice?",
                                   it->second, i, described[i].dataset, described[i].mode, described[i].label,
                                   described[i].repeat),
                       {spec.file.string(), 0, "frontends"});
  // A dry run writes nothing, not even an empty database.
  std::optional<ResultStore> store;
  if (!o.dry_run)
    store.emplace(o.db);
  else if (fs::exists(o.db))
    store.emplace(ResultStore::openForReading(o.db));
  const fs::path root = runsRoot(spec, o.db);
  SweepOutcome out;
  out.total = runs.size();

  // Resume: rows present are done; result files of runs that finished without reaching the
  // database (an interrupted sweep, cluster tasks) are ingested.
  const std::set<std::string> present = store ? store->keys() : std::set<std::string>{};
  std::map<std::string, bool> failed_in_db;
  if (o.rerun_failed && store)
    for (const auto& r : store->all()) failed_in_db[r.run_key] = r.failed;
  std::vector<std::size_t> pending;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const RunRecord& d = described[i];
    if (present.count(d.run_key) && !(o.rerun_failed && failed_in_db[d.run_key])) {
      ++out.already;
      continue;
    }
    if (const auto r = readResult(runFolder(root, d) / "result.json", d, progress);
        r && !o.dry_run && !(o.rerun_failed && r->failed)) {
      store->put(*r);
      ++out.ingested;
      continue;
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
    const std::map<std::size_t, std::string> states = o.remote(pending, progress);
    for (const std::size_t i : pending) {
      std::optional<RunRecord> r = readResult(runFolder(root, described[i]) / "result.json", described[i], progress);
      const auto st = states.find(i);
      const std::string state = st == states.end() ? "UNKNOWN" : st->second;
      if (!r) {
        if (!taskRanAndFailed(state)) {  // cancelled, preempted, a node failure: still to do
          ++out.left;
          continue;
        }
        r = described[i];
        r->failed = true;
        r->failure_reason = fmt::format("the cluster task ended {} without a result (see its task log)", state);
      }
      store->put(*r);
      ++out.ran;
      out.failed += r->failed ? 1 : 0;
    }
    out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    out.interrupted = o.cancel && o.cancel->load();
    return out;
  }

  // The local pool.
  std::mutex m;
  std::condition_variable cv;
  std::size_t next = 0, running = 0, finished = 0, given_up = 0;
  double run_seconds = 0.0;
  std::string fatal;  // the database could not be written: stop, say why
  std::atomic<bool> stop_all{false};
  const auto stopping = [&] { return stop_all.load() || (o.cancel && o.cancel->load()); };
  const auto line = [&]() {
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    const std::size_t left = pending.size() - finished - given_up - running;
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
        if (next >= pending.size() || stopping()) return;
        i = pending[next++];
        ++running;
      }
      const auto started = Clock::now();
      RunRecord r;
      std::string error;
      try {
        r = executeRun(spec, runs[i], described[i], root, dlvins, &stop_all);
      } catch (const std::exception& e) {
        error = e.what();  // the run could not be started or recorded: not a result of the run
      }
      std::unique_lock lock(m);
      --running;
      if (!error.empty() || r.cancelled || stopping()) {
        ++given_up;  // left to do: a later sweep runs it
        if (!error.empty())
          progress << fmt::format("[sweep] run {} ({} {} {}) not run: {}\n", i, described[i].dataset,
                                  described[i].mode, described[i].label, error);
        cv.notify_all();
        continue;
      }
      try {
        store->put(r);
      } catch (const std::exception& e) {
        fatal = e.what();
        stop_all = true;
        ++given_up;
        cv.notify_all();
        return;
      }
      ++finished;
      ++out.ran;
      run_seconds += std::chrono::duration<double>(Clock::now() - started).count();
      if (r.failed) {
        ++out.failed;
        progress << fmt::format("[sweep] run {} failed ({} {} {}): {}\n", i, r.dataset, r.mode, r.label, r.failure_reason);
      }
      progress << line() << std::flush;
      cv.notify_all();
    }
  };
  // The cancel flag the runs see: the caller's (Ctrl-C) or a fatal error here.
  std::jthread relay([&](std::stop_token st) {
    while (!st.stop_requested()) {
      if (o.cancel && o.cancel->load()) stop_all = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  std::vector<std::jthread> pool;
  for (int k = 0; k < std::max(1, o.jobs); ++k) pool.emplace_back(worker);
  {
    std::unique_lock lock(m);
    const auto done = [&] { return finished + given_up >= pending.size() || (stopping() && running == 0); };
    auto last_line = Clock::now();
    while (!done()) {
      cv.wait_for(lock, std::chrono::milliseconds(500), done);
      if (!done() && Clock::now() - last_line >= std::chrono::duration<double>(o.progress_period_s)) {
        progress << line() << std::flush;
        last_line = Clock::now();
      }
    }
  }
  pool.clear();
  relay.request_stop();
  relay.join();
  if (!fatal.empty()) throw InputError(fmt::format("the sweep stopped: {}", fatal), {o.db.string(), 0, "--db"});
  out.left = pending.size() - finished;
  out.interrupted = o.cancel && o.cancel->load();
  out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace dlvins::bench
