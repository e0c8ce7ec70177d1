#pragma once
/// \file
/// Named options bound to fields of the modules' Options structs, set from YAML files (nested
/// maps flatten to dotted keys: `tracker: {max_features: 150}` is `tracker.max_features`) and
/// from `--set key=value`. Unknown keys and unparsable values are errors naming the source.

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "dlvins/core/error.h"

namespace dlvins::config {

class OptionRegistry {
 public:
  void add(const std::string& key, double* value, const std::string& doc);
  void add(const std::string& key, int* value, const std::string& doc);
  void add(const std::string& key, bool* value, const std::string& doc);
  void add(const std::string& key, std::string* value, const std::string& doc);

  /// Parses and assigns; `where` names the file/line or "--set" for errors.
  void set(const std::string& key, const std::string& value, const InputLocation& where);
  /// "key=value" as given to --set.
  void setAssignment(const std::string& assignment);
  /// Applies every scalar of a YAML file (nested maps flatten to dotted keys). A top-level
  /// `include:` (a path or a list of paths, relative to the file) loads those files first, so the
  /// file's own keys override theirs; includes nest, and a cycle is an error naming the chain.
  void loadYaml(const std::filesystem::path& path);

  std::vector<std::string> keys() const;
  /// One line per option: key, current value, documentation.
  std::string describe() const;

 private:
  void loadYaml(const std::filesystem::path& path, std::vector<std::filesystem::path>& chain);
  struct Entry {
    std::function<bool(const std::string&)> parse;
    std::function<std::string()> show;
    std::string doc;
  };
  std::map<std::string, Entry> entries_;
};

}  // namespace dlvins::config
