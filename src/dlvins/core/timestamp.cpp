#include "dlvins/core/timestamp.h"

#include <array>
#include <charconv>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace dlvins {

Timestamp fromSeconds(double seconds) { return static_cast<Timestamp>(std::llround(seconds * 1e9)); }

std::optional<Timestamp> parseNanoseconds(std::string_view text) {
  Timestamp value = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (ec != std::errc() || ptr != end || text.empty()) return std::nullopt;
  return value;
}

std::optional<Timestamp> parseSeconds(std::string_view text) {
  // Decimal digits are collected as an exact integer mantissa with a power-of-ten exponent, then
  // shifted to nanoseconds (exponent + 9) with integer arithmetic only.
  std::size_t i = 0;
  bool negative = false;
  if (i < text.size() && (text[i] == '+' || text[i] == '-')) negative = text[i++] == '-';
  // Significant digits (no leading zeros); 40 is far beyond any int64-nanosecond value.
  std::array<char, 40> digits{};
  std::size_t count = 0;
  int exponent = 0;
  bool seen_digit = false;
  bool seen_point = false;
  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (c >= '0' && c <= '9') {
      seen_digit = true;
      if (!(count == 0 && c == '0')) {
        if (count == digits.size()) return std::nullopt;
        digits[count++] = c;
      }
      if (seen_point) --exponent;
    } else if (c == '.' && !seen_point) {
      seen_point = true;
    } else {
      break;
    }
  }
  if (!seen_digit) return std::nullopt;
  if (i < text.size()) {
    if (text[i] != 'e' && text[i] != 'E') return std::nullopt;
    ++i;
    int e = 0;
    const char* begin = text.data() + i;
    const char* end = text.data() + text.size();
    if (begin < end && *begin == '+') ++begin;
    auto [ptr, ec] = std::from_chars(begin, end, e);
    if (ec != std::errc() || ptr != end || begin == end) return std::nullopt;
    exponent += e;
  }
  int shift = exponent + 9;  // digits * 10^shift = nanoseconds
  if (count == 0) return Timestamp{0};
  bool round_up = false;
  if (shift < 0) {
    const int drop = -shift;
    if (drop > static_cast<int>(count)) {
      count = 0;
    } else {
      round_up = digits[count - static_cast<std::size_t>(drop)] >= '5';
      count -= static_cast<std::size_t>(drop);
    }
    shift = 0;
  }
  unsigned long long magnitude = 0;
  constexpr unsigned long long kMax = static_cast<unsigned long long>(std::numeric_limits<Timestamp>::max());
  for (std::size_t k = 0; k < count; ++k) {
    const char c = digits[k];
    if (magnitude > (kMax - static_cast<unsigned>(c - '0')) / 10ULL) return std::nullopt;
    magnitude = magnitude * 10ULL + static_cast<unsigned>(c - '0');
  }
  for (int k = 0; k < shift && magnitude != 0; ++k) {
    if (magnitude > kMax / 10ULL) return std::nullopt;
    magnitude *= 10ULL;
  }
  if (round_up) ++magnitude;
  if (magnitude > static_cast<unsigned long long>(std::numeric_limits<Timestamp>::max())) return std::nullopt;
  const auto value = static_cast<Timestamp>(magnitude);
  return negative ? -value : value;
}

std::string formatSeconds(Timestamp t_ns) {
  const bool negative = t_ns < 0;
  const unsigned long long magnitude =
      negative ? static_cast<unsigned long long>(-(t_ns + 1)) + 1ULL : static_cast<unsigned long long>(t_ns);
  return fmt::format("{}{}.{:09d}", negative ? "-" : "", magnitude / 1'000'000'000ULL,
                     magnitude % 1'000'000'000ULL);
}

}  // namespace dlvins
