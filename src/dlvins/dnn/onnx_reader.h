#pragma once
/// \file
/// A minimal ONNX reader: the initializers and nodes of ModelProto.graph, parsed straight from
/// the protobuf wire format (no protobuf or onnx library). Enough to take trained weights out of
/// an exported model (LighterGlue's ONNX export); it runs nothing. Torch-free.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace dlvins::onnx {

/// One `TensorProto` initializer. Float tensors (data_type 1) have their values in `data`
/// (from raw_data or float_data); other types keep only name, type and dims.
struct Initializer {
  std::string name;
  std::vector<int64_t> dims;
  int data_type = 0;        ///< TensorProto.DataType: 1 = FLOAT, 7 = INT64, ...
  std::vector<float> data;  ///< row-major values (FLOAT only)
  int64_t numel() const;
};

/// One `NodeProto` (attributes are not read).
struct Node {
  std::string name;
  std::string op_type;
  std::vector<std::string> inputs, outputs;
};

struct Graph {
  std::vector<Initializer> initializers;
  std::vector<Node> nodes;
  std::vector<std::string> inputs, outputs;  ///< graph input / output names
  /// The initializer called `name`, or nullptr.
  const Initializer* initializer(const std::string& name) const;
};

/// Parses `file`. InputError naming the file when it is missing, truncated, not protobuf, or has no
/// graph, or when a float initializer's data does not match its dims (external data is rejected).
Graph readOnnx(const std::filesystem::path& file);
/// The same from bytes in memory (`what` names the source in errors).
Graph parseOnnx(const std::string& bytes, const std::string& what);

}  // namespace dlvins::onnx
