#include "dlvins/config/option_registry.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include "dlvins/config/yaml_file.h"

namespace dlvins::config {
namespace {

bool parseDouble(const std::string& s, double& out) {
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end && std::isfinite(out);
}

bool parseInt(const std::string& s, int& out) {
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end;
}

// Every scalar of `node` as a dotted key; `skip_include` leaves out the top level's `include`.
void flatten(const YamlFile& file, const YAML::Node& node, const std::string& prefix, OptionRegistry& registry,
             bool skip_include = false) {
  for (const auto& kv : node) {
    if (skip_include && kv.first.Scalar() == "include") continue;
    const std::string key = prefix.empty() ? kv.first.Scalar() : prefix + "." + kv.first.Scalar();
    if (kv.second.IsMap()) {
      flatten(file, kv.second, key, registry);
    } else if (kv.second.IsScalar()) {
      registry.set(key, kv.second.Scalar(), file.at(kv.second, key));
    } else {
      throw InputError("expected a value or a map", file.at(kv.second, key));
    }
  }
}

}  // namespace

void OptionRegistry::add(const std::string& key, double* v, const std::string& doc) {
  entries_[key] = {[v](const std::string& s) { return parseDouble(s, *v); }, [v] { return fmt::format("{}", *v); },
                   doc};
}

void OptionRegistry::add(const std::string& key, int* v, const std::string& doc) {
  entries_[key] = {[v](const std::string& s) { return parseInt(s, *v); }, [v] { return fmt::format("{}", *v); }, doc};
}

void OptionRegistry::add(const std::string& key, bool* v, const std::string& doc) {
  entries_[key] = {[v](const std::string& s) {
                     if (s == "true" || s == "1")
                       *v = true;
                     else if (s == "false" || s == "0")
                       *v = false;
                     else
                       return false;
                     return true;
                   },
                   [v] { return std::string(*v ? "true" : "false"); }, doc};
}

void OptionRegistry::add(const std::string& key, std::string* v, const std::string& doc) {
  entries_[key] = {[v](const std::string& s) {
                     *v = s;
                     return true;
                   },
                   [v] { return *v; }, doc};
}

void OptionRegistry::set(const std::string& key, const std::string& value, const InputLocation& where) {
  const auto it = entries_.find(key);
  InputLocation at = where;
  at.field = key;
  if (it == entries_.end()) {
    // Suggest keys sharing the last component, the usual typo.
    const std::string last = key.substr(key.rfind('.') == std::string::npos ? 0 : key.rfind('.') + 1);
    std::vector<std::string> near;
    for (const auto& [k, e] : entries_)
      if (k.find(last) != std::string::npos) near.push_back(k);
    throw InputError(
        fmt::format("unknown option{}", near.empty() ? std::string(" (see dlvins run --list-options)")
                                                     : fmt::format(" (did you mean {}?)", fmt::join(near, ", "))),
        at);
  }
  if (!it->second.parse(value)) throw InputError(fmt::format("cannot use value '{}'", value), at);
}

void OptionRegistry::setAssignment(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(fmt::format("expected key=value, got '{}'", assignment), {"", 0, "--set"});
  set(assignment.substr(0, eq), assignment.substr(eq + 1), {"--set", 0, ""});
}

void OptionRegistry::loadYaml(const std::filesystem::path& path) {
  std::vector<std::filesystem::path> chain;
  loadYaml(path, chain);
}

void OptionRegistry::loadYaml(const std::filesystem::path& path, std::vector<std::filesystem::path>& chain) {
  const YamlFile file(path);
  const YAML::Node& root = file.root();
  chain.push_back(std::filesystem::weakly_canonical(path));
  if (root.IsMap() && root["include"]) {
    const YAML::Node inc = root["include"];
    std::vector<YAML::Node> items;
    if (inc.IsScalar()) {
      items.push_back(inc);
    } else if (inc.IsSequence()) {
      for (const auto& i : inc) items.push_back(i);
    }
    if (items.empty())
      throw InputError("include: expected a file name or a list of file names", file.at(inc, "include"));
    for (const auto& item : items) {
      if (!item.IsScalar()) throw InputError("include: expected a file name", file.at(item, "include"));
      const auto target = path.parent_path() / item.Scalar();
      if (!std::filesystem::is_regular_file(target))
        throw InputError(fmt::format("included file {} not found", target.string()), file.at(item, "include"));
      const auto canonical = std::filesystem::weakly_canonical(target);
      if (std::find(chain.begin(), chain.end(), canonical) != chain.end()) {
        std::vector<std::string> names;
        for (const auto& c : chain) names.push_back(c.filename().string());
        throw InputError(
            fmt::format("include cycle: {} -> {}", fmt::join(names, " -> "), canonical.filename().string()),
            file.at(item, "include"));
      }
      loadYaml(target, chain);
    }
  }
  flatten(file, root, "", *this, /*skip_include=*/true);
  chain.pop_back();
}

std::vector<std::string> OptionRegistry::keys() const {
  std::vector<std::string> out;
  for (const auto& [k, e] : entries_) out.push_back(k);
  return out;
}

std::string OptionRegistry::describe() const {
  std::string out;
  for (const auto& [k, e] : entries_) out += fmt::format("  {:<36} {:<10} {}\n", k, e.show(), e.doc);
  return out;
}

}  // namespace dlvins::config
