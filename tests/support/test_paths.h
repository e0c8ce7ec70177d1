#pragma once
/// \file
/// Paths the tests read: the repo root and ../shared beside it (skipped with a message if absent).

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace dlvins::testing {

/// The repository root (where CMakeLists.txt is).
std::filesystem::path sourceDir();
/// ../shared next to the repository root; empty path when it is not there.
std::filesystem::path sharedDir();
/// A fresh, empty temporary directory unique to the calling test.
std::filesystem::path makeTempDir(const std::string& tag);
/// Writes `text` to `path` (creating parent directories) and returns the path.
std::filesystem::path writeFile(const std::filesystem::path& path, const std::string& text);

}  // namespace dlvins::testing

/// Skips the current test when ../shared is absent (a user's fresh clone); CI always has it.
#define DLVINS_REQUIRE_SHARED()                                                                 \
  do {                                                                                          \
    if (::dlvins::testing::sharedDir().empty())                                                 \
      GTEST_SKIP() << "../shared not found next to the repository; skipping real-data test";    \
  } while (0)
