#pragma once
/// \file
/// SplitMix64 (Steele, Lea, Flood 2014): a tiny generator whose output is fixed by its definition,
/// unlike the distributions of <random>, whose algorithms the standard leaves to each library.
/// For results that must be the same on every machine (the BRIEF pattern, vocabulary training).

#include <cstddef>
#include <cstdint>

namespace dlvins {

struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [0, n).
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(uniform() * static_cast<double>(n)) % n; }
  /// Uniform in (0, 1) (never 0: safe under a logarithm).
  double uniformOpen() { return (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53; }
};

}  // namespace dlvins
