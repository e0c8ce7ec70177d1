#pragma once
/// \file
/// Image decoding/encoding at the io boundary (OpenCV stays inside io/).

#include <filesystem>

#include "dlvins/core/image.h"

namespace dlvins::io {

/// Decodes an image file to 8-bit grey (colour is converted to luminance, 16-bit scaled to 8).
/// InputError naming the file when it is missing or not a decodable image.
Image8U readGrayImage(const std::filesystem::path& path);

/// Writes a PNG (1 or 3 channels); InputError naming the file when it cannot be written.
void writePng(const Image8U& image, const std::filesystem::path& path);

}  // namespace dlvins::io
