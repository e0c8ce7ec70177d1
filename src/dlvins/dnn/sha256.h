#pragma once
/// \file
/// SHA-256 (FIPS 180-4) of a byte buffer or a file, as 64 lower-case hex digits. Torch-free.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace dlvins::dnn {

std::string sha256Hex(std::string_view bytes);
/// InputError naming `file` when it cannot be read.
std::string sha256File(const std::filesystem::path& file);

}  // namespace dlvins::dnn
