#include "dlvins/dnn/onednn_convnet.h"

#include <cstring>
#include <optional>
#include <utility>

#include <fmt/format.h>
#include <torch/torch.h>

#include "dlvins/core/error.h"

#ifdef DLVINS_WITH_ONEDNN
#include <oneapi/dnnl/dnnl.hpp>
#endif

namespace dlvins::dnn {

#ifdef DLVINS_WITH_ONEDNN

namespace {

using dnnl::memory;
using Tag = memory::format_tag;
using Type = memory::data_type;

// One planned layer: optional reorder of its input, the convolution, an optional pool.
struct Step {
  int layer = -1;
  std::optional<dnnl::reorder> src_reorder;
  memory producer;  // the output it reads (the image memory for the first layer)
  memory src;  // the convolution's input (the producer's output, or the reordered copy)
  dnnl::convolution_forward conv;
  memory weights, bias, dst;
  std::optional<dnnl::pooling_forward> pool;
  memory pooled;
  std::string impl;
  const memory& out() const { return pool ? pooled : dst; }
};

}  // namespace

struct OneDnnConvNet::Impl {
  std::vector<ConvNetLayer> layers;  // weights and biases as contiguous CPU float
  dnnl::engine engine{dnnl::engine::kind::cpu, 0};
  dnnl::stream stream{engine};
  // The plan of the last shape and output set.
  std::vector<int64_t> shape;
  std::vector<int> outputs;
  memory input;  // plain NCHW, its handle set per run
  std::vector<Step> steps;
  std::vector<int> step_of;  // layer -> index in steps, -1 = not run

  void plan(const std::vector<int64_t>& dims, const std::vector<int>& wanted);
};

void OneDnnConvNet::Impl::plan(const std::vector<int64_t>& dims, const std::vector<int>& wanted) {
  steps.clear();
  step_of.assign(layers.size(), -1);
  std::vector<bool> needed(layers.size(), false);
  for (int o : wanted) needed[static_cast<std::size_t>(o)] = true;
  for (int i = static_cast<int>(layers.size()) - 1; i >= 0; --i)
    if (needed[static_cast<std::size_t>(i)] && layers[static_cast<std::size_t>(i)].input >= 0)
      needed[static_cast<std::size_t>(layers[static_cast<std::size_t>(i)].input)] = true;

  input = memory({dims, Type::f32, Tag::nchw}, engine, DNNL_MEMORY_NONE);
  // Spatial size and channels of each layer's output.
  std::vector<memory::dims> out_dims(layers.size());
  for (std::size_t i = 0; i < layers.size(); ++i) {
    if (!needed[i]) continue;
    const auto& L = layers[i];
    const memory::dims in_dims = L.input < 0 ? memory::dims(dims) : out_dims[static_cast<std::size_t>(L.input)];
    const memory& producer = L.input < 0 ? input : steps[static_cast<std::size_t>(step_of[static_cast<std::size_t>(L.input)])].out();
    const int64_t out_c = L.weight.size(0), k = L.weight.size(2), pad = k / 2;
    const memory::dims conv_dims{in_dims[0], out_c, in_dims[2], in_dims[3]};
    const memory::dims w_dims{out_c, L.weight.size(1), k, k};

    Step s;
    s.layer = static_cast<int>(i);
    dnnl::primitive_attr attr;
    if (L.relu) {
      dnnl::post_ops ops;
      ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
      attr.set_post_ops(ops);
    }
    const auto any = [](const memory::dims& d) { return memory::desc(d, Type::f32, Tag::any); };
    std::optional<dnnl::convolution_forward::primitive_desc> pd;
    // Outputs in the 16-channel blocked layout (nChw16c) that the AVX-512 kernels, Winograd's
    // included, read: left to "any", a direct kernel may choose another and cost a reorder (7 ms
    // after SuperPoint's first layer).
    const auto make = [&](dnnl::algorithm alg, bool blocked) {
      const memory::desc dst_md = blocked ? memory::desc(conv_dims, Type::f32, Tag::aBcd16b) : any(conv_dims);
      const dnnl::convolution_forward::desc d(dnnl::prop_kind::forward_inference, alg, any(in_dims), any(w_dims),
                                              memory::desc({out_c}, Type::f32, Tag::x), dst_md, {1, 1},
                                              {pad, pad}, {pad, pad});
      pd.emplace(d, attr, engine);
    };
    const auto attempt = [&](dnnl::algorithm alg) {
      for (const bool blocked : {out_c % 16 == 0, false}) {
        try {
          make(alg, blocked);
          return;
        } catch (const dnnl::error&) {
          pd.reset();  // no kernel of this kind for this CPU, shape or layout
        }
      }
    };
    if (L.winograd && k == 3) attempt(dnnl::algorithm::convolution_winograd);
    if (!pd) attempt(dnnl::algorithm::convolution_direct);
    if (!pd) make(dnnl::algorithm::convolution_direct, false);  // throws oneDNN's own error
    s.impl = pd->impl_info_str();
    s.conv = dnnl::convolution_forward(*pd);

    s.producer = producer;
    if (pd->src_desc() != producer.get_desc()) {
      s.src = memory(pd->src_desc(), engine);
      s.src_reorder = dnnl::reorder(producer, s.src);
    } else {
      s.src = producer;
    }
    // Weights from the plain OIHW copy into the primitive's layout (Winograd's transformed one too).
    memory plain_w({w_dims, Type::f32, Tag::oihw}, engine, L.weight.data_ptr<float>());
    s.weights = memory(pd->weights_desc(), engine);
    dnnl::reorder(plain_w, s.weights).execute(stream, plain_w, s.weights);
    stream.wait();  // plain_w wraps the tensor only for this reorder
    s.bias = memory(pd->bias_desc(), engine);
    std::memcpy(s.bias.get_data_handle(), L.bias.data_ptr<float>(), static_cast<std::size_t>(out_c) * sizeof(float));
    s.dst = memory(pd->dst_desc(), engine);
    out_dims[i] = conv_dims;

    if (L.pool2) {
      const memory::dims pooled_dims{conv_dims[0], out_c, conv_dims[2] / 2, conv_dims[3] / 2};
      const int64_t pad_b = (pooled_dims[2] - 1) * 2 + 2 - conv_dims[2], pad_r = (pooled_dims[3] - 1) * 2 + 2 - conv_dims[3];
      const dnnl::pooling_forward::desc pool_d(dnnl::prop_kind::forward_inference, dnnl::algorithm::pooling_max,
                                               pd->dst_desc(), any(pooled_dims), {2, 2}, {2, 2}, {0, 0}, {pad_b, pad_r});
      const dnnl::pooling_forward::primitive_desc pool_pd(pool_d, engine);
      s.pool = dnnl::pooling_forward(pool_pd);
      s.pooled = memory(pool_pd.dst_desc(), engine);
      out_dims[i] = pooled_dims;
    }
    step_of[i] = static_cast<int>(steps.size());
    steps.push_back(std::move(s));
  }
  stream.wait();
  shape = dims;
  outputs = wanted;
}

OneDnnConvNet::OneDnnConvNet(std::vector<ConvNetLayer> layers) : impl_(std::make_unique<Impl>()) {
  for (std::size_t i = 0; i < layers.size(); ++i) {
    auto& L = layers[i];
    if (!L.weight.defined() || L.weight.dim() != 4 || L.weight.size(2) != L.weight.size(3) || L.weight.size(2) % 2 != 1)
      throw InputError(fmt::format("conv net layer {}: weight must be [out, in, k, k] with odd k", i), {"", 0, "weight"});
    if (!L.bias.defined() || L.bias.dim() != 1 || L.bias.size(0) != L.weight.size(0))
      throw InputError(fmt::format("conv net layer {}: bias must be [out]", i), {"", 0, "bias"});
    if (L.input >= static_cast<int>(i) || L.input < -1)
      throw InputError(fmt::format("conv net layer {}: input {} is not an earlier layer", i, L.input), {"", 0, "input"});
    if (L.input >= 0 && layers[static_cast<std::size_t>(L.input)].weight.size(0) != L.weight.size(1))
      throw InputError(fmt::format("conv net layer {}: {} input channels, layer {} gives {}", i, L.weight.size(1),
                                   L.input, layers[static_cast<std::size_t>(L.input)].weight.size(0)),
                       {"", 0, "weight"});
    L.weight = L.weight.to(torch::kCPU, torch::kFloat).contiguous();
    L.bias = L.bias.to(torch::kCPU, torch::kFloat).contiguous();
  }
  impl_->layers = std::move(layers);
}

OneDnnConvNet::~OneDnnConvNet() = default;

std::vector<torch::Tensor> OneDnnConvNet::run(const torch::Tensor& images, const std::vector<int>& outputs) {
  auto& m = *impl_;
  if (m.layers.empty()) throw InputError("conv net has no layers", {"", 0, "layers"});
  if (!images.defined() || images.dim() != 4 || images.size(1) != m.layers.front().weight.size(1))
    throw InputError(fmt::format("conv net expects images [B, {}, H, W]", m.layers.front().weight.size(1)),
                     {"", 0, "image"});
  for (int o : outputs)
    if (o < 0 || o >= static_cast<int>(m.layers.size()))
      throw InputError(fmt::format("conv net has no layer {}", o), {"", 0, "outputs"});
  const torch::Tensor x = images.to(torch::kCPU, torch::kFloat).contiguous();
  const std::vector<int64_t> dims(x.sizes().begin(), x.sizes().end());
  if (dims != m.shape || outputs != m.outputs) m.plan(dims, outputs);

  m.input.set_data_handle(x.data_ptr<float>());
  for (auto& s : m.steps) {
    if (s.src_reorder) s.src_reorder->execute(m.stream, s.producer, s.src);
    s.conv.execute(m.stream, {{DNNL_ARG_SRC, s.src}, {DNNL_ARG_WEIGHTS, s.weights}, {DNNL_ARG_BIAS, s.bias}, {DNNL_ARG_DST, s.dst}});
    if (s.pool) s.pool->execute(m.stream, {{DNNL_ARG_SRC, s.dst}, {DNNL_ARG_DST, s.pooled}});
  }
  std::vector<torch::Tensor> result;
  result.reserve(outputs.size());
  for (int o : outputs) {
    memory src = m.steps[static_cast<std::size_t>(m.step_of[static_cast<std::size_t>(o)])].out();
    const memory::dims d = src.get_desc().dims();
    torch::Tensor t = torch::empty({d[0], d[1], d[2], d[3]}, torch::kFloat);
    memory plain({d, Type::f32, Tag::nchw}, m.engine, t.data_ptr<float>());
    dnnl::reorder(src, plain).execute(m.stream, src, plain);
    result.push_back(std::move(t));
  }
  m.stream.wait();
  return result;
}

std::string OneDnnConvNet::implementation(int layer) const {
  const auto& m = *impl_;
  if (layer < 0 || layer >= static_cast<int>(m.step_of.size()) || m.step_of[static_cast<std::size_t>(layer)] < 0) return "";
  return m.steps[static_cast<std::size_t>(m.step_of[static_cast<std::size_t>(layer)])].impl;
}

bool oneDnnConvNetAvailable() {
  static const bool ok = [] {
    try {
      dnnl::engine e(dnnl::engine::kind::cpu, 0);
      return true;
    } catch (const dnnl::error&) {
      return false;
    }
  }();
  return ok;
}

#else  // !DLVINS_WITH_ONEDNN

struct OneDnnConvNet::Impl {};

bool oneDnnConvNetAvailable() { return false; }

OneDnnConvNet::OneDnnConvNet(std::vector<ConvNetLayer>) {
  throw InputError("this build has no oneDNN (install libdnnl-dev and reconfigure)", {"", 0, "onednn"});
}
OneDnnConvNet::~OneDnnConvNet() = default;
std::vector<torch::Tensor> OneDnnConvNet::run(const torch::Tensor&, const std::vector<int>&) { return {}; }
std::string OneDnnConvNet::implementation(int) const { return ""; }

#endif

}  // namespace dlvins::dnn
