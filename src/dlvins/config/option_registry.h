#pragma once
/// \file
/// Named options bound to fields of the modules' Options structs, set from YAML files (nested
/// maps flatten to dotted keys: `tracker: {max_features: 150}` is `tracker.max_features`) and
/// from `--set key=value`. Unknown keys and unparsable values are errors naming the source.
///
/// Every Options struct describes itself once, beside its definition, in a function
///   void describeOptions(config::OptionScope& s, SomeOptions& o);
/// that binds each field with its documentation and limits (`s.add("max_features", o.max_features,
/// "keypoint cap").atLeast(1)`), nests the structs it holds (`s.nested("imu", o.imu)`) and names
/// the fields that are deliberately not options (`s.internal("noise", "from the dataset")`). The
/// same description serves YAML, `--set`, `--list-options` and validation, and a test compares
/// the count of described fields with the struct's own (config/aggregate_fields.h).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/error.h"

namespace dlvins::config {

/// Limits of one option, checked by OptionRegistry::validate (fluent, on what `add` returns).
class OptionLimits {
 public:
  /// Value >= v.
  OptionLimits& atLeast(double v) {
    min_ = v;
    return *this;
  }
  /// Value > v.
  OptionLimits& greaterThan(double v) {
    gt_ = v;
    return *this;
  }
  /// Value <= v.
  OptionLimits& atMost(double v) {
    max_ = v;
    return *this;
  }
  /// A string option takes one of these values.
  OptionLimits& oneOf(std::vector<std::string> c) {
    choices_ = std::move(c);
    return *this;
  }
  /// An integer option must be odd.
  OptionLimits& oddValue() {
    odd_ = true;
    return *this;
  }

  /// "" when `value` (a number, or the string for choices) is within the limits, else why not.
  std::string violation(double value) const;
  std::string violation(const std::string& value) const;
  /// "[>= 1]", "one of a, b", ...: for --list-options.
  std::string text() const;

 private:
  std::optional<double> min_, gt_, max_;
  std::vector<std::string> choices_;
  bool odd_ = false;
};

class OptionRegistry;

/// The options of one struct under a key prefix ("tracker", "estimator.imu", or "" for the root).
class OptionScope {
 public:
  OptionScope(OptionRegistry& registry, std::string prefix) : registry_(registry), prefix_(std::move(prefix)) {}

  OptionLimits& add(std::string_view key, double& value, std::string doc);
  OptionLimits& add(std::string_view key, int& value, std::string doc);
  OptionLimits& add(std::string_view key, std::int64_t& value, std::string doc);
  OptionLimits& add(std::string_view key, bool& value, std::string doc);
  OptionLimits& add(std::string_view key, std::string& value, std::string doc);
  /// Three numbers, "x,y,z" on --set or a YAML list [x, y, z].
  OptionLimits& add(std::string_view key, Eigen::Vector3d& value, std::string doc);

  /// A nested struct: its own describeOptions under "<prefix>.<key>" ("" keeps this prefix, for a
  /// struct whose fields read as this one's).
  template <class T>
  void nested(std::string_view key, T& sub) {
    OptionScope child(registry_, join(key));
    describeOptions(child, sub);
    ++fields_;
  }
  /// A field that is deliberately not an option (set from the data, or derived): counted, so that
  /// the completeness test knows it was considered.
  void internal(std::string_view field, std::string_view why);
  /// A check across fields, run by OptionRegistry::validate: it returns "" or what is wrong, and
  /// the error names `key` (relative to this scope).
  void check(std::string_view key, std::function<std::string()> rule);

  /// Fields described directly in this scope (options, nested structs and internal fields).
  int fields() const { return fields_; }
  const std::string& prefix() const { return prefix_; }

 private:
  std::string join(std::string_view key) const;
  template <class T>
  OptionLimits& addNumber(std::string_view key, T& value, std::string doc);
  OptionRegistry& registry_;
  std::string prefix_;
  int fields_ = 0;
};

class OptionRegistry {
 public:
  OptionRegistry() = default;
  OptionRegistry(const OptionRegistry&) = delete;
  OptionRegistry& operator=(const OptionRegistry&) = delete;

  /// Binds every field of `options` (through its describeOptions) under `prefix`.
  template <class T>
  void describe(const std::string& prefix, T& options) {
    OptionScope scope(*this, prefix);
    describeOptions(scope, options);
  }

  // Single bindings, for options that belong to no struct.
  void add(const std::string& key, double* value, const std::string& doc);
  void add(const std::string& key, int* value, const std::string& doc);
  void add(const std::string& key, bool* value, const std::string& doc);
  void add(const std::string& key, std::string* value, const std::string& doc);

  /// Parses and assigns; `where` names the file/line or "--set" for errors. The location is kept
  /// for validate()'s errors.
  void set(const std::string& key, const std::string& value, const InputLocation& where);
  /// "key=value" as given to --set.
  void setAssignment(const std::string& assignment);
  /// Applies every scalar of a YAML file (nested maps flatten to dotted keys). A top-level
  /// `include:` (a path or a list of paths, relative to the file) loads those files first, so the
  /// file's own keys override theirs; includes nest, and a cycle is an error naming the chain.
  void loadYaml(const std::filesystem::path& path);

  /// Checks every option against its limits and every cross-field rule; the first violation is
  /// an InputError naming the key (and the file/line or --set that gave the value, if any).
  void validate() const;

  bool has(const std::string& key) const { return entries_.count(key) > 0; }
  /// The current value of `key` as --list-options shows it (and --set accepts it).
  std::string value(const std::string& key) const;
  std::vector<std::string> keys() const;
  /// One line per option: key, current value, documentation (with units) and limits.
  std::string describe() const;

 private:
  friend class OptionScope;
  struct Entry {
    std::function<bool(const std::string&)> parse;
    std::function<std::string()> show;
    std::function<std::string()> violation;  ///< "" when within limits
    std::string doc;
    OptionLimits limits;
    InputLocation set_at;  ///< where the value came from (empty: the default)
  };
  struct Rule {
    std::string key;
    std::function<std::string()> rule;
  };
  Entry& insert(const std::string& key, Entry entry);
  void loadYaml(const std::filesystem::path& path, std::vector<std::filesystem::path>& chain);
  std::map<std::string, Entry> entries_;
  std::vector<Rule> rules_;
};

/// Validates a single struct as it would be validated under `prefix` in a run (for library users
/// that construct a part directly): InputError naming the key on the first violation.
template <class T>
void validateOptions(const std::string& prefix, const T& options) {
  T copy = options;
  OptionRegistry registry;
  registry.describe(prefix, copy);
  registry.validate();
}

}  // namespace dlvins::config
