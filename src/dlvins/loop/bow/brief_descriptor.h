#pragma once
/// \file
/// A 256-bit binary descriptor (BRIEF) and its Hamming distance.

#include <array>
#include <bit>
#include <cstdint>

namespace dlvins::loop {

/// 256 bits; bit j of the descriptor is bit (j % 64) of word j / 64.
using BriefDescriptor = std::array<std::uint64_t, 4>;

/// Number of differing bits, in [0, 256].
inline int hammingDistance(const BriefDescriptor& a, const BriefDescriptor& b) {
  return std::popcount(a[0] ^ b[0]) + std::popcount(a[1] ^ b[1]) + std::popcount(a[2] ^ b[2]) +
         std::popcount(a[3] ^ b[3]);
}

}  // namespace dlvins::loop
