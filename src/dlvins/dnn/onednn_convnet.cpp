#include "dlvins/dnn/onednn_convnet.h"

#include <cstring>
#include <optional>
#include <unordered_map>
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

// One planned layer: optional average-pool of its input, optional reorder into the layout the
// convolution wants, the convolution (or resize) with its fused post-ops, an optional max-pool.
struct Step {
  memory producer;  // the output it reads (the image memory for the first layer)
  std::optional<dnnl::pooling_forward> in_pool;
  memory in_pooled;
  std::optional<dnnl::reorder> src_reorder;
  memory src;  // the primitive's input (the producer's output, pooled and/or reordered)
  std::optional<dnnl::convolution_forward> conv;
  std::optional<dnnl::resampling_forward> resize;
  std::optional<dnnl::binary> sum;  // pre_sum + addend, when the sum is not fused in
  memory pre_sum;
  memory weights, bias, dst;
  memory addend;  // the added layer's output (binary post-op), if any
  int addend_arg = 0;
  std::optional<dnnl::pooling_forward> pool;
  memory pooled;
  std::string impl;
  const memory& out() const { return pool ? pooled : dst; }
};

}  // namespace

struct OneDnnConvNet::Impl {
  std::vector<ConvNetLayer> layers;  // weights and biases as contiguous CPU float
  OneDnnConvNet::Layout layout = OneDnnConvNet::Layout::Blocked;
  dnnl::engine engine{dnnl::engine::kind::cpu, 0};
  dnnl::stream stream{engine};
  // The plan of the last shape and output set.
  std::vector<int64_t> shape;
  std::vector<int> outputs;
  bool input_nhwc = false;
  memory input;  // NCHW or NHWC, its handle set per run
  std::vector<Step> steps;
  std::vector<int> step_of;  // layer -> index in steps, -1 = not run

  void plan(const std::vector<int64_t>& dims, const std::vector<int>& wanted, bool nhwc_input);
};

void OneDnnConvNet::Impl::plan(const std::vector<int64_t>& dims, const std::vector<int>& wanted, bool nhwc_input) {
  steps.clear();
  step_of.assign(layers.size(), -1);
  std::vector<bool> needed(layers.size(), false);
  for (int o : wanted) needed[static_cast<std::size_t>(o)] = true;
  for (int i = static_cast<int>(layers.size()) - 1; i >= 0; --i) {
    const auto& L = layers[static_cast<std::size_t>(i)];
    if (!needed[static_cast<std::size_t>(i)]) continue;
    for (int dep : {L.input, L.add, L.size_of})
      if (dep >= 0) needed[static_cast<std::size_t>(dep)] = true;
  }

  const bool nhwc = layout == OneDnnConvNet::Layout::ChannelsLast;
  // One channel: NCHW and NHWC are the same bytes.
  input =
      memory({dims, Type::f32, nhwc_input || (nhwc && dims[1] == 1) ? Tag::nhwc : Tag::nchw}, engine, DNNL_MEMORY_NONE);
  const auto any = [](const memory::dims& d) { return memory::desc(d, Type::f32, Tag::any); };
  const auto srcFor = [&](const memory::dims& d) { return nhwc ? memory::desc(d, Type::f32, Tag::nhwc) : any(d); };
  const auto outOf = [&](int layer) -> const memory& {
    return steps[static_cast<std::size_t>(step_of[static_cast<std::size_t>(layer)])].out();
  };
  for (std::size_t i = 0; i < layers.size(); ++i) {
    if (!needed[i]) continue;
    const auto& L = layers[i];
    Step s;
    s.producer = L.input < 0 ? input : outOf(L.input);
    memory::dims in_dims = s.producer.get_desc().dims();
    memory conv_in = s.producer;
    if (L.op == ConvNetLayer::Op::Conv && L.input_avg_pool > 1) {
      const int64_t p = L.input_avg_pool;
      const memory::dims pd_dims{in_dims[0], in_dims[1], in_dims[2] / p, in_dims[3] / p};
      const dnnl::pooling_forward::desc d(dnnl::prop_kind::forward_inference,
                                          dnnl::algorithm::pooling_avg_exclude_padding, s.producer.get_desc(),
                                          any(pd_dims), {p, p}, {p, p}, {0, 0}, {0, 0});
      const dnnl::pooling_forward::primitive_desc ppd(d, engine);
      s.in_pool = dnnl::pooling_forward(ppd);
      s.in_pooled = memory(ppd.dst_desc(), engine);
      conv_in = s.in_pooled;
      in_dims = pd_dims;
    }

    // Output shape.
    memory::dims out_dims;
    int64_t k = 0, pad = 0;
    if (L.op == ConvNetLayer::Op::Conv) {
      k = L.weight.size(2);
      pad = L.padding >= 0 ? L.padding : k / 2;
      out_dims = {in_dims[0], L.weight.size(0), (in_dims[2] + 2 * pad - k) / L.stride + 1,
                  (in_dims[3] + 2 * pad - k) / L.stride + 1};
    } else {
      const memory::dims ref = outOf(L.size_of).get_desc().dims();
      out_dims = {in_dims[0], in_dims[1], ref[2], ref[3]};
    }
    if (out_dims[2] < 1 || out_dims[3] < 1)
      throw InputError(fmt::format("conv net layer {}: input {}x{} too small", i, in_dims[2], in_dims[3]),
                       {"", 0, "image"});

    if (L.add >= 0) {
      s.addend = outOf(L.add);
      if (s.addend.get_desc().dims() != out_dims)
        throw InputError(fmt::format("conv net layer {}: adds layer {} of another shape", i, L.add), {"", 0, "add"});
    }
    // Activation, then the sum as a binary post-op (fused_add) or left to its own primitive.
    const auto attrFor = [&](bool fused_add) {
      dnnl::post_ops ops;
      if (L.relu) ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.0f, 0.0f);
      if (L.sigmoid) ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_logistic, 0.0f, 0.0f);
      s.addend_arg = fused_add ? DNNL_ARG_ATTR_MULTIPLE_POST_OP(ops.len()) | DNNL_ARG_SRC_1 : 0;
      if (fused_add) ops.append_binary(dnnl::algorithm::binary_add, s.addend.get_desc());
      dnnl::primitive_attr attr;
      attr.set_post_ops(ops);
      return attr;
    };
    // The sum is written in the addend's layout; otherwise convolutions write channels-last or the
    // 16-channel blocked layout (nChw16c) that the AVX-512 kernels, Winograd's included, read: left
    // to "any", a direct kernel may choose another and cost a reorder (7 ms after SuperPoint's first
    // layer).
    const auto dstFor = [&](bool blocked) {
      if (L.add >= 0) return s.addend.get_desc();
      if (nhwc) return memory::desc(out_dims, Type::f32, Tag::nhwc);
      return blocked ? memory::desc(out_dims, Type::f32, Tag::aBcd16b) : any(out_dims);
    };

    memory::desc src_desc;
    bool separate_sum = L.add >= 0;
    if (L.op == ConvNetLayer::Op::Conv) {
      const int64_t out_c = out_dims[1];
      const memory::dims w_dims{out_c, L.weight.size(1), k, k};
      std::optional<dnnl::convolution_forward::primitive_desc> pd;
      const auto make = [&](dnnl::algorithm alg, bool blocked, const dnnl::primitive_attr& attr) {
        const dnnl::convolution_forward::desc d(dnnl::prop_kind::forward_inference, alg, srcFor(in_dims), any(w_dims),
                                                memory::desc({out_c}, Type::f32, Tag::x), dstFor(blocked),
                                                {L.stride, L.stride}, {pad, pad}, {pad, pad});
        pd.emplace(d, attr, engine);
      };
      const auto attempt = [&](dnnl::algorithm alg, const dnnl::primitive_attr& attr) {
        for (const bool blocked : {out_c % 16 == 0, false}) {
          try {
            make(alg, blocked, attr);
            return;
          } catch (const dnnl::error&) {
            pd.reset();  // no kernel of this kind for this CPU, shape or layout
          }
        }
      };
      const auto choose = [&](const dnnl::primitive_attr& attr) {
        pd.reset();
        if (L.winograd && k == 3 && L.stride == 1) attempt(dnnl::algorithm::convolution_winograd, attr);
        if (!pd) attempt(dnnl::algorithm::convolution_direct, attr);
        if (!pd) make(dnnl::algorithm::convolution_direct, false, attr);  // throws oneDNN's own error
      };
      choose(attrFor(L.add >= 0));
      separate_sum = false;
      // Some shapes have only oneDNN's reference kernel with a fused sum (block1's last layer of
      // XFeat: 140 ms): then the sum runs on its own.
      if (L.add >= 0 && std::string(pd->impl_info_str()).rfind("ref", 0) == 0) {
        choose(attrFor(false));
        separate_sum = true;
      }
      s.impl = pd->impl_info_str();
      s.conv = dnnl::convolution_forward(*pd);
      src_desc = pd->src_desc();
      // Weights from the plain OIHW copy into the primitive's layout (Winograd's transformed one too).
      memory plain_w({w_dims, Type::f32, Tag::oihw}, engine, L.weight.data_ptr<float>());
      s.weights = memory(pd->weights_desc(), engine);
      dnnl::reorder(plain_w, s.weights).execute(stream, plain_w, s.weights);
      stream.wait();  // plain_w wraps the tensor only for this reorder
      s.bias = memory(pd->bias_desc(), engine);
      std::memcpy(s.bias.get_data_handle(), L.bias.data_ptr<float>(), static_cast<std::size_t>(out_c) * sizeof(float));
      s.dst = memory(pd->dst_desc(), engine);
    } else {
      // A resize's sum always runs on its own: oneDNN 2.6 drops to a reference resampling with a
      // binary post-op, and that one gave wrong sums here (16-channel blocked layout, 16 and 32 channels).
      const dnnl::resampling_forward::desc d(dnnl::prop_kind::forward_inference, dnnl::algorithm::resampling_linear,
                                             conv_in.get_desc(), dstFor(false));
      const dnnl::resampling_forward::primitive_desc rpd(d, attrFor(false), engine);
      s.impl = rpd.impl_info_str();
      s.resize = dnnl::resampling_forward(rpd);
      src_desc = rpd.src_desc();
      s.dst = memory(rpd.dst_desc(), engine);
    }
    if (separate_sum) {
      s.pre_sum = s.dst;
      const dnnl::binary::desc bd(dnnl::algorithm::binary_add, s.pre_sum.get_desc(), s.addend.get_desc(),
                                  s.addend.get_desc());
      s.sum = dnnl::binary(dnnl::binary::primitive_desc(bd, engine));
      s.dst = memory(s.addend.get_desc(), engine);
    }
    if (src_desc != conv_in.get_desc()) {
      s.src = memory(src_desc, engine);
      s.src_reorder = dnnl::reorder(conv_in, s.src);
    } else {
      s.src = conv_in;
    }

    if (L.pool2) {
      const memory::dims pooled_dims{out_dims[0], out_dims[1], out_dims[2] / 2, out_dims[3] / 2};
      const int64_t pad_b = (pooled_dims[2] - 1) * 2 + 2 - out_dims[2],
                    pad_r = (pooled_dims[3] - 1) * 2 + 2 - out_dims[3];
      const dnnl::pooling_forward::desc pool_d(dnnl::prop_kind::forward_inference, dnnl::algorithm::pooling_max,
                                               s.dst.get_desc(), any(pooled_dims), {2, 2}, {2, 2}, {0, 0},
                                               {pad_b, pad_r});
      const dnnl::pooling_forward::primitive_desc pool_pd(pool_d, engine);
      s.pool = dnnl::pooling_forward(pool_pd);
      s.pooled = memory(pool_pd.dst_desc(), engine);
    }
    step_of[i] = static_cast<int>(steps.size());
    steps.push_back(std::move(s));
  }
  stream.wait();
  shape = dims;
  outputs = wanted;
  input_nhwc = nhwc_input;
}

OneDnnConvNet::OneDnnConvNet(std::vector<ConvNetLayer> layers, Layout layout) : impl_(std::make_unique<Impl>()) {
  impl_->layout = layout;
  std::vector<int64_t> channels;
  const auto earlier = [&](int ref, std::size_t i, bool image_ok) {
    return ref < static_cast<int>(i) && ref >= (image_ok ? -1 : 0);
  };
  for (std::size_t i = 0; i < layers.size(); ++i) {
    auto& L = layers[i];
    if (!earlier(L.input, i, true))
      throw InputError(fmt::format("conv net layer {}: input {} is not an earlier layer", i, L.input),
                       {"", 0, "input"});
    if (L.add != -1 && !earlier(L.add, i, false))
      throw InputError(fmt::format("conv net layer {}: add {} is not an earlier layer", i, L.add), {"", 0, "add"});
    if (L.relu && L.sigmoid)
      throw InputError(fmt::format("conv net layer {}: relu and sigmoid both set", i), {"", 0, "sigmoid"});
    if (L.op == ConvNetLayer::Op::Resize) {
      if (L.input < 0 || !earlier(L.size_of, i, false))
        throw InputError(fmt::format("conv net layer {}: a resize needs an earlier input and size_of layer", i),
                         {"", 0, "size_of"});
      channels.push_back(channels[static_cast<std::size_t>(L.input)]);
      continue;
    }
    if (!L.weight.defined() || L.weight.dim() != 4 || L.weight.size(2) != L.weight.size(3) ||
        (L.padding < 0 && L.weight.size(2) % 2 != 1))
      throw InputError(fmt::format("conv net layer {}: weight must be [out, in, k, k], k odd unless padding is set", i),
                       {"", 0, "weight"});
    if (!L.bias.defined() || L.bias.dim() != 1 || L.bias.size(0) != L.weight.size(0))
      throw InputError(fmt::format("conv net layer {}: bias must be [out]", i), {"", 0, "bias"});
    if (L.stride < 1 || L.input_avg_pool < 1)
      throw InputError(fmt::format("conv net layer {}: stride and input_avg_pool must be >= 1", i), {"", 0, "stride"});
    if (L.input < 0 && L.weight.size(1) != layers.front().weight.size(1))
      throw InputError(fmt::format("conv net layer {}: {} input channels, the image has {}", i, L.weight.size(1),
                                   layers.front().weight.size(1)),
                       {"", 0, "weight"});
    if (L.input >= 0 && channels[static_cast<std::size_t>(L.input)] != L.weight.size(1))
      throw InputError(fmt::format("conv net layer {}: {} input channels, layer {} gives {}", i, L.weight.size(1),
                                   L.input, channels[static_cast<std::size_t>(L.input)]),
                       {"", 0, "weight"});
    L.weight = L.weight.to(torch::kCPU, torch::kFloat).contiguous();
    L.bias = L.bias.to(torch::kCPU, torch::kFloat).contiguous();
    channels.push_back(L.weight.size(0));
  }
  impl_->layers = std::move(layers);
}

OneDnnConvNet::~OneDnnConvNet() = default;

std::vector<torch::Tensor> OneDnnConvNet::run(const torch::Tensor& images, const std::vector<int>& outputs) {
  auto& m = *impl_;
  if (m.layers.empty()) throw InputError("conv net has no layers", {"", 0, "layers"});
  const int64_t in_c = m.layers.front().weight.size(1);  // the first layer is a conv of the image
  if (!images.defined() || images.dim() != 4 || images.size(1) != in_c)
    throw InputError(fmt::format("conv net expects images [B, {}, H, W]", in_c), {"", 0, "image"});
  for (int o : outputs)
    if (o < 0 || o >= static_cast<int>(m.layers.size()))
      throw InputError(fmt::format("conv net has no layer {}", o), {"", 0, "outputs"});
  // Channels-last images are read as they are (no copy).
  const torch::Tensor cpu = images.to(torch::kCPU, torch::kFloat);
  const bool nhwc_input = !cpu.is_contiguous() && cpu.is_contiguous(torch::MemoryFormat::ChannelsLast);
  const torch::Tensor x = nhwc_input ? cpu : cpu.contiguous();
  const std::vector<int64_t> dims(x.sizes().begin(), x.sizes().end());
  if (dims != m.shape || outputs != m.outputs || nhwc_input != m.input_nhwc) m.plan(dims, outputs, nhwc_input);

  m.input.set_data_handle(x.data_ptr<float>());
  for (auto& s : m.steps) {
    if (s.in_pool) s.in_pool->execute(m.stream, {{DNNL_ARG_SRC, s.producer}, {DNNL_ARG_DST, s.in_pooled}});
    if (s.src_reorder) s.src_reorder->execute(m.stream, s.in_pool ? s.in_pooled : s.producer, s.src);
    std::unordered_map<int, memory> args{{DNNL_ARG_SRC, s.src}, {DNNL_ARG_DST, s.sum ? s.pre_sum : s.dst}};
    if (s.addend_arg) args.emplace(s.addend_arg, s.addend);
    if (s.conv) {
      args.emplace(DNNL_ARG_WEIGHTS, s.weights);
      args.emplace(DNNL_ARG_BIAS, s.bias);
      s.conv->execute(m.stream, args);
    } else {
      s.resize->execute(m.stream, args);
    }
    if (s.sum)
      s.sum->execute(m.stream, {{DNNL_ARG_SRC_0, s.pre_sum}, {DNNL_ARG_SRC_1, s.addend}, {DNNL_ARG_DST, s.dst}});
    if (s.pool) s.pool->execute(m.stream, {{DNNL_ARG_SRC, s.dst}, {DNNL_ARG_DST, s.pooled}});
  }
  std::vector<torch::Tensor> result;
  result.reserve(outputs.size());
  for (int o : outputs) {
    memory src = m.steps[static_cast<std::size_t>(m.step_of[static_cast<std::size_t>(o)])].out();
    const memory::dims d = src.get_desc().dims();
    const bool nhwc = m.layout == OneDnnConvNet::Layout::ChannelsLast;
    torch::Tensor t =
        torch::empty({d[0], d[1], d[2], d[3]},
                     torch::TensorOptions(torch::kFloat)
                         .memory_format(nhwc ? torch::MemoryFormat::ChannelsLast : torch::MemoryFormat::Contiguous));
    memory plain({d, Type::f32, nhwc ? Tag::nhwc : Tag::nchw}, m.engine, t.data_ptr<float>());
    dnnl::reorder(src, plain).execute(m.stream, src, plain);
    result.push_back(std::move(t));
  }
  m.stream.wait();
  return result;
}

std::string OneDnnConvNet::implementation(int layer) const {
  const auto& m = *impl_;
  if (layer < 0 || layer >= static_cast<int>(m.step_of.size()) || m.step_of[static_cast<std::size_t>(layer)] < 0)
    return "";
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

OneDnnConvNet::OneDnnConvNet(std::vector<ConvNetLayer>, Layout) {
  throw InputError("this build has no oneDNN (install libdnnl-dev and reconfigure)", {"", 0, "onednn"});
}
OneDnnConvNet::~OneDnnConvNet() = default;
std::vector<torch::Tensor> OneDnnConvNet::run(const torch::Tensor&, const std::vector<int>&) { return {}; }
std::string OneDnnConvNet::implementation(int) const { return ""; }

#endif

}  // namespace dlvins::dnn
