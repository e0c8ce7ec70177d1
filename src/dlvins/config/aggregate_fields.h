#pragma once
/// \file
/// The number of fields of an aggregate (a plain Options struct), counted at compile time by
/// finding the largest brace initializer it accepts. Tests compare it with the fields an
/// Options struct's describeOptions names, so a field added without a description fails a test.

#include <cstddef>
#include <utility>

#include "dlvins/config/option_registry.h"

namespace dlvins::config {
namespace detail {

/// Converts to any field type (never evaluated).
struct AnyField {
  template <class T>
  operator T() const;  // NOLINT(google-explicit-constructor)
};

template <class T, std::size_t... I>
constexpr bool bracesFit(std::index_sequence<I...>) {
  return requires { T{(static_cast<void>(I), AnyField{})...}; };
}

template <class T, std::size_t N = 0>
constexpr std::size_t countFields() {
  if constexpr (N > 64) {
    return N;
  } else if constexpr (bracesFit<T>(std::make_index_sequence<N + 1>{})) {
    return countFields<T, N + 1>();
  } else {
    return N;
  }
}

}  // namespace detail

/// Fields of the aggregate T.
template <class T>
constexpr std::size_t aggregateFieldCount() {
  return detail::countFields<T>();
}

/// Fields that T's describeOptions names directly (options, nested structs, internal fields).
template <class T>
int describedFieldCount() {
  T options{};
  OptionRegistry registry;
  OptionScope scope(registry, "x");
  describeOptions(scope, options);
  return scope.fields();
}

}  // namespace dlvins::config
