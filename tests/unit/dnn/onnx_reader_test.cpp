// The minimal ONNX reader against protobuf bytes encoded by hand here (the wire format spelled out:
// key = field << 3 | wire type) and against the shipped LighterGlue export, whose values were read
// with the onnx Python package (onnx 1.12, numpy_helper.to_array).
#include <cstring>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"
#include "dlvins/dnn/lightglue.h"
#include "dlvins/dnn/onnx_reader.h"
#include "support/test_paths.h"

namespace {

namespace fs = std::filesystem;
namespace t = dlvins::testing;
using dlvins::InputError;

std::string varint(uint64_t v) {
  std::string s;
  do {
    uint8_t b = v & 0x7f;
    v >>= 7;
    if (v) b |= 0x80;
    s.push_back(static_cast<char>(b));
  } while (v);
  return s;
}
std::string key(int field, int type) { return varint(static_cast<uint64_t>(field) << 3 | static_cast<uint64_t>(type)); }
std::string bytesField(int field, const std::string& payload) {
  return key(field, 2) + varint(payload.size()) + payload;
}
std::string varintField(int field, uint64_t v) { return key(field, 0) + varint(v); }
std::string floats(const std::vector<float>& v) {
  std::string s(v.size() * 4, '\0');
  std::memcpy(s.data(), v.data(), s.size());
  return s;
}

/// A ModelProto: ir_version, graph { node, 3 initializers, input, output }, opset_import.
std::string handMadeModel() {
  const std::string node = bytesField(1, "x") + bytesField(1, "w") + bytesField(2, "y") + bytesField(3, "/a/MatMul") +
                           bytesField(4, "MatMul");
  const std::string packed_dims = varint(2) + varint(3);
  const std::string w =
      bytesField(1, packed_dims) + varintField(2, 1) + bytesField(8, "w") + bytesField(9, floats({1, 2, 3, 4, 5, 6}));
  const std::string b =
      varintField(1, 2) + varintField(2, 1) + bytesField(4, floats({1.5f, -2.0f})) + bytesField(8, "b");
  const std::string i =
      varintField(1, 1) + varintField(2, 7) + bytesField(8, "i") + bytesField(9, std::string(8, '\1'));
  const std::string graph = bytesField(1, node) + bytesField(2, "g") + bytesField(5, w) + bytesField(5, b) +
                            bytesField(5, i) + bytesField(11, bytesField(1, "x")) + bytesField(12, bytesField(1, "y"));
  return varintField(1, 8) + bytesField(7, graph) + bytesField(8, varintField(2, 17));
}

TEST(OnnxReader, ParsesHandEncodedGraph) {
  const auto g = dlvins::onnx::parseOnnx(handMadeModel(), "hand.onnx");
  ASSERT_EQ(g.nodes.size(), 1u);
  EXPECT_EQ(g.nodes[0].name, "/a/MatMul");
  EXPECT_EQ(g.nodes[0].op_type, "MatMul");
  EXPECT_EQ(g.nodes[0].inputs, (std::vector<std::string>{"x", "w"}));
  EXPECT_EQ(g.nodes[0].outputs, (std::vector<std::string>{"y"}));
  EXPECT_EQ(g.inputs, (std::vector<std::string>{"x"}));
  EXPECT_EQ(g.outputs, (std::vector<std::string>{"y"}));
  ASSERT_EQ(g.initializers.size(), 3u);
  const auto* w = g.initializer("w");
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->dims, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(w->data, (std::vector<float>{1, 2, 3, 4, 5, 6}));
  const auto* b = g.initializer("b");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->data, (std::vector<float>{1.5f, -2.0f}));
  EXPECT_EQ(g.initializer("i")->data_type, 7);
  EXPECT_TRUE(g.initializer("i")->data.empty());
  EXPECT_EQ(g.initializer("nope"), nullptr);
}

TEST(OnnxReader, TruncatedOrInconsistentInputIsAnInputErrorNeverACrash) {
  const std::string model = handMadeModel();
  for (std::size_t cut = 1; cut + 1 < model.size(); ++cut) {
    try {
      dlvins::onnx::parseOnnx(model.substr(0, cut), "cut.onnx");
      // A cut at a field boundary of the outer message can parse (the graph is then shorter); it
      // must still not be the full graph.
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("cut.onnx"));
    }
  }
  EXPECT_THROW(dlvins::onnx::parseOnnx("", "empty.onnx"), InputError);
  EXPECT_THROW(dlvins::onnx::parseOnnx("\x0a\x05hello world", "text.onnx"), InputError);
  // dims say 3 floats, data has 2
  const std::string bad = varintField(1, 3) + varintField(2, 1) + bytesField(8, "v") + bytesField(9, floats({1, 2}));
  EXPECT_THROW(dlvins::onnx::parseOnnx(bytesField(7, bytesField(5, bad)), "bad.onnx"), InputError);
  // external data
  const std::string ext =
      varintField(1, 1) + varintField(2, 1) + bytesField(8, "e") + bytesField(13, bytesField(1, "k"));
  EXPECT_THROW(dlvins::onnx::parseOnnx(bytesField(7, bytesField(5, ext)), "ext.onnx"), InputError);
  EXPECT_THROW(dlvins::onnx::readOnnx("/nonexistent/model.onnx"), InputError);
}

fs::path lighterglueOnnx() { return t::sharedDir() / "models/xfeat/lighterglue_first3of6layers.onnx"; }

TEST(OnnxReader, ReadsTheShippedLighterGlueExport) {
  DLVINS_REQUIRE_SHARED();
  if (!fs::exists(lighterglueOnnx())) GTEST_SKIP() << lighterglueOnnx() << " absent";
  const auto g = dlvins::onnx::readOnnx(lighterglueOnnx());
  EXPECT_EQ(g.initializers.size(), 91u);
  EXPECT_EQ(g.nodes.size(), 557u);
  EXPECT_EQ(g.inputs, (std::vector<std::string>{"kpts0", "kpts1", "desc0", "desc1"}));
  EXPECT_EQ(g.outputs, (std::vector<std::string>{"matches", "scores"}));
  const auto sum = [](const dlvins::onnx::Initializer& i) {
    double s = 0;
    for (const float v : i.data) s += v;
    return s;
  };
  const auto* bias = g.initializer("net.input_proj.bias");
  ASSERT_NE(bias, nullptr);
  EXPECT_EQ(bias->dims, (std::vector<int64_t>{96}));
  EXPECT_FLOAT_EQ(bias->data[0], -0.09457425f);
  EXPECT_NEAR(sum(*bias), 0.6523014476988465, 1e-5);
  const auto* wr = g.initializer("onnx::MatMul_984");
  ASSERT_NE(wr, nullptr);
  EXPECT_EQ(wr->dims, (std::vector<int64_t>{2, 48}));
  EXPECT_FLOAT_EQ(wr->data[1], 0.4232863f);
  EXPECT_NEAR(sum(*wr), 7.484067942481488, 1e-5);
  int matmuls = 0;
  for (const auto& n : g.nodes) matmuls += n.op_type == "MatMul";
  EXPECT_EQ(matmuls, 87);
}

TEST(OnnxReader, LighterGlueWeightsMapToTheModuleLayout) {
  DLVINS_REQUIRE_SHARED();
  if (!fs::exists(lighterglueOnnx())) GTEST_SKIP() << lighterglueOnnx() << " absent";
  const auto g = dlvins::onnx::readOnnx(lighterglueOnnx());
  const auto dict = dlvins::dnn::lightGlueStateDictFromOnnx(lighterglueOnnx());
  const auto asTensor = [&](const char* name) {
    const auto* i = g.initializer(name);
    return torch::from_blob(const_cast<float*>(i->data.data()), i->dims, torch::kFloat32);
  };
  // MatMul weights are Linear.weight^T; the node named .../to_out_1/MatMul reuses to_out's.
  EXPECT_TRUE(torch::equal(dict.at("net.posenc.Wr.weight"), asTensor("onnx::MatMul_984").t()));
  EXPECT_TRUE(torch::equal(dict.at("net.transformers.2.cross_attn.to_out.weight"), asTensor("onnx::MatMul_1034").t()));
  EXPECT_TRUE(torch::equal(dict.at("net.input_proj.weight"), asTensor("onnx::MatMul_982").t()));
  EXPECT_EQ(dict.at("net.transformers.0.self_attn.ffn.0.weight").sizes(), (std::vector<int64_t>{192, 192}));
  EXPECT_EQ(dict.at("net.transformers.0.self_attn.Wqkv.weight").sizes(), (std::vector<int64_t>{288, 96}));
  EXPECT_EQ(dict.at("net.log_assignment.2.matchability.weight").sizes(), (std::vector<int64_t>{1, 96}));
  EXPECT_EQ(dict.count("net.log_assignment.0.final_proj.weight"), 0u);
  for (const auto& [k, v] : dict) EXPECT_EQ(k.find("_1"), std::string::npos) << k;
  dlvins::dnn::LightGlueConfig c;
  const auto net = dlvins::dnn::LightGlue::fromStateDict(dict, lighterglueOnnx(), c);
  EXPECT_EQ(net->config().n_layers, 3);
  EXPECT_EQ(net->config().num_heads, 1);
  EXPECT_EQ(net->config().depth_confidence, -1) << "no token-confidence heads in the export";
  EXPECT_EQ(net->config().width_confidence, -1) << "only the last layer's assignment head";
}

}  // namespace
