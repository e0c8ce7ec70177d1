#include "dlvins/core/error.h"

#include <fmt/format.h>

namespace dlvins {

std::string formatInputError(const InputLocation& where, const std::string& message) {
  std::string out;
  if (!where.file.empty()) {
    out += where.file;
    if (where.line > 0) out += fmt::format(":{}", where.line);
    out += ": ";
  }
  if (!where.field.empty()) out += fmt::format("field '{}': ", where.field);
  out += message;
  return out;
}

InputError::InputError(std::string message, InputLocation where)
    : std::runtime_error(formatInputError(where, message)), where_(std::move(where)), detail_(std::move(message)) {}

}  // namespace dlvins
