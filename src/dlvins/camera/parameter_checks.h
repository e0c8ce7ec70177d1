#pragma once
/// \file
/// Parameter validation shared by the camera models (internal to the camera module).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::camera::detail {

/// Throws InputError (field "parameters") unless `parameters` has `min_count`..`max_count` values,
/// all finite, and the ones at `focal_indices` are > 0. Also checks the image size.
inline void checkParameters(std::string_view model, int width, int height, const std::vector<double>& parameters,
                            std::size_t min_count, std::size_t max_count,
                            std::initializer_list<std::size_t> focal_indices, std::string_view order) {
  if (width <= 0) throw InputError(fmt::format("{}: image width must be > 0, got {}", model, width), {"", 0, "width"});
  if (height <= 0)
    throw InputError(fmt::format("{}: image height must be > 0, got {}", model, height), {"", 0, "height"});
  if (parameters.size() < min_count || parameters.size() > max_count) {
    const std::string expected =
        min_count == max_count ? fmt::format("{}", min_count) : fmt::format("{} or {}", min_count, max_count);
    throw InputError(fmt::format("{}: expected {} parameters ({}), got {}", model, expected, order, parameters.size()),
                     {"", 0, "parameters"});
  }
  for (std::size_t i = 0; i < parameters.size(); ++i)
    if (!std::isfinite(parameters[i]))
      throw InputError(fmt::format("{}: parameter {} ({}) is not finite", model, i, order), {"", 0, "parameters"});
  for (const std::size_t i : focal_indices)
    if (!(parameters[i] > 0.0))
      throw InputError(
          fmt::format("{}: focal length (parameter {} of {}) must be > 0, got {}", model, i, order, parameters[i]),
          {"", 0, "parameters"});
}

/// Smallest s in (0, s_limit] where the polynomial c[0] + c[1] s + c[2] s^2 + ... stops being
/// positive; `s_limit` when it stays positive there. c[0] must be > 0. Used to find where a
/// distortion polynomial stops being monotonic (its derivative, written in s = r^2 or theta^2,
/// reaches 0). A geometric grid (0.1% steps from 1e-8) brackets the root, bisection refines it.
inline double firstNonPositive(const std::vector<double>& c, double s_limit) {
  const auto eval = [&c](double s) {
    double v = 0.0;
    for (auto it = c.rbegin(); it != c.rend(); ++it) v = v * s + *it;
    return v;
  };
  double lo = 0.0;
  for (double s = std::min(1e-8, s_limit);; s = std::min(s * 1.001, s_limit)) {
    if (eval(s) <= 0.0) {
      double hi = s;
      for (int k = 0; k < 200 && hi - lo > 1e-15 * hi; ++k) {
        const double mid = 0.5 * (lo + hi);
        (eval(mid) > 0.0 ? lo : hi) = mid;
      }
      return lo;
    }
    if (s >= s_limit) return s_limit;
    lo = s;
  }
}

/// Cauchy's bound: every real root of c[0] + c[1] s + ... + c[n] s^n lies in |s| <= the result.
/// Returns +inf when all coefficients above c[0] are zero (no root).
inline double cauchyRootBound(const std::vector<double>& c) {
  std::size_t n = c.size();
  while (n > 1 && c[n - 1] == 0.0) --n;
  if (n <= 1) return std::numeric_limits<double>::infinity();
  double m = 0.0;
  for (std::size_t i = 0; i + 1 < n; ++i) m = std::max(m, std::abs(c[i] / c[n - 1]));
  return 1.0 + m;
}

}  // namespace dlvins::camera::detail
