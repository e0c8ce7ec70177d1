#pragma once
/// \file
/// The one exception type dlvins throws for bad input: it names the file, line and field.

#include <stdexcept>
#include <string>

namespace dlvins {

/// Where a piece of bad input was found. Empty file / line 0 / empty field mean "not applicable".
struct InputLocation {
  std::string file;   ///< path as given by the user
  int line = 0;       ///< 1-based line number in `file`, 0 when the error is not tied to a line
  std::string field;  ///< column or key name, e.g. "qw" or "T_BS.data"
};

/// Error in user input (files, options). `what()` reads "FILE:LINE: field 'F': message".
class InputError : public std::runtime_error {
 public:
  InputError(std::string message, InputLocation where = {});

  const InputLocation& where() const noexcept { return where_; }
  /// The message without the location prefix.
  const std::string& detail() const noexcept { return detail_; }

 private:
  InputLocation where_;
  std::string detail_;
};

/// Formats "FILE:LINE: field 'F': message" (parts that are empty are left out).
std::string formatInputError(const InputLocation& where, const std::string& message);

}  // namespace dlvins
