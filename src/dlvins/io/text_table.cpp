#include "dlvins/io/text_table.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>

#include <fmt/format.h>

namespace dlvins::io {
namespace {

std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

bool isComment(std::string_view line) {
  const auto t = trim(line);
  return t.empty() || t.front() == '#' || t.front() == '%';
}

std::ifstream openOrThrow(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError("file not found", {path.string(), 0, ""});
  if (std::filesystem::is_directory(path, ec))
    throw InputError("is a directory, expected a file", {path.string(), 0, ""});
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open file for reading", {path.string(), 0, ""});
  return in;
}

}  // namespace

std::vector<std::string> splitLine(std::string_view line, Delimiter delimiter) {
  std::vector<std::string> out;
  if (delimiter == Delimiter::Comma) {
    std::size_t start = 0;
    while (true) {
      const auto comma = line.find(',', start);
      out.emplace_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (!out.empty() && out.back().empty()) out.pop_back();  // tolerate a trailing comma
  } else {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      std::size_t j = i;
      while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
      if (j > i) out.emplace_back(line.substr(i, j - i));
      i = j;
    }
  }
  return out;
}

TextTable readTextTable(const std::filesystem::path& path, Delimiter delimiter) {
  std::ifstream in = openOrThrow(path);
  TextTable table;
  table.file = path.string();
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (isComment(line)) continue;
    table.rows.push_back({number, splitLine(line, delimiter)});
  }
  if (in.bad()) throw InputError("read error", {table.file, number, ""});
  return table;
}

TextRow firstDataRow(const std::filesystem::path& path, Delimiter delimiter) {
  std::ifstream in = openOrThrow(path);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!isComment(line)) return {number, splitLine(line, delimiter)};
  }
  return {};
}

void TextTable::requireColumns(const TextRow& row, std::size_t n, std::string_view what) const {
  if (row.fields.size() < n)
    throw InputError(fmt::format("expected {} columns ({}), found {}", n, what, row.fields.size()),
                     {file, row.line, ""});
}

double TextTable::number(const TextRow& row, std::size_t col, std::string_view field) const {
  if (col >= row.fields.size()) throw InputError("missing value", at(row, field));
  const std::string& s = row.fields[col];
  double value = 0.0;
  const char* end = s.data() + s.size();
  const char* begin = s.data();
  if (begin < end && *begin == '+') ++begin;
  auto [ptr, ec] = std::from_chars(begin, end, value);
  // from_chars does not parse "nan"/"inf" spelled by some writers identically on all libcs; treat
  // both as what they are: not finite.
  if (ec != std::errc() || ptr != end) {
    if (s.find("nan") != std::string::npos || s.find("NaN") != std::string::npos ||
        s.find("inf") != std::string::npos)
      throw InputError(fmt::format("value '{}' is not finite", s), at(row, field));
    throw InputError(fmt::format("'{}' is not a number", s), at(row, field));
  }
  if (!std::isfinite(value)) throw InputError(fmt::format("value '{}' is not finite", s), at(row, field));
  return value;
}

Timestamp TextTable::nanoseconds(const TextRow& row, std::size_t col, std::string_view field) const {
  if (col >= row.fields.size()) throw InputError("missing value", at(row, field));
  const auto t = parseNanoseconds(row.fields[col]);
  if (!t) throw InputError(fmt::format("'{}' is not an integer timestamp in nanoseconds", row.fields[col]), at(row, field));
  return *t;
}

Timestamp TextTable::seconds(const TextRow& row, std::size_t col, std::string_view field) const {
  if (col >= row.fields.size()) throw InputError("missing value", at(row, field));
  const auto t = parseSeconds(row.fields[col]);
  if (!t) throw InputError(fmt::format("'{}' is not a timestamp in seconds", row.fields[col]), at(row, field));
  return *t;
}

void requireIncreasing(const TextTable& table, const std::vector<Timestamp>& stamps, std::string_view field,
                       bool allow_duplicates, std::string_view duplicate_hint) {
  for (std::size_t i = 1; i < stamps.size(); ++i) {
    if (stamps[i] > stamps[i - 1] || (allow_duplicates && stamps[i] == stamps[i - 1])) continue;
    const auto& row = table.rows[i];
    const int previous = table.rows[i - 1].line;
    if (stamps[i] == stamps[i - 1])
      throw InputError(fmt::format("duplicate timestamp {} (same as line {}){}", formatSeconds(stamps[i]), previous,
                                   duplicate_hint),
                       table.at(row, field));
    throw InputError(fmt::format("non-monotonic timestamp {} is earlier than line {} ({})", formatSeconds(stamps[i]),
                                 previous, formatSeconds(stamps[i - 1])),
                     table.at(row, field));
  }
}

}  // namespace dlvins::io
