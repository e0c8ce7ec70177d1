#pragma once
/// \file
/// Implementations chosen by name: one registry per kind of part (extractor, tracker, verifier,
/// source, ...), each entry a factory and a one-line description. Registration is thread-safe and
/// may happen at any time before use (built-ins register in their module's registry file; tests
/// and plug-ins call add() themselves).

#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "dlvins/core/error.h"

namespace dlvins {

template <class Factory>
class Registry {
 public:
  /// `kind` names the part in errors ("extractor", "tracker", ...); `field` is the option key.
  Registry(std::string kind, std::string field) : kind_(std::move(kind)), field_(std::move(field)) {}
  /// With the built-in entries added by `add_builtins(*this)`.
  Registry(std::string kind, std::string field, const std::function<void(Registry&)>& add_builtins)
      : Registry(std::move(kind), std::move(field)) {
    add_builtins(*this);
  }

  /// Adds or replaces `name`.
  void add(const std::string& name, Factory factory, std::string description) {
    std::lock_guard lock(mutex_);
    entries_[name] = {std::move(factory), std::move(description)};
  }
  bool has(const std::string& name) const {
    std::lock_guard lock(mutex_);
    return entries_.count(name) > 0;
  }
  /// The factory of `name`; InputError naming the option field and listing the known names.
  Factory get(const std::string& name) const {
    std::lock_guard lock(mutex_);
    const auto it = entries_.find(name);
    if (it == entries_.end())
      throw InputError(fmt::format("unknown {} '{}' (known: {})", kind_, name, fmt::join(namesLocked(), ", ")),
                       {"", 0, field_});
    return it->second.factory;
  }
  std::vector<std::string> names() const {
    std::lock_guard lock(mutex_);
    return namesLocked();
  }
  /// (name, description) pairs, sorted by name.
  std::vector<std::pair<std::string, std::string>> list() const {
    std::lock_guard lock(mutex_);
    std::vector<std::pair<std::string, std::string>> out;
    for (const auto& [name, e] : entries_) out.emplace_back(name, e.description);
    return out;
  }
  const std::string& kind() const { return kind_; }

 private:
  std::vector<std::string> namesLocked() const {
    std::vector<std::string> out;
    for (const auto& [name, e] : entries_) out.push_back(name);
    return out;
  }
  struct Entry {
    Factory factory;
    std::string description;
  };
  std::string kind_, field_;
  mutable std::mutex mutex_;
  std::map<std::string, Entry> entries_;
};

}  // namespace dlvins
