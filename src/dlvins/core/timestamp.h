#pragma once
/// \file
/// Timestamps are int64 nanoseconds everywhere in dlvins; these helpers convert at the edges.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace dlvins {

/// Nanoseconds since an arbitrary epoch (dataset clock).
using Timestamp = std::int64_t;

inline constexpr Timestamp kNsPerSecond = 1'000'000'000;

/// Seconds as double (loses precision below ~0.1 us for epoch-sized stamps; use only for output/maths on deltas).
constexpr double toSeconds(Timestamp t_ns) { return static_cast<double>(t_ns) * 1e-9; }

/// Rounds seconds to the nearest nanosecond.
Timestamp fromSeconds(double seconds);

/// Parses a decimal number of seconds ("1403636584.763555584", "1.4037e+09", "-0.5") exactly to
/// nanoseconds, rounding half away from zero below 1 ns. Returns nullopt for anything that is not a
/// finite decimal number or overflows int64 nanoseconds.
std::optional<Timestamp> parseSeconds(std::string_view text);

/// Parses an integer number of nanoseconds ("1403636584763555584"); nullopt if not an integer.
std::optional<Timestamp> parseNanoseconds(std::string_view text);

/// Formats as seconds with all nine decimals, e.g. "1403636584.763555584" (exact round trip).
std::string formatSeconds(Timestamp t_ns);

}  // namespace dlvins
