#include "support/test_paths.h"

#include <cstdlib>
#include <fstream>
#include <functional>
#include <string>

namespace dlvins::testing {

std::filesystem::path sourceDir() {
  if (const char* env = std::getenv("DLVINS_SOURCE_DIR")) return env;
  return DLVINS_SOURCE_DIR;
}

std::filesystem::path sharedDir() {
  const auto dir = sourceDir().parent_path() / "shared";
  return std::filesystem::is_directory(dir / "data") ? dir : std::filesystem::path{};
}

std::filesystem::path makeTempDir(const std::string& tag) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = tag;
  if (info) name += std::string("_") + info->test_suite_name() + "_" + info->name();
  for (char& c : name)
    if (c == '/') c = '_';
  // One folder per checkout: test runs of two checkouts on one machine must not share files.
  const auto checkout = std::to_string(std::hash<std::string>{}(sourceDir().string()) % 1000000007u);
  const auto dir = std::filesystem::temp_directory_path() / ("dlvins_tests_" + checkout) / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::filesystem::path writeFile(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

}  // namespace dlvins::testing
