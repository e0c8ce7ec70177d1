// The Slurm engine's pieces that need no cluster: array specifications, the job script (run by a
// real /bin/sh), sbatch's argv, the parsing of squeue/sacct output, options, and sbatch failing.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dlvins/bench/capture_command.h"
#include "dlvins/bench/slurm_engine.h"
#include "dlvins/bench/slurm_job.h"
#include "dlvins/config/aggregate_fields.h"
#include "dlvins/core/error.h"
#include "support/test_paths.h"

namespace dlvins::bench {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::string line;
  for (char c : text) {
    if (c == '\n') {
      out.push_back(line);
      line.clear();
    } else {
      line += c;
    }
  }
  if (!line.empty()) out.push_back(line);
  return out;
}

TEST(SlurmJob, ArraySpecCompressesSparseIndicesAndThrottles) {
  EXPECT_EQ(slurmArraySpec({7, 1, 2, 3, 5, 5}, 0), "1-3,5,7");
  EXPECT_EQ(slurmArraySpec({3, 4}, 0), "3,4");
  EXPECT_EQ(slurmArraySpec({1, 3, 4}, 2), "1,3,4%2");
  EXPECT_EQ(slurmArraySpec({0}, 16), "0%16");
  EXPECT_THROW(slurmArraySpec({}, 0), InputError);
  // Whatever is written reads back as the same set of indices.
  const std::vector<std::size_t> sparse = {0, 2, 3, 4, 9, 10, 12, 100, 101, 102, 103};
  EXPECT_EQ(parseSlurmArraySpec(slurmArraySpec(sparse, 3)), sparse);
  EXPECT_EQ(parseSlurmArraySpec("[4-9:2%2]"), (std::vector<std::size_t>{4, 6, 8}));
  EXPECT_FALSE(parseSlurmArraySpec("4-x"));
  EXPECT_FALSE(parseSlurmArraySpec("N/A"));
}

TEST(SlurmJob, JobScriptPassesEveryArgumentThroughTheShellUnchanged) {
  const auto dir = testing::makeTempDir("slurm_job");
  // printf prints each word it is given on a line: the shell's view of the script's argv.
  const std::vector<std::string> argv = {"printf",           "%s\\n", "with space", "it's", "say \"hi\"",
                                         "$HOME `id` $(id)", "a\\b",  "*",          "",     "new\nline"};
  const auto script = testing::writeFile(dir / "job.sh", slurmJobScript(argv));
  const auto as_task = captureCommand({"/usr/bin/env", "SLURM_ARRAY_TASK_ID=7", "/bin/sh", script.string()});
  ASSERT_EQ(as_task.exit_code, 0) << as_task.err;
  std::vector<std::string> expected(argv.begin() + 2, argv.end());
  expected.back() = "new";  // printf's "%s\n" splits the last word's newline into a line of its own
  expected.push_back("line");
  expected.push_back("--index");
  expected.push_back("7");
  EXPECT_EQ(lines(as_task.out), expected);
  // Not run by Slurm: the script refuses instead of running an index-less task.
  const auto outside = captureCommand({"/usr/bin/env", "-u", "SLURM_ARRAY_TASK_ID", "/bin/sh", script.string()});
  EXPECT_NE(outside.exit_code, 0);
  EXPECT_NE(outside.err.find("Slurm array"), std::string::npos) << outside.err;
}

TEST(SlurmJob, SbatchArgvNamesArrayLogsTimeAndExtraArguments) {
  SlurmOptions o;
  o.work_dir = "/data/sweep 100%/slurm";
  o.max_parallel = 2;
  o.task_time_limit_s = 3601;  // 60 min 1 s: Slurm counts whole minutes
  o.sbatch_args = {"--partition=debug", "--qos=low"};
  o.job_name = "paper";
  const auto argv = sbatchArgv(o, {4, 1, 3}, "/data/job.sh");
  const std::vector<std::string> expected = {"sbatch",
                                             "--parsable",
                                             "--job-name=paper",
                                             "--array=1,3,4%2",
                                             "--output=/data/sweep 100%%/slurm/task_%a.log",
                                             "--time=0-01:01:00",
                                             "--partition=debug",
                                             "--qos=low",
                                             "/data/job.sh"};
  EXPECT_EQ(argv, expected);
  EXPECT_EQ(slurmTimeLimit(2 * 86400 + 5 * 3600 + 60), "2-05:01:00");
  o.work_dir = "relative/dir";
  EXPECT_THROW(sbatchArgv(o, {1}, "/data/job.sh"), InputError);
}

TEST(SlurmJob, ParsesSbatchSqueueAndSacctOutput) {
  EXPECT_EQ(parseSbatchJobId("123\n"), "123");
  EXPECT_EQ(parseSbatchJobId("77;cluster\n"), "77");
  EXPECT_FALSE(parseSbatchJobId("Submitted batch job 5\n"));
  // squeue -h -r -t all -O ArrayTaskID,State,exit_code as Slurm 22.05 prints it (raw wait statuses).
  const auto squeue = parseSqueueTasks(
      "4                               COMPLETED                       0               \n"
      "1                               RUNNING                         0               \n"
      "3                               FAILED                          256             \n"
      "9                               CANCELLED                       15              \n",
      true);
  ASSERT_EQ(squeue.size(), 4u);
  EXPECT_EQ(squeue[0].index, 4u);
  EXPECT_EQ(squeue[0].state, "COMPLETED");
  EXPECT_EQ(squeue[2].exit_code, 1);
  EXPECT_EQ(squeue[3].exit_code, 128 + 15);
  const auto pending = parseSqueueTasks("[5-7%2] PENDING\n", false);
  ASSERT_EQ(pending.size(), 3u);
  EXPECT_EQ(pending[2].index, 7u);
  // sacct -n -P -X -o JobID,State,ExitCode
  const auto sacct = parseSacctTasks(
      "12_1|COMPLETED|0:0\n12_3|FAILED|1:0\n12_4|CANCELLED by 0|0:15\n"
      "13_1|COMPLETED|0:0\n12_[5-6]|PENDING|0:0\n",
      "12");
  ASSERT_EQ(sacct.size(), 5u);
  EXPECT_EQ(sacct[1].state, "FAILED");
  EXPECT_EQ(sacct[1].exit_code, 1);
  EXPECT_EQ(sacct[2].state, "CANCELLED");
  EXPECT_EQ(sacct[2].exit_code, 128 + 15);
  EXPECT_EQ(sacct[4].index, 6u);
  EXPECT_TRUE(isFinalSlurmState("TIMEOUT"));
  EXPECT_FALSE(isFinalSlurmState("COMPLETING"));
}

TEST(SlurmJob, OptionsAreAllDescribedAndValidated) {
  EXPECT_EQ(config::describedFieldCount<SlurmOptions>(), static_cast<int>(config::aggregateFieldCount<SlurmOptions>()));
  SlurmOptions o;
  o.work_dir = testing::makeTempDir("slurm_options");
  o.poll_s = 0;
  try {
    runSlurmArray({1}, {"/bin/true"}, o, {});
    FAIL() << "poll_s = 0 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("slurm.poll_s"), std::string::npos) << e.what();
  }
  o.poll_s = 1;
  o.max_parallel = -1;
  EXPECT_THROW(runSlurmArray({1}, {"/bin/true"}, o, {}), InputError);
  o.max_parallel = 0;
  EXPECT_TRUE(runSlurmArray({}, {"/bin/true"}, o, {}).empty());  // nothing to do: no Slurm needed
}

TEST(SlurmJob, MissingOrRefusingSbatchIsAnInputErrorWithItsMessage) {
  const auto dir = testing::makeTempDir("slurm_sbatch");
  SlurmOptions o;
  o.work_dir = dir / "work";
  o.sbatch = (dir / "no-such-sbatch").string();
  EXPECT_FALSE(slurmAvailable(o));
  try {
    runSlurmArray({1, 2}, {"/bin/true"}, o, {});
    FAIL() << "a missing sbatch was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-sbatch"), std::string::npos) << e.what();
  }
  const auto refusing =
      testing::writeFile(dir / "sbatch",
                         "#!/bin/sh\necho 'sbatch: error: Batch job submission failed: Invalid partition name' >&2\n"
                         "exit 1\n");
  fs::permissions(refusing, fs::perms::owner_all);
  o.sbatch = refusing.string();
  try {
    runSlurmArray({1, 2}, {"/bin/true"}, o, {});
    FAIL() << "a refused job was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("Invalid partition name"), std::string::npos) << e.what();
  }
  // The job script was written before sbatch was asked.
  EXPECT_TRUE(fs::exists(o.work_dir / "dlvins-sweep.sbatch.sh"));
}

/// A stand-in for a Slurm command: a shell script in `dir`, made executable.
fs::path fakeCommand(const fs::path& dir, const std::string& name, const std::string& body) {
  const auto path = testing::writeFile(dir / name, "#!/bin/sh\n" + body);
  fs::permissions(path, fs::perms::owner_all);
  return path;
}

TEST(SlurmJob, FollowsTheJobThroughSqueueAndTakesSacctsFinalStates) {
  // Scripted Slurm: squeue shows both tasks pending, then 1 running, then the job purged (squeue's
  // "Invalid job id"); sacct has the final word: 1 COMPLETED, 2 TIMEOUT.
  const auto dir = testing::makeTempDir("slurm_fake");
  SlurmOptions o;
  o.work_dir = dir / "work";
  o.poll_s = 0.05;
  o.sbatch = fakeCommand(dir, "sbatch", "printf '%s\\n' \"$@\" > \"$(dirname \"$0\")/sbatch.argv\"\necho '42;c'\n");
  o.squeue = fakeCommand(dir, "squeue", R"(n=$(cat "$(dirname "$0")/polls" 2>/dev/null || echo 0)
echo $((n + 1)) > "$(dirname "$0")/polls"
case $n in
  0) echo "1 PENDING 0"; echo "2 PENDING 0" ;;
  1) echo "1 RUNNING 0"; echo "2 PENDING 0" ;;
  *) echo "slurm_load_jobs error: Invalid job id specified" >&2; exit 1 ;;
esac
)");
  o.sacct = fakeCommand(dir, "sacct", "echo '42_1|COMPLETED|0:0'; echo '42_2|TIMEOUT|0:15'\n");
  std::vector<SlurmProgress> seen;
  const auto states = runSlurmArray({2, 1}, {"/bin/true"}, o, [&](const SlurmProgress& p) { seen.push_back(p); });
  ASSERT_EQ(states.size(), 2u);
  EXPECT_EQ(states[0].index, 1u);
  EXPECT_EQ(states[0].state, "COMPLETED");
  EXPECT_EQ(states[0].exit_code, 0);
  EXPECT_EQ(states[1].state, "TIMEOUT");
  EXPECT_EQ(states[1].exit_code, 128 + 15);
  // Progress: 2 pending; 1 running + 1 pending; both finished (purged); the final states.
  ASSERT_EQ(seen.size(), 4u);
  EXPECT_EQ(seen[0].job_id, "42");
  EXPECT_EQ(seen[0].pending, 2u);
  EXPECT_EQ(seen[1].running, 1u);
  EXPECT_EQ(seen[1].pending, 1u);
  EXPECT_EQ(seen[2].finished, 2u);
  EXPECT_EQ(seen[2].tasks[1].state, "UNKNOWN");  // left the queue unseen: sacct tells
  EXPECT_EQ(seen[3].tasks[1].state, "TIMEOUT");
  EXPECT_TRUE(seen[3].note.empty()) << seen[3].note;
  std::ifstream argv_file(dir / "sbatch.argv");
  std::string text((std::istreambuf_iterator<char>(argv_file)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("--array=1,2\n"), std::string::npos) << text;
  EXPECT_NE(text.find((o.work_dir / "dlvins-sweep.sbatch.sh").string()), std::string::npos) << text;
}

}  // namespace
}  // namespace dlvins::bench
