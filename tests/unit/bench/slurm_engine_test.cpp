// The Slurm engine against a real one-node cluster that the test starts itself (skipped, with the
// daemons' log tails, where it cannot start): a sparse array of a tiny task, states, progress, and
// SIGINT cancelling the job.
#include <gtest/gtest.h>

#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include "dlvins/bench/capture_command.h"
#include "dlvins/bench/slurm_engine.h"
#include "support/slurm_cluster.h"
#include "support/test_paths.h"

namespace dlvins::bench {
namespace {

namespace fs = std::filesystem;

std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

class SlurmEngineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { cluster_ = std::make_unique<testing::SlurmCluster>(90.0); }
  static void TearDownTestSuite() { cluster_.reset(); }
  void SetUp() override {
    if (!cluster_->ok()) GTEST_SKIP() << "no local Slurm cluster: " << cluster_->whyNot();
  }

  /// A task in the style of `dlvins bench sweep-task`: writes out_<index> (its arguments, one a
  /// line), sleeps `sleep_s`, exits 1 for index `failing`.
  static fs::path writeTask(const fs::path& dir, int failing, double sleep_s) {
    const auto task = testing::writeFile(dir / "task dir" / "task.sh", R"(#!/bin/sh
out=$(dirname "$0")
index=
for a in "$@"; do [ "$prev" = --index ] && index=$a; prev=$a; done
printf '%s\n' "$@" > "$out/out_$index"
sleep )" + std::to_string(sleep_s) + R"(
[ "$index" = )" + std::to_string(failing) + R"( ] && exit 1
exit 0
)");
    return task;
  }

  static SlurmOptions options(const fs::path& work) {
    SlurmOptions o;
    o.work_dir = work;
    o.poll_s = 0.2;
    return o;
  }

  static std::unique_ptr<testing::SlurmCluster> cluster_;
};

std::unique_ptr<testing::SlurmCluster> SlurmEngineTest::cluster_;

TEST_F(SlurmEngineTest, RunsASparseArrayAndReportsStatesAndProgress) {
  const auto dir = cluster_->dir() / "sparse";
  const auto task = writeTask(dir, 3, 1.0);
  SlurmOptions o = options(dir / "work");
  o.max_parallel = 2;
  const std::vector<std::string> argv = {"/bin/sh", task.string(), "--label", "it's a \"test\" $HOME"};

  EXPECT_TRUE(slurmAvailable(o));
  std::vector<SlurmProgress> seen;
  const auto states = runSlurmArray({4, 1, 3}, argv, o, [&](const SlurmProgress& p) { seen.push_back(p); });

  ASSERT_EQ(states.size(), 3u);
  const std::vector<std::size_t> indices = {1, 3, 4};
  for (std::size_t k = 0; k < 3; ++k) {
    const auto i = indices[k];
    EXPECT_EQ(states[k].index, i);
    const auto out = task.parent_path() / ("out_" + std::to_string(i));
    const auto log = o.work_dir / ("task_" + std::to_string(i) + ".log");
    ASSERT_TRUE(fs::exists(out)) << "task " << i << " did not run; its log: " << readFile(log);
    // The arguments arrived as given, quotes and $ included, then --index I.
    EXPECT_EQ(readFile(out), "--label\nit's a \"test\" $HOME\n--index\n" + std::to_string(i) + "\n");
    EXPECT_TRUE(fs::exists(log));
  }
  EXPECT_FALSE(fs::exists(task.parent_path() / "out_2"));  // not in the array
  EXPECT_EQ(states[0].state, "COMPLETED");
  EXPECT_EQ(states[0].exit_code, 0);
  EXPECT_EQ(states[1].state, "FAILED");
  EXPECT_EQ(states[1].exit_code, 1);
  EXPECT_EQ(states[2].state, "COMPLETED");

  ASSERT_GE(seen.size(), 2u);  // at least the first view and the final states
  EXPECT_FALSE(seen.front().job_id.empty());
  EXPECT_EQ(seen.front().total, 3u);
  EXPECT_LT(seen.front().finished, 3u);  // seen while the tasks were still queued or running
  EXPECT_EQ(seen.back().finished, 3u);
  EXPECT_EQ(seen.back().pending + seen.back().running, 0u);
  // This cluster has no accounting: the final states are squeue's, and the engine says so.
  EXPECT_NE(seen.back().note.find("squeue"), std::string::npos) << seen.back().note;
}

std::atomic<int> g_interrupts{0};
extern "C" void countInterrupt(int) { ++g_interrupts; }

TEST_F(SlurmEngineTest, SigintWhileWaitingCancelsTheJob) {
  const auto dir = cluster_->dir() / "cancel";
  const auto task = writeTask(dir, -1, 120.0);
  // The test's own SIGINT handler stands for a caller's: the engine passes the signal on to it.
  struct sigaction count {
  }, old{};
  count.sa_handler = countInterrupt;
  sigemptyset(&count.sa_mask);
  sigaction(SIGINT, &count, &old);
  g_interrupts = 0;
  bool sent = false;
  const auto states =
      runSlurmArray({5, 6}, {"/bin/sh", task.string()}, options(dir / "work"), [&](const SlurmProgress& p) {
        if (p.running > 0 && !sent) {
          sent = true;
          ::kill(::getpid(), SIGINT);
        }
      });
  sigaction(SIGINT, &old, nullptr);
  ASSERT_TRUE(sent) << "no task was ever seen running";
  EXPECT_EQ(g_interrupts.load(), 1);
  ASSERT_EQ(states.size(), 2u);
  for (const auto& s : states) EXPECT_EQ(s.state, "CANCELLED") << "task " << s.index;
}

TEST_F(SlurmEngineTest, SigintWithTheDefaultDispositionCancelsTheJobAndEndsTheProgram) {
  const auto dir = cluster_->dir() / "default";
  const auto task = writeTask(dir, -1, 120.0);
  SlurmOptions o = options(dir / "work");
  o.job_name = "sigint-default";
  // "fast": the dying child is a fork of this process, so it talks to this test's cluster.
  GTEST_FLAG_SET(death_test_style, "fast");
  EXPECT_EXIT(
      {
        ::signal(SIGINT, SIG_DFL);
        runSlurmArray({7}, {"/bin/sh", task.string()}, o, [](const SlurmProgress& p) {
          if (p.running > 0) ::kill(::getpid(), SIGINT);
        });
        std::_Exit(0);
      },
      ::testing::KilledBySignal(SIGINT), "");
  // The program ended, but not before it cancelled its job (COMPLETING while Slurm kills the task).
  CommandOutput queue;
  for (int i = 0; i < 150; ++i) {
    queue = captureCommand({"squeue", "-h", "-r", "-t", "all", "-n", o.job_name, "-o", "%K %T"});
    ASSERT_EQ(queue.exit_code, 0) << queue.err;
    if (queue.out != "7 COMPLETING\n") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  EXPECT_EQ(queue.out, "7 CANCELLED\n");
}

}  // namespace
}  // namespace dlvins::bench
