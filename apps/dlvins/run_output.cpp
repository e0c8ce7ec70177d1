#include "run_output.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include <fmt/format.h>

#include "dlvins/core/error.h"
#include "dlvins/io/trajectory_io.h"

namespace dlvins::app {

namespace fs = std::filesystem;

RunOutput::RunOutput(const fs::path& dir) : dir_(dir) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw InputError(fmt::format("cannot create the output folder: {}", ec.message()), {dir_.string(), 0, "--out"});
  const fs::path lock = dir_ / ".dlvins-run.lock";
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0)
    throw InputError(fmt::format("the output folder is not writable: {}", std::strerror(errno)), {dir_.string(), 0, "--out"});
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    char pid[32] = {};
    const ssize_t n = ::pread(lock_fd_, pid, sizeof pid - 1, 0);
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw InputError(fmt::format("another dlvins run{} is writing into this folder; wait for it or choose another --out",
                                 n > 0 ? fmt::format(" (pid {})", std::string(pid, static_cast<std::size_t>(n))) : ""),
                     {dir_.string(), 0, "--out"});
  }
  const std::string me = std::to_string(::getpid());
  if (::ftruncate(lock_fd_, 0) != 0 || ::pwrite(lock_fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size()))
    throw InputError(fmt::format("the output folder is not writable: {}", std::strerror(errno)), {dir_.string(), 0, "--out"});
}

RunOutput::~RunOutput() {
  if (stream_) std::fclose(stream_);
  if (lock_fd_ >= 0) {
    // The file stays: unlinking it would let a later run lock a new inode while an earlier
    // waiter holds the old one.
    ::flock(lock_fd_, LOCK_UN);
    ::close(lock_fd_);
  }
}

void RunOutput::begin() {
  std::error_code ec;
  for (const char* f : {"odometry.tum", "odometry.tum.part", "loop.tum", "loop_final.tum", "loops.csv", "summary.json",
                        "feature_tracker.csv", "feature_tracker.csv.part", "estimator_metrics.csv",
                        "estimator_metrics.csv.part"})
    fs::remove(dir_ / f, ec);
  stream_ = std::fopen(partial().c_str(), "w");
  if (!stream_)
    throw InputError(fmt::format("cannot write: {}", std::strerror(errno)), {partial().string(), 0, "--out"});
  std::fputs("# timestamp tx ty tz qx qy qz qw\n", stream_);
  std::fflush(stream_);
}

void RunOutput::pose(Timestamp t, const SE3& T_W_B) {
  if (!stream_) return;
  const std::string line = io::tumLine(t, T_W_B);
  std::fputs(line.c_str(), stream_);
  std::fflush(stream_);
}

void RunOutput::end(bool keep_partial) {
  if (stream_) std::fclose(stream_);
  stream_ = nullptr;
  std::error_code ec;
  if (!keep_partial) fs::remove(partial(), ec);
}

}  // namespace dlvins::app
