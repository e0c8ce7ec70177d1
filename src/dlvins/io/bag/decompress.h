#pragma once
/// \file
/// Chunk decompression shared by the bag containers (ROS 1 chunks: lz4, bz2; MCAP chunks: lz4,
/// zstd). Internal to io/bag/.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace dlvins::io::bag {

/// Decompresses `in` ("lz4" = LZ4 frames, "bz2", "zstd") into exactly `size` bytes in `out`,
/// growing the output as it is produced (a corrupt size allocates nothing it does not fill)
/// and reusing `out`'s capacity (chunk after chunk neither zero-fills nor page-faults fresh
/// memory). InputError without a location (the caller names file and offset) on corrupt data, a
/// size other than `size`, or a compression other than these three.
void decompress(const std::string& compression, std::span<const std::uint8_t> in, std::uint64_t size,
                std::vector<std::uint8_t>& out);

}  // namespace dlvins::io::bag
