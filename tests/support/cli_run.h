#pragma once
/// \file
/// Runs the dlvins binary like a user (for tests that define DLVINS_BINARY_PATH): exit code and
/// stdout + stderr. DLVINS_BINARY overrides the binary built beside the test (e.g. an installed one).
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace dlvins::testing {

struct CliRun {
  int rc = -1;
  std::string out;  ///< stdout and stderr together
};

inline CliRun runDlvins(const std::string& args) {
  const char* env = std::getenv("DLVINS_BINARY");
  CliRun r;
  const std::string cmd = std::string(env ? env : DLVINS_BINARY_PATH) + " " + args + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, pipe)) r.out += buf;
  const int status = ::pclose(pipe);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace dlvins::testing
