// Parity with the official ELoFTR (full config, 640x480, CPU fp32): the reference tensors
// in ../shared/parity were produced by the official code with random, BN-calibrated
// weights (shared/parity/README.md).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <set>

#include "matcher/model.h"
#include "matcher/weights.h"

namespace cgmatch {
namespace {

std::string ParityDir() {
  const char* env = std::getenv("CGMATCH_SHARED_PARITY");
  return env ? env : CGMATCH_DEFAULT_SHARED_PARITY;
}

double MaxAbs(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

TEST(EloftrParity, ReproducesTheOfficialOutput) {
  const std::string dir = ParityDir();
  if (!std::filesystem::exists(dir + "/eloftr_full_random_weights.safetensors")) {
    GTEST_SKIP() << "parity tensors not found in " << dir << " (set CGMATCH_SHARED_PARITY)";
  }
  torch::NoGradGuard no_grad;
  MatcherConfig config = MatcherConfigByName("eloftr_full");
  config.coarse_matching.threshold = 0;  // The reference run's setting (meta.json: thr_used).
  config.coarse_matching.max_matches = 0;
  CgMatchModel model(config);
  const auto report = LoadWeights(*model, dir + "/eloftr_full_random_weights.safetensors");
  EXPECT_TRUE(report.kept_initial.empty());
  model->eval();
  model->Fuse();
  const SafetensorsFile ref = ReadSafetensors(dir + "/eloftr_full_640x480_reference.safetensors");
  auto R = [&](const std::string& name) { return ToTorch(ref.tensors.at(name)); };
  const ModelOutput out = model->forward(R("image0").view({1, 1, 480, 640}), R("image1").view({1, 1, 480, 640}));

  const torch::Tensor backbone = torch::cat({out.features0.coarse, out.features1.coarse}, 0);
  std::printf("parity: backbone |max| %.3g, max |d| %.3g; transformer max |d| %.3g / %.3g\n",
              R("backbone_feats_c").abs().max().item<double>(), MaxAbs(backbone, R("backbone_feats_c")),
              MaxAbs(out.feat_c0, R("feat_c0")), MaxAbs(out.feat_c1, R("feat_c1")));
  // Relative to the tensor's scale, not absolute: libtorch's kernels (oneDNN convolutions,
  // BLAS products) sum in an order that depends on the instruction set, so two x86-64 CPUs
  // give fp32 results that differ by a few ulps of the largest values per layer, compounded
  // over the layers. Measured against the reference (|max| 33.9 / 34.5 / 36.7): max |d| 0 /
  // 1.2e-5 / 1.2e-5 (backbone / transformer) with AVX-512 kernels, 3.5e-4 / 3.1e-4 / 3.7e-4
  // with AVX2 ones (ONEDNN_MAX_CPU_ISA=AVX2), the matches identical in both. 2e-5 of the
  // scale (6.8e-4 to 7.3e-4) holds both with a 2x margin.
  constexpr double kRelativeTolerance = 2e-5;
  auto expect_close = [&](const torch::Tensor& ours, const std::string& name) {
    const double scale = R(name).abs().max().item<double>();
    EXPECT_LE(MaxAbs(ours, R(name)), kRelativeTolerance * scale) << name << " (|max| " << scale << ")";
  };
  expect_close(backbone, "backbone_feats_c");
  expect_close(out.feat_c0, "feat_c0");
  expect_close(out.feat_c1, "feat_c1");

  // Same match set (near-ties at the MNN may flip a few: allow 1 %), and at the common
  // matches the same confidence and keypoints.
  const auto i_ref = R("i_ids"), j_ref = R("j_ids");
  std::map<std::pair<int64_t, int64_t>, int64_t> ref_index;
  for (int64_t k = 0; k < i_ref.size(0); ++k) ref_index[{i_ref[k].item<int64_t>(), j_ref[k].item<int64_t>()}] = k;
  const int64_t m = out.coarse.i_ids.size(0);
  int64_t common = 0;
  double conf_err = 0, kp0_err = 0, kp1_err = 0, s1_err = 0;
  const auto mconf = R("mconf"), k0 = R("mkpts0_f"), k1 = R("mkpts1_f"), s1 = R("mkpts1_stage1");
  for (int64_t k = 0; k < m; ++k) {
    const auto it = ref_index.find({out.coarse.i_ids[k].item<int64_t>(), out.coarse.j_ids[k].item<int64_t>()});
    if (it == ref_index.end()) continue;
    ++common;
    conf_err = std::max(conf_err, std::abs(out.coarse.mconf[k].item<double>() - mconf[it->second].item<double>()));
    kp0_err = std::max(kp0_err, MaxAbs(out.fine.mkpts0_f[k], k0[it->second]));
    s1_err = std::max(s1_err, MaxAbs(out.fine.mkpts1_stage1[k], s1[it->second]));
    kp1_err = std::max(kp1_err, MaxAbs(out.fine.mkpts1_f[k], k1[it->second]));
  }
  const int64_t total = i_ref.size(0);
  std::printf("parity: %lld reference matches, %lld ours, %lld common; max |dconf| %.2e, |dkp0| %.2e, |dkp1_stage1| %.2e, |dkp1| %.2e px\n",
              static_cast<long long>(total), static_cast<long long>(m), static_cast<long long>(common), conf_err,
              kp0_err, s1_err, kp1_err);
  EXPECT_GE(common, total - total / 100);
  EXPECT_LE(m - common, total / 100);
  EXPECT_LE(conf_err, 1e-4);
  EXPECT_LE(kp0_err, 1e-3);
  EXPECT_LE(kp1_err, 1e-3);
}

}  // namespace
}  // namespace cgmatch
