#include "dlvins/dnn/checkpoint.h"

#include <fstream>
#include <iterator>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <torch/serialize.h>

#include "dlvins/core/error.h"

namespace dlvins::dnn {

// Interim implementation through torch::pickle_load: reads plain dicts only (not yet the official
// OrderedDict files, whose metadata pickle_load rejects).
StateDict loadCheckpoint(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError("cannot open checkpoint", {file.string(), 0, "checkpoint"});
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  c10::IValue value;
  try {
    value = torch::pickle_load(bytes);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("not a readable PyTorch checkpoint ({})", e.what()), {file.string(), 0, "checkpoint"});
  }
  if (!value.isGenericDict()) throw InputError("checkpoint is not a dict of tensors", {file.string(), 0, "checkpoint"});
  StateDict dict;
  for (const auto& entry : value.toGenericDict()) {
    if (!entry.key().isString() || !entry.value().isTensor()) continue;
    dict[entry.key().toStringRef()] = entry.value().toTensor();
  }
  return dict;
}

void saveCheckpoint(const StateDict& dict, const std::filesystem::path& file) {
  c10::Dict<std::string, torch::Tensor> d;
  for (const auto& [k, v] : dict) d.insert(k, v);
  const auto bytes = torch::pickle_save(c10::IValue(d));
  std::ofstream out(file, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw InputError("cannot write checkpoint", {file.string(), 0, "checkpoint"});
}

const torch::Tensor& requireTensor(const StateDict& dict, const std::string& key, const std::vector<int64_t>& shape,
                                   const std::filesystem::path& file) {
  const auto it = dict.find(key);
  if (it == dict.end()) throw InputError("checkpoint has no tensor of this name", {file.string(), 0, key});
  if (!shape.empty() && it->second.sizes().vec() != shape)
    throw InputError(fmt::format("tensor has shape [{}], expected [{}]", fmt::join(it->second.sizes().vec(), ", "),
                                 fmt::join(shape, ", ")),
                     {file.string(), 0, key});
  return it->second;
}

}  // namespace dlvins::dnn
