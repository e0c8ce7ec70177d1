// LighterGlue's ONNX export -> a LightGlue state dict (module layout). See PROVENANCE.md of
// ../shared/models for the layout: biases and LayerNorm weights are named initializers; linear
// weights are anonymous `onnx::MatMul_*` initializers, stored transposed, whose consuming MatMul
// node is named by module path (`/net/transformers.0/self_attn/Wqkv/MatMul`; `_1` = the second
// image's use of the same weight).
#include <sstream>

#include <fmt/format.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/lightglue.h"
#include "dlvins/dnn/onnx_reader.h"

namespace dlvins::dnn {
namespace {

torch::Tensor toTensor(const onnx::Initializer& init) {
  return torch::from_blob(const_cast<float*>(init.data.data()), init.dims, torch::kFloat32).clone();
}

/// "/net/transformers.0/self_attn/ffn/ffn.0/MatMul" -> "net.transformers.0.self_attn.ffn.0";
/// empty when a scope ends in "_1" (a repeated use of a weight already mapped).
std::string modulePath(const std::string& node_name) {
  std::vector<std::string> parts;
  std::stringstream ss(node_name);
  for (std::string p; std::getline(ss, p, '/');)
    if (!p.empty()) parts.push_back(p);
  if (parts.size() < 2) return {};
  parts.pop_back();  // "MatMul"
  std::vector<std::string> path;
  for (const auto& p : parts) {
    if (p.size() > 2 && p.compare(p.size() - 2, 2, "_1") == 0) return {};
    // nn.Sequential children appear as "ffn/ffn.0": the child's scope repeats its parent's name.
    if (!path.empty() && p.rfind(path.back() + ".", 0) == 0)
      path.back() = p;
    else
      path.push_back(p);
  }
  std::string out;
  for (const auto& p : path) out += (out.empty() ? "" : ".") + p;
  return out;
}

}  // namespace

StateDict lightGlueStateDictFromOnnx(const std::filesystem::path& file) {
  const onnx::Graph g = onnx::readOnnx(file);
  StateDict dict;
  for (const auto& init : g.initializers)
    if (init.data_type == 1 && init.name.rfind("onnx::", 0) != 0 && init.name.rfind("/", 0) != 0)
      dict[init.name] = toTensor(init);
  for (const auto& node : g.nodes) {
    if (node.op_type != "MatMul" || node.inputs.size() != 2) continue;
    const onnx::Initializer* w = g.initializer(node.inputs[1]);
    if (!w || w->data_type != 1 || w->dims.size() != 2) continue;
    const std::string path = modulePath(node.name);
    if (path.empty()) continue;
    const std::string key = path + ".weight";
    auto t = toTensor(*w).t().contiguous();  // stored as Linear.weight^T
    const auto it = dict.find(key);
    if (it != dict.end() && !torch::equal(it->second, t))
      throw InputError(fmt::format("two different weights map to '{}'", key), {file.string(), 0, ""});
    dict[key] = t;
  }
  if (dict.empty()) throw InputError("no LightGlue weights found in the ONNX graph", {file.string(), 0, ""});
  return dict;
}

}  // namespace dlvins::dnn
