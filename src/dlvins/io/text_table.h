#pragma once
/// \file
/// Line-oriented numeric text files (CSV / whitespace tables) with errors that name the file,
/// the line and the field.

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "dlvins/core/error.h"
#include "dlvins/core/timestamp.h"

namespace dlvins::io {

enum class Delimiter { Comma, Whitespace };

/// One data line: its 1-based line number and its fields (trimmed).
struct TextRow {
  int line = 0;
  std::vector<std::string> fields;
};

/// A whole table; comment lines (first non-blank char '#' or '%') and blank lines are skipped.
struct TextTable {
  std::string file;
  std::vector<TextRow> rows;

  /// Location of a field, for InputError.
  InputLocation at(const TextRow& row, std::string_view field) const { return {file, row.line, std::string(field)}; }
  /// Parses fields[col] as a finite double; InputError naming `field` otherwise.
  double number(const TextRow& row, std::size_t col, std::string_view field) const;
  /// Parses fields[col] as integer nanoseconds.
  Timestamp nanoseconds(const TextRow& row, std::size_t col, std::string_view field) const;
  /// Parses fields[col] as decimal seconds, exactly to nanoseconds.
  Timestamp seconds(const TextRow& row, std::size_t col, std::string_view field) const;
  /// Throws unless the row has at least `n` fields (`what` names the expected layout).
  void requireColumns(const TextRow& row, std::size_t n, std::string_view what) const;
};

/// Reads and splits a file. Throws InputError naming the file when it is missing or unreadable.
TextTable readTextTable(const std::filesystem::path& path, Delimiter delimiter);

/// Splits one line (exposed for format detection).
std::vector<std::string> splitLine(std::string_view line, Delimiter delimiter);

/// First data line of a file (comments and blanks skipped), with its line number; empty if none.
TextRow firstDataRow(const std::filesystem::path& path, Delimiter delimiter);

/// Checks that stamps are strictly increasing (non-decreasing with `allow_duplicates`); names the
/// offending line and the earlier one. `duplicate_hint` is appended to a duplicate's message (how
/// the caller's command accepts them, e.g. "; pass --allow-duplicate-stamps ..."; "" = nothing).
void requireIncreasing(const TextTable& table, const std::vector<Timestamp>& stamps, std::string_view field,
                       bool allow_duplicates = false, std::string_view duplicate_hint = "");

}  // namespace dlvins::io
