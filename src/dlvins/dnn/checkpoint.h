#pragma once
/// \file
/// PyTorch checkpoints as name -> tensor maps. Internal to dnn/ (includes torch).

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <torch/types.h>

namespace dlvins::dnn {

using StateDict = std::map<std::string, torch::Tensor>;

/// Loads the tensors of a checkpoint written by Python's `torch.save(state_dict)` (zip format,
/// dict or OrderedDict, optionally wrapped in {"state_dict": ...} / {"model": ...}) or by
/// `saveCheckpoint`. InputError naming the file when it is missing, not a checkpoint, or corrupt.
StateDict loadCheckpoint(const std::filesystem::path& file);

/// Writes `dict` in a form `loadCheckpoint` reads (tests make official-layout checkpoints with it).
void saveCheckpoint(const StateDict& dict, const std::filesystem::path& file);

/// The tensor `key` of `dict`, checked against `shape` (empty = any): InputError naming `file` and
/// the key when it is missing or has another shape.
const torch::Tensor& requireTensor(const StateDict& dict, const std::string& key, const std::vector<int64_t>& shape,
                                   const std::filesystem::path& file);

}  // namespace dlvins::dnn
