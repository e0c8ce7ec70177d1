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

// The whole text as one number; `out` is left alone unless it is.
template <class T>
bool parseNumber(const std::string& s, T& out) {
  T value{};
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, value);
  if (ec != std::errc() || ptr != end) return false;
  if constexpr (std::is_floating_point_v<T>)
    if (!std::isfinite(value)) return false;
  out = value;
  return true;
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
    } else if (kv.second.IsSequence()) {
      // A list of scalars (a vector option, e.g. estimator.gravity: [0, 0, -9.81]) as "a,b,c".
      std::string joined;
      for (const auto& item : kv.second) {
        if (!item.IsScalar()) throw InputError("expected a list of values", file.at(item, key));
        joined += (joined.empty() ? "" : ",") + item.Scalar();
      }
      registry.set(key, joined, file.at(kv.second, key));
    } else {
      throw InputError("expected a value or a map", file.at(kv.second, key));
    }
  }
}

bool parseBool(const std::string& s, bool& out) {
  if (s == "true" || s == "1") {
    out = true;
  } else if (s == "false" || s == "0") {
    out = false;
  } else {
    return false;
  }
  return true;
}

bool parseVector3(const std::string& s, Eigen::Vector3d& out) {
  Eigen::Vector3d v;
  std::size_t begin = 0;
  for (int i = 0; i < 3; ++i) {
    const std::size_t comma = s.find(',', begin);
    if ((i < 2) != (comma != std::string::npos)) return false;
    std::string part = s.substr(begin, i < 2 ? comma - begin : std::string::npos);
    part.erase(0, part.find_first_not_of(' '));
    part.erase(part.find_last_not_of(' ') + 1);
    if (!parseNumber(part, v[i])) return false;
    begin = comma + 1;
  }
  out = v;
  return true;
}

template <class T>
std::string showNumber(T v) {
  return fmt::format("{}", v);
}

}  // namespace

std::string OptionLimits::violation(double v) const {
  if (min_ && !(v >= *min_)) return fmt::format("must be >= {}", *min_);
  if (gt_ && !(v > *gt_)) return fmt::format("must be > {}", *gt_);
  if (max_ && !(v <= *max_)) return fmt::format("must be <= {}", *max_);
  if (odd_ && std::fmod(v, 2.0) == 0.0) return "must be odd";
  return "";
}

std::string OptionLimits::violation(const std::string& v) const {
  if (!choices_.empty() && std::find(choices_.begin(), choices_.end(), v) == choices_.end())
    return fmt::format("must be one of {}", fmt::join(choices_, ", "));
  return "";
}

std::string OptionLimits::text() const {
  std::vector<std::string> parts;
  if (min_) parts.push_back(fmt::format(">= {}", *min_));
  if (gt_) parts.push_back(fmt::format("> {}", *gt_));
  if (max_) parts.push_back(fmt::format("<= {}", *max_));
  if (odd_) parts.push_back("odd");
  if (!choices_.empty()) parts.push_back(fmt::format("{}", fmt::join(choices_, " | ")));
  return parts.empty() ? "" : fmt::format("[{}]", fmt::join(parts, ", "));
}

std::string OptionScope::join(std::string_view key) const {
  if (key.empty()) return prefix_;
  return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
}

// Each binding keeps a pointer to its field and one to its limits (stable: std::map nodes).
template <class T>
OptionLimits& OptionScope::addNumber(std::string_view key, T& value, std::string doc) {
  ++fields_;
  T* v = &value;
  auto& e = registry_.insert(join(key), {[v](const std::string& s) { return parseNumber(s, *v); },
                                         [v] { return showNumber(*v); },
                                         nullptr,
                                         std::move(doc),
                                         {},
                                         {}});
  const OptionLimits* limits = &e.limits;  // stable: a map node
  e.violation = [v, limits] { return limits->violation(static_cast<double>(*v)); };
  return e.limits;
}

OptionLimits& OptionScope::add(std::string_view key, double& v, std::string doc) {
  return addNumber(key, v, std::move(doc));
}
OptionLimits& OptionScope::add(std::string_view key, int& v, std::string doc) {
  return addNumber(key, v, std::move(doc));
}
OptionLimits& OptionScope::add(std::string_view key, std::int64_t& v, std::string doc) {
  return addNumber(key, v, std::move(doc));
}

OptionLimits& OptionScope::add(std::string_view key, bool& value, std::string doc) {
  ++fields_;
  bool* v = &value;
  auto& e = registry_.insert(join(key), {[v](const std::string& s) { return parseBool(s, *v); },
                                         [v] { return std::string(*v ? "true" : "false"); },
                                         [] { return std::string(); },
                                         std::move(doc),
                                         {},
                                         {}});
  return e.limits;
}

OptionLimits& OptionScope::add(std::string_view key, std::string& value, std::string doc) {
  ++fields_;
  std::string* v = &value;
  auto& e = registry_.insert(join(key), {[v](const std::string& s) {
                                           *v = s;
                                           return true;
                                         },
                                         [v] { return *v; },
                                         nullptr,
                                         std::move(doc),
                                         {},
                                         {}});
  const OptionLimits* limits = &e.limits;
  e.violation = [v, limits] { return limits->violation(*v); };
  return e.limits;
}

OptionLimits& OptionScope::add(std::string_view key, Eigen::Vector3d& value, std::string doc) {
  ++fields_;
  Eigen::Vector3d* v = &value;
  auto& e = registry_.insert(join(key), {[v](const std::string& s) { return parseVector3(s, *v); },
                                         [v] { return fmt::format("{},{},{}", v->x(), v->y(), v->z()); },
                                         [v] { return v->allFinite() ? std::string() : std::string("must be finite"); },
                                         std::move(doc),
                                         {},
                                         {}});
  return e.limits;
}

void OptionScope::internal(std::string_view, std::string_view) { ++fields_; }

void OptionScope::check(std::string_view key, std::function<std::string()> rule) {
  registry_.rules_.push_back({join(key), std::move(rule)});
}

OptionRegistry::Entry& OptionRegistry::insert(const std::string& key, Entry entry) {
  // Two fields under one key would leave the first unreachable: a description error.
  auto [it, inserted] = entries_.try_emplace(key, std::move(entry));
  if (!inserted) throw std::logic_error("option key '" + key + "' is described twice");
  return it->second;
}

void OptionRegistry::add(const std::string& key, double* v, const std::string& doc) {
  OptionScope(*this, "").add(key, *v, doc);
}
void OptionRegistry::add(const std::string& key, int* v, const std::string& doc) {
  OptionScope(*this, "").add(key, *v, doc);
}
void OptionRegistry::add(const std::string& key, bool* v, const std::string& doc) {
  OptionScope(*this, "").add(key, *v, doc);
}
void OptionRegistry::add(const std::string& key, std::string* v, const std::string& doc) {
  OptionScope(*this, "").add(key, *v, doc);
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
  it->second.set_at = where;
}

void OptionRegistry::validate() const {
  const auto fail = [](const std::string& key, const Entry* e, const std::string& why) {
    InputLocation at = e ? e->set_at : InputLocation{};
    at.field = key;
    throw InputError(e ? fmt::format("{}, got {}", why, e->show()) : why, at);
  };
  for (const auto& [key, e] : entries_)
    if (e.violation)
      if (const std::string why = e.violation(); !why.empty()) fail(key, &e, why);
  for (const auto& r : rules_)
    if (const std::string why = r.rule(); !why.empty()) {
      const auto it = entries_.find(r.key);
      fail(r.key, it == entries_.end() ? nullptr : &it->second, why);
    }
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

std::string OptionRegistry::value(const std::string& key) const {
  const auto it = entries_.find(key);
  if (it == entries_.end()) throw InputError("unknown option", {"", 0, key});
  return it->second.show();
}

std::vector<std::string> OptionRegistry::keys() const {
  std::vector<std::string> out;
  for (const auto& [k, e] : entries_) out.push_back(k);
  return out;
}

std::string OptionRegistry::describe() const {
  std::string out;
  for (const auto& [k, e] : entries_) {
    const std::string limits = e.limits.text();
    out += fmt::format("  {:<42} {:<12} {}{}\n", k, e.show(), e.doc, limits.empty() ? "" : " " + limits);
  }
  return out;
}

}  // namespace dlvins::config
