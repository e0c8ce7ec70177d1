#pragma once
/// \file
/// A PNG decoder for the images VIO data sets hold (8-bit grey, not interlaced: EuRoC, TUM-VI,
/// `dlvins simulate`), written from the PNG specification (ISO/IEC 15948) on libdeflate: about
/// twice as fast as OpenCV's libpng path here, and the pixels are written once, straight into
/// the image. Other PNGs (colour, 16-bit, palettes, interlaced) are left to OpenCV.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "dlvins/core/image.h"

namespace dlvins::io {

/// The image, or nullopt when `data` is not a PNG or is one of a kind this decoder leaves to
/// others. InputError "<what>: <why>" when it is a PNG of its kind that is damaged (bad CRC,
/// truncated, a zlib stream that does not inflate to the image's size, an unknown filter).
std::optional<Image8U> decodeGray8Png(const std::uint8_t* data, std::size_t size, const std::string& what);

}  // namespace dlvins::io
