#include "matcher/onednn_conv.h"

#include <algorithm>
#include <tuple>

namespace cgmatch {
namespace {

using dnnl::memory;

dnnl::engine& Engine() {
  static dnnl::engine engine(dnnl::engine::kind::cpu, 0);
  return engine;
}

memory::desc Plain(const memory::dims& dims, memory::format_tag tag) {
  return memory::desc(dims, memory::data_type::f32, tag);
}

memory::desc Any(const memory::dims& dims) { return Plain(dims, memory::format_tag::any); }

// A buffer for `desc` from libtorch's allocator (which the rest of the pipeline's tensors come
// from, so that freed maps are reused by the next ones), owned by the returned tensor.
std::pair<memory, torch::Tensor> Allocate(const memory::desc& desc) {
  torch::Tensor owner = torch::empty({static_cast<int64_t>(std::max<size_t>(desc.get_size(), 1))}, torch::kUInt8);
  return {memory(desc, Engine(), owner.data_ptr()), owner};
}

}  // namespace

OnednnMap WrapDense(const torch::Tensor& dense) {
  TORCH_CHECK(dense.dim() == 4 && dense.is_cpu() && dense.scalar_type() == torch::kFloat32,
              "oneDNN convolution: a float [N, C, H, W] CPU tensor is needed");
  torch::Tensor t = dense.contiguous();
  const memory::dims dims(t.sizes().begin(), t.sizes().end());
  return {memory(Plain(dims, memory::format_tag::nchw), Engine(), t.data_ptr<float>()), t};
}

torch::Tensor ToDense(const OnednnMap& map) {
  const memory::dims dims = map.memory.get_desc().dims();
  torch::Tensor out = torch::empty(std::vector<int64_t>(dims.begin(), dims.end()), torch::kFloat32);
  memory dst(Plain(dims, memory::format_tag::nchw), Engine(), out.data_ptr<float>());
  dnnl::stream stream(Engine());
  memory src = map.memory;
  dnnl::reorder(src, dst).execute(stream, src, dst);
  stream.wait();
  return out;
}

struct OnednnConv3x3::Plan {
  dnnl::convolution_forward::primitive_desc pd;
  dnnl::convolution_forward conv;
  OnednnMap weights;
  memory bias;
  std::optional<dnnl::eltwise_forward> activation;  // When the convolution could not fuse it.
};

OnednnMap OnednnConv3x3::ReorderWeights(const memory::desc& desc) const {
  dnnl::stream stream(Engine());
  memory dense(Plain({out_, in_, 3, 3}, memory::format_tag::oihw), Engine(), weight_.data_ptr<float>());
  auto [weights, owner] = Allocate(desc);
  dnnl::reorder(dense, weights).execute(stream, dense, weights);
  stream.wait();
  return {weights, owner};
}

OnednnConv3x3::OnednnConv3x3(const torch::Tensor& weight, const torch::Tensor& bias, int stride,
                             std::optional<float> negative_slope)
    : out_(weight.size(0)),
      in_(weight.size(1)),
      stride_(stride),
      negative_slope_(negative_slope),
      weight_(weight.detach().to(torch::kFloat32).contiguous()),
      bias_(bias.detach().to(torch::kFloat32).contiguous()) {
  TORCH_CHECK(weight.dim() == 4 && weight.size(2) == 3 && weight.size(3) == 3 && bias.numel() == out_,
              "oneDNN convolution: a [K, C, 3, 3] weight and a [K] bias are needed");
}

const OnednnConv3x3::Plan& OnednnConv3x3::PlanFor(const memory::dims& src_dims) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = plans_.find(src_dims);
  if (it != plans_.end()) return *it->second;
  const int64_t n = src_dims[0], h = src_dims[2], w = src_dims[3];
  const memory::dims wei_dims{out_, in_, 3, 3}, bias_dims{out_};
  const memory::dims dst_dims{n, out_, (h - 1) / stride_ + 1, (w - 1) / stride_ + 1};
  auto make = [&](dnnl::algorithm algorithm, bool fused_activation) {
    dnnl::primitive_attr attr;
    // The scratchpad is allocated per call and freed after it (oneDNN's default keeps a global
    // one at the largest size any convolution needed, for the life of the process).
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    if (negative_slope_ && fused_activation) {
      dnnl::post_ops ops;
      ops.append_eltwise(1.f, dnnl::algorithm::eltwise_relu, *negative_slope_, 0.f);
      attr.set_post_ops(ops);
    }
    const dnnl::convolution_forward::desc desc(dnnl::prop_kind::forward_inference, algorithm, Any(src_dims),
                                               Any(wei_dims), Plain(bias_dims, memory::format_tag::x),
                                               Any(dst_dims), {stride_, stride_}, {1, 1}, {1, 1});
    return dnnl::convolution_forward::primitive_desc(desc, attr, Engine());
  };
  std::optional<dnnl::convolution_forward::primitive_desc> pd;
  bool separate_activation = false;
  if (stride_ == 1 && ChosenWinograd() != WinogradChoice::kNone) {
    // oneDNN's Winograd fuses ReLU but not a leaky one: that then runs after it, in place.
    for (const bool fused : {true, false}) {
      if (pd || (!fused && (!negative_slope_ || *negative_slope_ == 0.f))) continue;
      try {
        pd = make(dnnl::algorithm::convolution_winograd, fused);
        separate_activation = !fused;
      } catch (const dnnl::error&) {
        // Not offered for this ISA, shape or activation: the direct kernels below.
      }
    }
  }
  if (!pd) pd = make(dnnl::algorithm::convolution_direct, true);
  auto plan = std::make_shared<Plan>();
  plan->pd = *pd;
  plan->conv = dnnl::convolution_forward(plan->pd);
  if (separate_activation) {
    const dnnl::eltwise_forward::desc desc(dnnl::prop_kind::forward_inference, dnnl::algorithm::eltwise_relu,
                                           plan->pd.dst_desc(), *negative_slope_, 0.f);
    plan->activation = dnnl::eltwise_forward(dnnl::eltwise_forward::primitive_desc(desc, Engine()));
  }
  dnnl::stream stream(Engine());
  // Kept once per layout, shared by the plans that use it (the FPN's strips have several
  // heights and one layout). Winograd's are 4x the dense weights (6x6 tiles of the 3x3 kernels);
  // transforming them on every call instead costs more than Winograd saves.
  for (const OnednnMap& m : weights_) {
    if (m.memory.get_desc() == plan->pd.weights_desc()) plan->weights = m;
  }
  if (!plan->weights.memory) {
    plan->weights = ReorderWeights(plan->pd.weights_desc());
    weights_.push_back(plan->weights);
  }
  plan->bias = memory(Plain(bias_dims, memory::format_tag::x), Engine(), bias_.data_ptr<float>());
  return *plans_.emplace(src_dims, std::move(plan)).first->second;
}

OnednnMap OnednnConv3x3::Forward(const OnednnMap& x) const {
  const memory::desc x_desc = x.memory.get_desc();
  TORCH_CHECK(x_desc.dims().size() == 4 && x_desc.dims()[1] == in_, "oneDNN convolution: expected ", in_,
              " input channels");
  const Plan& plan = PlanFor(x_desc.dims());
  dnnl::stream stream(Engine());
  OnednnMap src = x;
  if (plan.pd.src_desc() != x_desc) {
    std::tie(src.memory, src.owner) = Allocate(plan.pd.src_desc());
    memory from = x.memory;
    dnnl::reorder(from, src.memory).execute(stream, from, src.memory);
  }
  auto [dst, dst_owner] = Allocate(plan.pd.dst_desc());
  const auto [scratchpad, scratchpad_owner] = Allocate(plan.pd.scratchpad_desc());
  const memory& weights = plan.weights.memory;
  plan.conv.execute(stream, {{DNNL_ARG_SRC, src.memory},
                             {DNNL_ARG_WEIGHTS, weights},
                             {DNNL_ARG_BIAS, plan.bias},
                             {DNNL_ARG_DST, dst},
                             {DNNL_ARG_SCRATCHPAD, scratchpad}});
  if (plan.activation) plan.activation->execute(stream, {{DNNL_ARG_SRC, dst}, {DNNL_ARG_DST, dst}});
  stream.wait();
  return {dst, dst_owner};
}

std::string OnednnConv3x3::Implementation(const memory::dims& src_dims) const {
  return PlanFor(src_dims).pd.impl_info_str();
}

}  // namespace cgmatch
