// ELoFTR's coarse transformer with confidence-guided attention (docs/method.md §3): aggregated
// self/cross attention (depthwise-conv queries, max-pooled keys/values), 2-D RoPE in the
// self layers, merge + MLP + norms, and per layer η with α = exp(η) for the query bias.
#pragma once

#include <torch/torch.h>

#include "matcher/config.h"

namespace cgmatch {

// Rotary position encoding on an aggregated h x w grid, with the reference's fp16 tables.
// t: [N, h, w, C]. Positions are 1-based and scaled by npe (docs/eloftr_spec.md §4.1).
torch::Tensor ApplyRope(const torch::Tensor& t, const std::array<double, 4>& npe);

// Multi-head attention with the confidence guidance of docs/method.md §3. q: [N, L, H, D],
// k, v: [N, S, H, D]; query_scale [N, L] is 1 + α W1 (the per-query temperature τ_i),
// value_scale [N, S] is W2; undefined tensors mean no guidance (plain ELoFTR).
torch::Tensor GuidedAttention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                              const torch::Tensor& query_scale, const torch::Tensor& value_scale);

// Per-token confidences pooled to the attention grids (nullopt-like undefined tensors
// when the mode does not use them).
struct TokenConfidence {
  torch::Tensor query;  // [N, Lq] W1, pooled by max-pooling to the query grid.
  torch::Tensor key;    // [N, Lk] W2, pooled to the key/value grid.
};

class AttentionLayerImpl : public torch::nn::Module {
 public:
  AttentionLayerImpl(int d_model, const CoarseConfig& coarse, const ConfidenceConfig& confidence, bool self_layer);
  // x: [N, C, H, W] (updated), source: [N, C, Hs, Ws]; w_x / w_source: [N, 1, H, W] maps
  // (undefined for plain ELoFTR).
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& source, const torch::Tensor& w_x,
                        const torch::Tensor& w_source);
  // α = exp(η); 0 when the query bias is off.
  torch::Tensor Alpha() const;

 private:
  torch::Tensor Aggregate(const torch::Tensor& x);  // Depthwise conv, agg0 x agg0, stride agg0.
  torch::Tensor MaxPool(const torch::Tensor& x);    // agg1 x agg1 max-pooling, stride agg1.
  int d_model_, nhead_, agg0_, agg1_;
  bool self_, rope_;
  std::array<double, 4> npe_;
  AttentionMode mode_;
  torch::nn::Conv2d aggregate{nullptr};
  torch::nn::MaxPool2d max_pool{nullptr};
  torch::nn::Linear q_proj{nullptr}, k_proj{nullptr}, v_proj{nullptr}, merge{nullptr};
  torch::nn::Sequential mlp{nullptr};
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::Tensor cga_eta;
};
TORCH_MODULE(AttentionLayer);

class CoarseTransformerImpl : public torch::nn::Module {
 public:
  CoarseTransformerImpl(int d_model, const CoarseConfig& coarse, const ConfidenceConfig& confidence);
  // Sequential updates as the reference: in a cross layer feat1 attends to the updated feat0.
  std::pair<torch::Tensor, torch::Tensor> forward(torch::Tensor feat0, torch::Tensor feat1, const torch::Tensor& w0,
                                                  const torch::Tensor& w1);
  std::vector<torch::Tensor> Alphas() const;

 private:
  torch::nn::ModuleList layers{nullptr};
  std::vector<bool> is_self_;
};
TORCH_MODULE(CoarseTransformer);

}  // namespace cgmatch
