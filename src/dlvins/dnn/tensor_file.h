#pragma once
/// \file
/// A single tensor from a PyTorch file, for modules that must stay torch-free (loop/vlad reads
/// AnyLoc's VLAD centres through it). Torch-free header; implemented beside loadCheckpoint.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace dlvins::dnn {

struct TensorFile {
  std::vector<std::int64_t> shape;
  std::vector<float> values;  ///< row-major, converted to float32
};

/// The tensor of a zip file written by `torch.save(tensor)` (by torch 1.x or 2.x, e.g. AnyLoc's
/// c_centers.pt and its re-saved plain copy), or of a dict of tensors: the one named `key`, or
/// its only tensor when `key` is empty. InputError naming the file when it is missing, corrupt,
/// holds no floating-point tensor, several without a `key`, or lacks `key`.
TensorFile loadTensorFile(const std::filesystem::path& file, const std::string& key = "");

}  // namespace dlvins::dnn
