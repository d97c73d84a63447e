#include "matcher/coarse_transformer.h"

#include <cmath>

namespace cgmatch {
namespace F = torch::nn::functional;

torch::Tensor ApplyRope(const torch::Tensor& t, const std::array<double, 4>& npe) {
  const int64_t h = t.size(1), w = t.size(2), c = t.size(3);
  const auto f32 = t.options().dtype(torch::kFloat32);
  // fp32 arithmetic as the reference: multiply by npe[0], then divide by npe[2].
  const torch::Tensor y = torch::arange(1, h + 1, f32).mul(static_cast<float>(npe[0])).div(static_cast<float>(npe[2]));
  const torch::Tensor x = torch::arange(1, w + 1, f32).mul(static_cast<float>(npe[1])).div(static_cast<float>(npe[3]));
  const int64_t quarter = c / 4;
  const torch::Tensor freq = torch::exp(torch::arange(0, quarter, f32) * static_cast<float>(-std::log(10000.0) / quarter));
  // Pair p uses the row for even p and the column for odd p, at frequency p / 2.
  const torch::Tensor ay = y.view({h, 1, 1}) * freq.view({1, 1, quarter});  // [h, 1, q]
  const torch::Tensor ax = x.view({1, w, 1}) * freq.view({1, 1, quarter});  // [1, w, q]
  const torch::Tensor angle =
      torch::stack({ay.expand({h, w, quarter}), ax.expand({h, w, quarter})}, -1).reshape({h, w, 2 * quarter});
  // The reference stores its tables in fp16 (ropefp16=True); round the same way.
  const torch::Tensor sin = torch::sin(angle).to(torch::kHalf).to(torch::kFloat32).repeat_interleave(2, -1);
  const torch::Tensor cos = torch::cos(angle).to(torch::kHalf).to(torch::kFloat32).repeat_interleave(2, -1);
  const torch::Tensor pairs = t.unflatten(-1, {c / 2, 2});
  const torch::Tensor rotated = torch::stack({-pairs.select(-1, 1), pairs.select(-1, 0)}, -1).flatten(-2);
  return t * cos.unsqueeze(0) + rotated * sin.unsqueeze(0);
}

torch::Tensor GuidedAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                              const torch::Tensor& query_scale, const torch::Tensor& value_scale) {
  const double d = static_cast<double>(q.size(3));
  // (Q ⊙ τ) Kᵀ: scaling a query token scales its row of logits, a per-query temperature.
  const torch::Tensor qs = query_scale.defined() ? q * query_scale.unsqueeze(-1).unsqueeze(-1) : q;
  const torch::Tensor vs = value_scale.defined() ? v * value_scale.unsqueeze(-1).unsqueeze(-1) : v;
  // Batched over (n, h) as plain matmuls (einsum's generic path costs more on these small sizes).
  const torch::Tensor logits = torch::matmul(qs.permute({0, 2, 1, 3}), k.permute({0, 2, 3, 1})) / std::sqrt(d);
  return torch::matmul(torch::softmax(logits, -1), vs.permute({0, 2, 1, 3})).permute({0, 2, 1, 3});
}

AttentionLayerImpl::AttentionLayerImpl(int d_model, const CoarseConfig& coarse, const ConfidenceConfig& confidence,
                                       bool self_layer)
    : d_model_(d_model),
      nhead_(coarse.nhead),
      agg0_(coarse.agg_size0),
      agg1_(coarse.agg_size1),
      self_(self_layer),
      rope_(coarse.rope && self_layer),
      npe_(coarse.npe),
      mode_(confidence.mode) {
  aggregate = register_module("aggregate", torch::nn::Conv2d(torch::nn::Conv2dOptions(d_model, d_model, agg0_)
                                                                 .stride(agg0_)
                                                                 .groups(d_model)
                                                                 .bias(false)));
  max_pool = register_module("max_pool", torch::nn::MaxPool2d(torch::nn::MaxPool2dOptions(agg1_).stride(agg1_)));
  auto linear = [](int in, int out) { return torch::nn::Linear(torch::nn::LinearOptions(in, out).bias(false)); };
  q_proj = register_module("q_proj", linear(d_model, d_model));
  k_proj = register_module("k_proj", linear(d_model, d_model));
  v_proj = register_module("v_proj", linear(d_model, d_model));
  merge = register_module("merge", linear(d_model, d_model));
  mlp = register_module("mlp", torch::nn::Sequential(linear(2 * d_model, 2 * d_model),
                                                     torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.01)),
                                                     linear(2 * d_model, d_model)));
  norm1 = register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d_model})));
  norm2 = register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d_model})));
  if (mode_ == AttentionMode::kBias || mode_ == AttentionMode::kCga) {
    cga_eta = register_parameter("cga_eta", torch::full({1}, confidence.eta_init));
  }
}

// The depthwise agg0 x agg0 stride-agg0 conv as one broadcast product and sum over the
// (non-overlapping) windows: the same arithmetic as the conv without its per-call overhead.
torch::Tensor AttentionLayerImpl::Aggregate(const torch::Tensor& x) {
  const int64_t n = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3), a = agg0_;
  if (h % a != 0 || w % a != 0) return aggregate->forward(x);
  const torch::Tensor windows = x.reshape({n, c, h / a, a, w / a, a});
  return (windows * aggregate->weight.view({1, c, 1, a, 1, a})).sum({3, 5});
}

torch::Tensor AttentionLayerImpl::MaxPool(const torch::Tensor& x) {
  const int64_t n = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3), a = agg1_;
  if (h % a != 0 || w % a != 0) return max_pool->forward(x);
  return x.reshape({n, c, h / a, a, w / a, a}).amax({3, 5});
}

torch::Tensor AttentionLayerImpl::Alpha() const {
  return cga_eta.defined() ? torch::exp(cga_eta) : torch::zeros({1}, q_proj->weight.options());
}

torch::Tensor AttentionLayerImpl::forward(const torch::Tensor& x, const torch::Tensor& source, const torch::Tensor& w_x,
                                          const torch::Tensor& w_source) {
  const int64_t n = x.size(0);
  torch::Tensor query = norm1->forward(Aggregate(x).permute({0, 2, 3, 1}));   // [N, h, w, C]
  torch::Tensor kv = norm1->forward(MaxPool(source).permute({0, 2, 3, 1}));   // [N, hs, ws, C]
  torch::Tensor q = q_proj->forward(query), k = k_proj->forward(kv), v = v_proj->forward(kv);
  if (rope_) {
    q = ApplyRope(q, npe_);
    k = ApplyRope(k, npe_);
  }
  const int64_t hq = q.size(1), wq = q.size(2), d = d_model_ / nhead_;
  q = q.reshape({n, -1, nhead_, d});
  k = k.reshape({n, -1, nhead_, d});
  v = v.reshape({n, -1, nhead_, d});
  const bool bias = mode_ == AttentionMode::kBias || mode_ == AttentionMode::kCga;
  const bool value = mode_ == AttentionMode::kValue || mode_ == AttentionMode::kCga;
  torch::Tensor query_scale, value_scale;
  if (bias && w_x.defined()) {
    const torch::Tensor w1 = F::max_pool2d(w_x, F::MaxPool2dFuncOptions(agg0_).stride(agg0_)).reshape({n, -1});
    query_scale = 1 + torch::exp(cga_eta) * w1;
  }
  if (value && w_source.defined()) value_scale = max_pool->forward(w_source).reshape({n, -1});
  const torch::Tensor message = GuidedAttention(q, k, v, query_scale, value_scale);
  const torch::Tensor m = merge->forward(message.reshape({n, -1, d_model_}));  // [N, Lq, C]
  // mlp[0] acts on cat(x, up(m)) as W_x x + W_m up(m). W_m is per token and the bilinear
  // upsampling is a convex combination of tokens per channel, so W_m up(m) = up(W_m m): that
  // half of the widest matmul runs on the agg0² times fewer aggregated tokens.
  const torch::Tensor& w_in = mlp[0]->as<torch::nn::LinearImpl>()->weight;  // [2C, 2C]
  const int64_t c = d_model_;
  torch::Tensor hm = torch::matmul(m, w_in.slice(1, c, 2 * c).t());  // [N, Lq, 2C]
  // [N, hq, wq, 2C] viewed as NCHW in channels-last layout: the upsampling keeps that layout,
  // so permuting back to tokens costs no copy.
  hm = hm.reshape({n, hq, wq, 2 * c}).permute({0, 3, 1, 2});
  if (agg0_ != 1) {
    hm = F::interpolate(hm, F::InterpolateFuncOptions()
                                .scale_factor(std::vector<double>{static_cast<double>(agg0_), static_cast<double>(agg0_)})
                                .mode(torch::kBilinear)
                                .align_corners(false));
  }
  const torch::Tensor hx = torch::matmul(x.permute({0, 2, 3, 1}), w_in.slice(1, 0, c).t());  // [N, H, W, 2C]
  torch::Tensor z = mlp[1]->as<torch::nn::LeakyReLUImpl>()->forward(hx + hm.permute({0, 2, 3, 1}));
  z = mlp[2]->as<torch::nn::LinearImpl>()->forward(z);
  z = norm2->forward(z).permute({0, 3, 1, 2});
  return x + z;
}

CoarseTransformerImpl::CoarseTransformerImpl(int d_model, const CoarseConfig& coarse, const ConfidenceConfig& confidence) {
  layers = register_module("layers", torch::nn::ModuleList());
  for (int i = 0; i < coarse.num_layer_pairs; ++i) {
    for (bool self_layer : {true, false}) {
      layers->push_back(AttentionLayer(d_model, coarse, confidence, self_layer));
      is_self_.push_back(self_layer);
    }
  }
}

std::pair<torch::Tensor, torch::Tensor> CoarseTransformerImpl::forward(torch::Tensor feat0, torch::Tensor feat1,
                                                                       const torch::Tensor& w0, const torch::Tensor& w1) {
  for (size_t i = 0; i < layers->size(); ++i) {
    auto layer = layers->ptr<AttentionLayerImpl>(i);
    if (is_self_[i]) {
      feat0 = layer->forward(feat0, feat0, w0, w0);
      feat1 = layer->forward(feat1, feat1, w1, w1);
    } else {
      feat0 = layer->forward(feat0, feat1, w0, w1);
      feat1 = layer->forward(feat1, feat0, w1, w0);
    }
  }
  return {feat0, feat1};
}

std::vector<torch::Tensor> CoarseTransformerImpl::Alphas() const {
  std::vector<torch::Tensor> alphas;
  for (size_t i = 0; i < layers->size(); ++i) alphas.push_back(layers->ptr<AttentionLayerImpl>(i)->Alpha());
  return alphas;
}

}  // namespace cgmatch
