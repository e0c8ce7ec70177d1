#pragma once
/// \file
/// Image decoding/encoding at the io boundary (OpenCV stays inside io/).

#include <cstdint>
#include <filesystem>
#include <string>

#include "dlvins/core/image.h"

namespace dlvins::io {

/// Decodes an image file to 8-bit grey (colour is converted to luminance, 16-bit scaled to 8).
/// InputError naming the file when it is missing or not a decodable image.
Image8U readGrayImage(const std::filesystem::path& path);

/// Decodes an image held in memory (png, jpeg, anything OpenCV reads) to 8-bit grey as
/// readGrayImage does; InputError "<what> does not decode" (no location: the caller adds it).
Image8U decodeGrayImage(const std::uint8_t* data, std::size_t size, const std::string& what);

/// Writes a PNG (1 or 3 channels); InputError naming the file when it cannot be written.
void writePng(const Image8U& image, const std::filesystem::path& path);

}  // namespace dlvins::io
