#include "dlvins/io/bag/rosbag2/metadata.h"

#include <limits>

#include <fmt/format.h>

#include "dlvins/config/yaml_file.h"
#include "dlvins/core/error.h"

namespace dlvins::io::bag::rosbag2 {
namespace {

std::uint64_t unsignedAt(const config::YamlFile& y, const YAML::Node& parent, const std::string& key,
                         const std::string& field) {
  if (!y.has(parent, key)) throw InputError("missing key", y.at(parent, field));
  const YAML::Node n = parent[key];
  std::uint64_t v = 0;
  if (!n.IsScalar() || !YAML::convert<std::uint64_t>::decode(n, v) || n.Scalar().starts_with("-"))
    throw InputError(fmt::format("expected a non-negative integer, got '{}'", n.IsScalar() ? n.Scalar() : "?"),
                     y.at(n, field));
  return v;
}

/// `{nanoseconds: N}` / `{nanoseconds_since_epoch: N}`.
Timestamp nanosAt(const config::YamlFile& y, const YAML::Node& parent, const std::string& key, const std::string& inner,
                  const std::string& field) {
  const YAML::Node n = y.require(parent, key);
  if (!n.IsMap()) throw InputError(fmt::format("expected a mapping with '{}'", inner), y.at(n, field));
  const std::uint64_t v = unsignedAt(y, n, inner, field + "." + inner);
  // rosbag2 writes INT64_MAX as the start of an empty bag; larger is not a time.
  if (v > static_cast<std::uint64_t>(std::numeric_limits<Timestamp>::max()))
    throw InputError(fmt::format("{} is out of range", v), y.at(n[inner], field + "." + inner));
  return static_cast<Timestamp>(v);
}

std::string textAt(const config::YamlFile& y, const YAML::Node& parent, const std::string& key, const std::string& field) {
  if (!y.has(parent, key)) throw InputError("missing key", y.at(parent, field));
  const YAML::Node n = parent[key];
  if (!n.IsScalar()) throw InputError("expected a string", y.at(n, field));
  return n.Scalar();
}

std::string optionalText(const config::YamlFile& y, const YAML::Node& parent, const std::string& key,
                         const std::string& field) {
  return y.has(parent, key) ? textAt(y, parent, key, field) : std::string();
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

/// Plain when YAML reads it back as the same string, else double-quoted (as yaml-cpp does).
std::string scalar(const std::string& s) {
  if (s.empty()) return "\"\"";
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '/' || c == '_' || c == '.' || c == '-')) return quoted(s);
  if (s[0] == '-' || s == "null" || s == "true" || s == "false" || s == "~" || std::isdigit(static_cast<unsigned char>(s[0])))
    return quoted(s);
  return s;
}

}  // namespace

Metadata readMetadata(const std::filesystem::path& yaml_file) {
  const config::YamlFile y(yaml_file);
  const std::string root_key = "rosbag2_bagfile_information";
  const YAML::Node info = y.require(y.root(), root_key);
  if (!info.IsMap()) throw InputError("expected a mapping", y.at(info, root_key));
  Metadata m;
  const YAML::Node version = y.require(info, "version");
  if (!version.IsScalar() || !YAML::convert<int>::decode(version, m.version) || m.version < 1)
    throw InputError(fmt::format("expected a positive integer, got '{}'", version.IsScalar() ? version.Scalar() : "?"),
                     y.at(version, "version"));
  if (m.version > 9)
    throw InputError(fmt::format("metadata version {} is newer than this reader knows (1 to 9)", m.version),
                     y.at(version, "version"));
  m.storage_identifier = textAt(y, info, "storage_identifier", "storage_identifier");
  if (m.storage_identifier != "sqlite3" && m.storage_identifier != "mcap")
    throw InputError(fmt::format("unknown storage '{}' (sqlite3, mcap)", m.storage_identifier),
                     y.at(info["storage_identifier"], "storage_identifier"));
  m.duration_ns = nanosAt(y, info, "duration", "nanoseconds", "duration");
  m.starting_ns = nanosAt(y, info, "starting_time", "nanoseconds_since_epoch", "starting_time");
  m.message_count = unsignedAt(y, info, "message_count", "message_count");

  const YAML::Node topics = y.require(info, "topics_with_message_count");
  if (!topics.IsSequence()) throw InputError("expected a list", y.at(topics, "topics_with_message_count"));
  for (std::size_t i = 0; i < topics.size(); ++i) {
    const YAML::Node t = topics[i];
    const std::string field = fmt::format("topics_with_message_count[{}]", i);
    if (!t.IsMap()) throw InputError("expected a mapping", y.at(t, field));
    const YAML::Node tm = t["topic_metadata"];
    if (!tm.IsDefined() || !tm.IsMap()) throw InputError("missing or not a mapping", y.at(t, field + ".topic_metadata"));
    MetadataTopic topic;
    topic.name = textAt(y, tm, "name", field + ".topic_metadata.name");
    topic.type = textAt(y, tm, "type", field + ".topic_metadata.type");
    if (m.version >= 2) topic.serialization_format = textAt(y, tm, "serialization_format", field + ".topic_metadata.serialization_format");
    topic.message_count = unsignedAt(y, t, "message_count", field + ".message_count");
    m.topics.push_back(std::move(topic));
  }
  if (m.version >= 3) {
    m.compression_format = optionalText(y, info, "compression_format", "compression_format");
    m.compression_mode = optionalText(y, info, "compression_mode", "compression_mode");
  }
  const YAML::Node paths = y.require(info, "relative_file_paths");
  if (!paths.IsSequence() || paths.size() == 0)
    throw InputError("expected a non-empty list of file names", y.at(paths, "relative_file_paths"));
  for (std::size_t i = 0; i < paths.size(); ++i) {
    if (!paths[i].IsScalar() || paths[i].Scalar().empty())
      throw InputError(fmt::format("entry {} is not a file name", i), y.at(paths[i], "relative_file_paths"));
    m.relative_file_paths.push_back(paths[i].Scalar());
    m.file_lines.push_back(y.at(paths[i], "").line);
  }
  if (y.has(info, "files")) {
    const YAML::Node files = info["files"];
    if (!files.IsSequence()) throw InputError("expected a list", y.at(files, "files"));
    for (std::size_t i = 0; i < files.size(); ++i) {
      const std::string field = fmt::format("files[{}]", i);
      if (!files[i].IsMap()) throw InputError("expected a mapping", y.at(files[i], field));
      MetadataFile f;
      f.path = textAt(y, files[i], "path", field + ".path");
      f.starting_ns = nanosAt(y, files[i], "starting_time", "nanoseconds_since_epoch", field + ".starting_time");
      f.duration_ns = nanosAt(y, files[i], "duration", "nanoseconds", field + ".duration");
      f.message_count = unsignedAt(y, files[i], "message_count", field + ".message_count");
      m.files.push_back(std::move(f));
    }
  }
  return m;
}

std::string formatMetadata(const Metadata& m) {
  std::string s = "rosbag2_bagfile_information:\n";
  s += fmt::format("  version: {}\n", m.version);
  s += fmt::format("  storage_identifier: {}\n", m.storage_identifier);
  s += fmt::format("  duration:\n    nanoseconds: {}\n", m.duration_ns);
  s += fmt::format("  starting_time:\n    nanoseconds_since_epoch: {}\n", m.starting_ns);
  s += fmt::format("  message_count: {}\n", m.message_count);
  s += "  topics_with_message_count:\n";
  if (m.topics.empty()) s += "    []\n";
  for (const auto& t : m.topics) {
    s += "    - topic_metadata:\n";
    s += fmt::format("        name: {}\n", scalar(t.name));
    s += fmt::format("        type: {}\n", scalar(t.type));
    s += fmt::format("        serialization_format: {}\n", scalar(t.serialization_format));
    s += "        offered_qos_profiles: \"\"\n";
    s += "        type_description_hash: \"\"\n";
    s += fmt::format("      message_count: {}\n", t.message_count);
  }
  s += fmt::format("  compression_format: {}\n", quoted(m.compression_format));
  s += fmt::format("  compression_mode: {}\n", quoted(m.compression_mode));
  s += "  relative_file_paths:\n";
  for (const auto& p : m.relative_file_paths) s += fmt::format("    - {}\n", scalar(p));
  s += "  files:\n";
  if (m.files.empty()) s += "    []\n";
  for (const auto& f : m.files) {
    s += fmt::format("    - path: {}\n", scalar(f.path));
    s += fmt::format("      starting_time:\n        nanoseconds_since_epoch: {}\n", f.starting_ns);
    s += fmt::format("      duration:\n        nanoseconds: {}\n", f.duration_ns);
    s += fmt::format("      message_count: {}\n", f.message_count);
  }
  s += "  custom_data: ~\n";
  s += "  ros_distro: \"\"\n";
  return s;
}

}  // namespace dlvins::io::bag::rosbag2
