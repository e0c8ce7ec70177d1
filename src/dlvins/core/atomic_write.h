#pragma once
/// \file
/// Writing output files so that a failure never leaves a half-written file behind.

#include <filesystem>
#include <string_view>

namespace dlvins {

/// Writes `content` to a temporary file beside `path` and renames it over `path`. Creates parent
/// directories. Throws InputError naming the path when it cannot be written.
void writeFileAtomically(const std::filesystem::path& path, std::string_view content);

}  // namespace dlvins
