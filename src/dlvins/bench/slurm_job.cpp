#include "dlvins/bench/slurm_job.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::bench {
namespace {

std::optional<std::size_t> parseIndex(const std::string& text) {
  if (text.empty() || text.size() > 18 || !std::all_of(text.begin(), text.end(), ::isdigit)) return std::nullopt;
  return static_cast<std::size_t>(std::stoull(text));
}

std::vector<std::string> splitWords(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> words;
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(text);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!text.empty() && text.back() == sep) parts.emplace_back();
  return parts;
}

/// "1:0" (exit:signal, sacct) as an exit status: the signal's 128 + N when a signal ended it.
int sacctExitCode(const std::string& text) {
  const auto parts = split(text, ':');
  const auto code = parts.empty() ? std::nullopt : parseIndex(parts[0]);
  const auto signal = parts.size() > 1 ? parseIndex(parts[1]) : std::optional<std::size_t>(0);
  if (!code || !signal) return -1;
  return *signal != 0 ? 128 + static_cast<int>(*signal) : static_cast<int>(*code);
}

/// squeue's exit_code field: a raw wait status (256 = exit 1, 9 = SIGKILL).
int waitStatusExitCode(const std::string& text) {
  const auto raw = parseIndex(text);
  if (!raw) return -1;
  const int status = static_cast<int>(*raw);
  return (status & 0x7f) != 0 ? 128 + (status & 0x7f) : (status >> 8) & 0xff;
}

void addTasks(std::vector<SlurmTaskState>& tasks, const std::string& task_field, const std::string& state,
              int exit_code) {
  const auto indices = parseSlurmArraySpec(task_field);
  if (!indices) return;
  for (std::size_t i : *indices) tasks.push_back({i, state, exit_code});
}

}  // namespace

std::string slurmArraySpec(std::vector<std::size_t> indices, int max_parallel) {
  if (indices.empty()) throw InputError("a Slurm array needs at least one index");
  std::sort(indices.begin(), indices.end());
  indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  std::string spec;
  for (std::size_t i = 0; i < indices.size();) {
    std::size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!spec.empty()) spec += ',';
    spec += std::to_string(indices[i]);
    if (j > i) spec += fmt::format("{}{}", j == i + 1 ? ',' : '-', indices[j]);
    i = j + 1;
  }
  if (max_parallel > 0) spec += fmt::format("%{}", max_parallel);
  return spec;
}

std::optional<std::vector<std::size_t>> parseSlurmArraySpec(const std::string& spec_in) {
  std::string spec = spec_in;
  if (!spec.empty() && spec.front() == '[') {
    if (spec.back() != ']') return std::nullopt;
    spec = spec.substr(1, spec.size() - 2);
  }
  if (const auto percent = spec.find('%'); percent != std::string::npos) spec.resize(percent);
  if (spec.empty()) return std::nullopt;
  std::vector<std::size_t> indices;
  for (const auto& part : split(spec, ',')) {
    const auto dash = part.find('-');
    if (dash == std::string::npos) {
      const auto i = parseIndex(part);
      if (!i) return std::nullopt;
      indices.push_back(*i);
      continue;
    }
    // "a-b" or "a-b:step"
    const auto colon = part.find(':');
    const auto first = parseIndex(part.substr(0, dash));
    const auto last =
        parseIndex(part.substr(dash + 1, colon == std::string::npos ? std::string::npos : colon - dash - 1));
    const auto step = colon == std::string::npos ? std::optional<std::size_t>(1) : parseIndex(part.substr(colon + 1));
    if (!first || !last || !step || *step == 0 || *last < *first || *last - *first > 10'000'000) return std::nullopt;
    for (std::size_t i = *first; i <= *last; i += *step) indices.push_back(i);
  }
  return indices;
}

std::string shellQuote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

std::string slurmJobScript(const std::vector<std::string>& task_argv) {
  if (task_argv.empty()) throw InputError("the Slurm task command is empty");
  std::string script =
      "#!/bin/sh\n"
      "# Written by dlvins bench sweep: each task of the array job runs one run of the sweep.\n"
      ": \"${SLURM_ARRAY_TASK_ID:?this script runs as a task of a Slurm array job}\"\n"
      "exec";
  for (const auto& word : task_argv) {
    script += ' ';
    script += shellQuote(word);
  }
  script += " --index \"$SLURM_ARRAY_TASK_ID\"\n";
  return script;
}

std::string slurmTimeLimit(double seconds) {
  const auto minutes = static_cast<long long>(std::ceil(seconds / 60.0));
  return fmt::format("{}-{:02}:{:02}:00", minutes / 1440, (minutes / 60) % 24, minutes % 60);
}

std::vector<std::string> sbatchArgv(const SlurmOptions& options, const std::vector<std::size_t>& indices,
                                    const std::filesystem::path& script) {
  if (!options.work_dir.is_absolute())
    throw InputError("the Slurm work folder must be an absolute path", {options.work_dir.string(), 0, "work_dir"});
  std::string log_dir;
  for (char c : options.work_dir.string()) {
    if (c == '\\')
      throw InputError("Slurm reads a '\\' in an output path as 'no patterns': choose a folder without one",
                       {options.work_dir.string(), 0, "work_dir"});
    log_dir += c == '%' ? std::string("%%") : std::string(1, c);
  }
  std::vector<std::string> argv = {options.sbatch, "--parsable", fmt::format("--job-name={}", options.job_name),
                                   fmt::format("--array={}", slurmArraySpec(indices, options.max_parallel)),
                                   fmt::format("--output={}/task_%a.log", log_dir)};
  if (options.task_time_limit_s > 0)
    argv.push_back(fmt::format("--time={}", slurmTimeLimit(options.task_time_limit_s)));
  argv.insert(argv.end(), options.sbatch_args.begin(), options.sbatch_args.end());
  argv.push_back(script.string());
  return argv;
}

std::optional<std::string> parseSbatchJobId(const std::string& out) {
  std::string first = out.substr(0, out.find_first_of(";\n"));
  while (!first.empty() && std::isspace(static_cast<unsigned char>(first.back()))) first.pop_back();
  if (!parseIndex(first)) return std::nullopt;
  return first;
}

bool isFinalSlurmState(const std::string& state) {
  static const char* const kFinal[] = {"COMPLETED", "FAILED",    "CANCELLED",    "TIMEOUT",
                                       "NODE_FAIL", "PREEMPTED", "BOOT_FAIL",    "OUT_OF_MEMORY",
                                       "DEADLINE",  "REVOKED",   "SPECIAL_EXIT", "UNKNOWN"};
  return std::any_of(std::begin(kFinal), std::end(kFinal), [&](const char* s) { return state == s; });
}

std::vector<SlurmTaskState> parseSqueueTasks(const std::string& out, bool with_exit_code) {
  std::vector<SlurmTaskState> tasks;
  for (const auto& line : split(out, '\n')) {
    const auto words = splitWords(line);
    if (words.size() < (with_exit_code ? 3u : 2u)) continue;
    addTasks(tasks, words[0], words[1], with_exit_code ? waitStatusExitCode(words[2]) : -1);
  }
  return tasks;
}

std::vector<SlurmTaskState> parseSacctTasks(const std::string& out, const std::string& job_id) {
  std::vector<SlurmTaskState> tasks;
  const std::string prefix = job_id + "_";
  for (const auto& line : split(out, '\n')) {
    const auto fields = split(line, '|');
    if (fields.size() < 3 || fields[0].rfind(prefix, 0) != 0) continue;
    const auto words = splitWords(fields[1]);  // "CANCELLED by 0"
    if (words.empty()) continue;
    addTasks(tasks, fields[0].substr(prefix.size()), words[0], sacctExitCode(fields[2]));
  }
  return tasks;
}

}  // namespace dlvins::bench
