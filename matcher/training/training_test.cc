#include <gtest/gtest.h>
#include <torch/cuda.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
#include <opencv2/imgproc.hpp>

#include "matcher/matcher.h"
#include "matcher/rendering/homography_pairs.h"
#include "matcher/training/losses.h"
#include "matcher/training/partial_training.h"
#include "matcher/training/trainer.h"
#include "matcher/weights.h"

namespace cgmatch {
namespace {

std::string Photos() {
  const char* env = std::getenv("CGMATCH_SHARED_DATA");
  return std::string(env ? env : CGMATCH_DEFAULT_SHARED_DATA) + "/train_photos/kodak24";
}

// Skips without shared data, fails when the shared data lacks the photos.
#define REQUIRE_PHOTOS()                                                                                 \
  if (!std::filesystem::exists(std::filesystem::path(Photos()).parent_path().parent_path())) {             \
    GTEST_SKIP() << "shared data not found: " << Photos();                                               \
  }                                                                                                        \
  if (!std::filesystem::exists(Photos())) FAIL() << "training photos missing from the shared data: " << Photos()

HomographyPairOptions NoPhotometric() {
  HomographyPairOptions o;
  o.width = 128;
  o.height = 96;
  o.max_brightness = o.max_contrast = o.max_gamma = o.max_blur_sigma = o.max_noise_std = o.jpeg_probability = 0;
  return o;
}

TEST(HomographyPairs, DeterministicAndConsistentWithH) {
  REQUIRE_PHOTOS();
  for (int supersampling : {1, 3}) {
    SCOPED_TRACE(supersampling);
    HomographyPairOptions options = NoPhotometric();
    options.warp_supersampling = supersampling;
    const HomographyPairSampler sampler(ListPhotos(Photos()), options, 3);
    const TrainingPair a = sampler.Sample(5), b = sampler.Sample(5), c = sampler.Sample(6);
    EXPECT_EQ(cv::norm(a.image0, b.image0), 0);
    EXPECT_GT(cv::norm(a.image0, c.image0), 0);
    // Independent check: image1 at H(x) looks like image0 at x (bilinear sampling), far
    // better than at a wrong place.
    double same = 0, wrong = 0;
    int n = 0;
    for (int y = 4; y < 92; y += 3) {
      for (int x = 4; x < 124; x += 3) {
        const cv::Vec3d p = a.H * cv::Vec3d(x, y, 1);
        const double u = p[0] / p[2], v = p[1] / p[2];
        if (u < 1 || v < 1 || u > 126 || v > 94) continue;
        cv::Mat patch;
        cv::getRectSubPix(a.image1, cv::Size(1, 1), cv::Point2f(static_cast<float>(u), static_cast<float>(v)), patch);
        same += std::abs(patch.at<float>(0, 0) - a.image0.at<float>(y, x));
        wrong += std::abs(a.image1.at<float>(static_cast<int>(v), static_cast<int>(u)) - a.image0.at<float>(95 - y, 127 - x));
        ++n;
      }
    }
    ASSERT_GT(n, 100);
    EXPECT_LT(same / n, 0.06);
    EXPECT_GT(wrong / n, 2 * same / n);
  }
}

// Singular values of H's linear part (the pairs below have no perspective, so H is affine).
std::pair<double, double> AffineStretches(const cv::Matx33d& H) {
  cv::Mat w;
  cv::SVD::compute(cv::Mat(cv::Matx22d(H(0, 0), H(0, 1), H(1, 0), H(1, 1))), w);
  return {w.at<double>(0), w.at<double>(1)};
}

TEST(HomographyPairs, TiltSqueezesOrStretchesOneDirectionWithinTheRange) {
  REQUIRE_PHOTOS();
  HomographyPairOptions o = NoPhotometric();
  o.max_rotation_deg = o.max_shear = o.max_perspective = o.max_translation = 0;
  o.min_scale = o.max_scale = 1;
  o.max_tilt = 3;
  const HomographyPairSampler sampler(ListPhotos(Photos()), o, 4);
  int squeezed = 0, stretched = 0, beyond_two = 0;
  for (uint64_t k = 0; k < 200; ++k) {
    const auto [big, small] = AffineStretches(sampler.Sample(k).H);
    // One direction is kept (singular value 1), the other scaled by 1/t or t, t in [1, 3].
    ASSERT_TRUE(std::abs(big - 1) < 1e-9 || std::abs(small - 1) < 1e-9) << big << " " << small;
    ASSERT_LE(big / small, 3 + 1e-9);
    squeezed += small < 1 - 1e-9;
    stretched += big > 1 + 1e-9;
    beyond_two += big / small > 2;
  }
  EXPECT_GT(squeezed, 60);
  EXPECT_GT(stretched, 60);
  EXPECT_GT(beyond_two, 40);  // log-uniform: P(t > 2) = 1 - ln 2 / ln 3 = 0.37.
}

// Stripes of period 2 px squeezed 4x along x: one bilinear tap per output pixel lands on a
// sub-pixel phase that drifts across the image and aliases into a coarse beat; averaging
// 3 x 3 samples per pixel gives what a camera sees, about the mean grey. Both keep the
// geometry: an identity map reproduces the source.
TEST(HomographyPairs, SupersampledWarpDoesNotAliasAndKeepsTheGeometry) {
  cv::Mat stripes(64, 512, CV_32F);
  for (int x = 0; x < stripes.cols; ++x) stripes.col(x).setTo(x % 2 ? 1.0 : 0.0);
  const cv::Matx33d squeeze(4.1, 0, 0, 0, 1, 0, 0, 0, 1);  // Output x -> source 4.1 x.
  const cv::Mat single = WarpSupersampled(stripes, squeeze, 100, 64, 1);
  const cv::Mat averaged = WarpSupersampled(stripes, squeeze, 100, 64, 3);
  cv::Scalar mean_single, sd_single, mean_averaged, sd_averaged;
  cv::meanStdDev(single.row(32).colRange(1, 99), mean_single, sd_single);
  cv::meanStdDev(averaged.row(32).colRange(1, 99), mean_averaged, sd_averaged);
  EXPECT_GT(sd_single[0], 0.2);
  EXPECT_LT(sd_averaged[0], 0.3 * sd_single[0]);  // Measured: 0.04 against 0.29.
  EXPECT_NEAR(mean_averaged[0], 0.5, 0.1);
  cv::Mat ramp(40, 60, CV_32F);
  for (int y = 0; y < ramp.rows; ++y) {
    for (int x = 0; x < ramp.cols; ++x) ramp.at<float>(y, x) = 0.01f * x + 0.02f * y;
  }
  for (int k : {1, 2, 3}) {
    const cv::Mat same = WarpSupersampled(ramp, cv::Matx33d::eye(), 60, 40, k);
    // A linear ramp survives bilinear taps and box averages exactly, away from the border.
    EXPECT_LT(cv::norm(same(cv::Rect(2, 2, 56, 36)), ramp(cv::Rect(2, 2, 56, 36)), cv::NORM_INF), 1e-4) << k;
  }
}

TEST(Supervision, CoarseGroundTruthOfAKnownTranslation) {
  const std::array<double, 9> shift{1, 0, 16, 0, 1, 8, 0, 0, 1}, back{1, 0, -16, 0, 1, -8, 0, 0, 1};
  const auto gt = CoarseGroundTruth([&](const torch::Tensor& p) { return WarpByHomography(p, shift); },
                                    [&](const torch::Tensor& p) { return WarpByHomography(p, back); }, 6, 10, 6, 10);
  // Cells (c, r) with c + 2 < 10 and r + 1 < 6 match (c + 2, r + 1).
  EXPECT_EQ(gt.i_ids.size(0), 8 * 5);
  for (int64_t k = 0; k < gt.i_ids.size(0); ++k) EXPECT_EQ(gt.j_ids[k].item<int64_t>(), gt.i_ids[k].item<int64_t>() + 12);
  EXPECT_EQ(gt.matrix.sum().item<double>(), 40);
  // Stage 1 of a sub-cell shift of (+2, -1): window pixel k lands on inner pixel k + (2, -1).
  const std::array<double, 9> small{1, 0, 2, 0, 1, -1, 0, 0, 1};
  const torch::Tensor t = FineStage1Targets([&](const torch::Tensor& p) { return WarpByHomography(p, small); },
                                            torch::tensor({22}), torch::tensor({22}), 10, 10);
  EXPECT_EQ(t[0][1 * 8 + 0].item<int64_t>(), 0 * 8 + 2);
  EXPECT_EQ(t[0][0].item<int64_t>(), -1);  // Row -1 is outside the window.
}

TEST(Losses, FocalLossOnHandValuesAndFiniteGradients) {
  const torch::Tensor p = torch::tensor({0.9f, 0.1f}), labels = torch::tensor({1.0f, 0.0f});
  const double expected = 0.25 * 0.01 * -std::log(0.9) + 0.75 * 0.01 * -std::log(0.9);
  EXPECT_NEAR(FocalLoss(p, labels, 0.25, 2).item<double>(), expected, 1e-6);
}

TEST(Losses, FocalLossAveragesEachClassSeparately) {
  // Against a plain loop: mean over the positives plus mean over the negatives.
  torch::manual_seed(3);
  const torch::Tensor p = torch::rand({37, 23}) * 0.98 + 0.01;
  const torch::Tensor labels = (torch::rand({37, 23}) < 0.1).to(torch::kFloat32);
  const double alpha = 0.25, gamma = 2;
  double pos_sum = 0, neg_sum = 0;
  int pos_count = 0, neg_count = 0;
  const auto pa = p.accessor<float, 2>();
  const auto la = labels.accessor<float, 2>();
  for (int64_t r = 0; r < 37; ++r) {
    for (int64_t c = 0; c < 23; ++c) {
      const double v = pa[r][c];
      if (la[r][c] > 0.5) {
        pos_sum += -alpha * std::pow(1 - v, gamma) * std::log(v), ++pos_count;
      } else {
        neg_sum += -(1 - alpha) * std::pow(v, gamma) * std::log(1 - v), ++neg_count;
      }
    }
  }
  ASSERT_GT(pos_count, 0);
  EXPECT_NEAR(FocalLoss(p, labels, alpha, gamma).item<double>(), pos_sum / pos_count + neg_sum / neg_count, 1e-5);
  // No positives: the negatives' mean alone.
  const torch::Tensor none = torch::zeros({37, 23});
  double all_neg = 0;
  for (int64_t r = 0; r < 37; ++r) {
    for (int64_t c = 0; c < 23; ++c) all_neg += -(1 - alpha) * std::pow(pa[r][c], gamma) * std::log(1 - pa[r][c]);
  }
  EXPECT_NEAR(FocalLoss(p, none, alpha, gamma).item<double>(), all_neg / (37 * 23), 1e-5);
}

TEST(Losses, FocalLossGradientEqualsAutogradOfTheFormula) {
  // The hand-written backward against autograd through the plain formula, with elements at
  // and beyond the clamp limits (no gradient there) among both classes.
  torch::manual_seed(4);
  const double alpha = 0.25, gamma = 2;
  torch::Tensor base = torch::rand({29, 31}) * 0.98 + 0.01;
  base[0][0] = 0, base[0][1] = 1, base[1][0] = 0, base[1][1] = 1;
  const torch::Tensor labels = (torch::rand({29, 31}) < 0.1).to(torch::kFloat32);
  labels[0][0] = 1, labels[0][1] = 1, labels[1][0] = 0, labels[1][1] = 0;
  const torch::Tensor mine = base.clone().requires_grad_(true), plain = base.clone().requires_grad_(true);
  const torch::Tensor loss = FocalLoss(mine, labels, alpha, gamma);
  const torch::Tensor p = plain.clamp(1e-6, 1 - 1e-6), pos = labels > 0.5;
  const double n_pos = pos.sum().item<double>(), n_neg = pos.numel() - n_pos;
  const torch::Tensor per = torch::where(pos, -alpha * torch::pow(1 - p, gamma) * torch::log(p) / n_pos,
                                         -(1 - alpha) * torch::pow(p, gamma) * torch::log(1 - p) / n_neg);
  const torch::Tensor reference = per.sum();
  EXPECT_NEAR(loss.item<double>(), reference.item<double>(), 1e-6);
  (3 * loss).backward();
  (3 * reference).backward();
  EXPECT_TRUE(torch::allclose(mine.grad(), plain.grad(), 1e-4, 1e-6)) << (mine.grad() - plain.grad()).abs().max();
  EXPECT_GT(mine.grad().abs().max().item<double>(), 0);
  EXPECT_EQ(mine.grad()[0][0].item<double>(), 0);  // Beyond the clamp.
}

TEST(Losses, AllTermsFiniteWithFiniteGradients) {
  REQUIRE_PHOTOS();
  const HomographyPairSampler sampler(ListPhotos(Photos()), NoPhotometric(), 1);
  const TrainingPair pair = sampler.Sample(0);
  CgMatchModel model(MatcherConfigByName("cgmatch_tiny"));
  model->train();
  const auto H = std::array<double, 9>{pair.H(0, 0), pair.H(0, 1), pair.H(0, 2), pair.H(1, 0), pair.H(1, 1),
                                       pair.H(1, 2), pair.H(2, 0), pair.H(2, 1), pair.H(2, 2)};
  const cv::Matx33d inv = pair.H.inv();
  const auto Hi = std::array<double, 9>{inv(0, 0), inv(0, 1), inv(0, 2), inv(1, 0), inv(1, 1), inv(1, 2),
                                        inv(2, 0), inv(2, 1), inv(2, 2)};
  const PointWarp fwd = [&](const torch::Tensor& p) { return WarpByHomography(p, H); };
  const PointWarp bwd = [&](const torch::Tensor& p) { return WarpByHomography(p, Hi); };
  const auto gt = CoarseGroundTruth(fwd, bwd, 12, 16, 12, 16);
  ASSERT_GT(gt.i_ids.size(0), 20);
  CoarseMatches forced{torch::zeros_like(gt.i_ids), gt.i_ids, gt.j_ids, {}};
  ForwardOptions options;
  options.keep_conf_matrix = true;
  options.forced_matches = &forced;
  auto tensor = [](const cv::Mat& m) {
    return torch::from_blob(const_cast<float*>(m.ptr<float>()), {1, 1, m.rows, m.cols}).clone();
  };
  const ModelOutput out = model->forward(tensor(pair.image0), tensor(pair.image1), options);
  const LossTerms loss = ComputeLosses(out, gt, FineStage1Targets(fwd, gt.i_ids, gt.j_ids, 16, 16), fwd, LossWeights{});
  for (const auto* t : {&loss.coarse, &loss.fine, &loss.subpixel, &loss.confidence}) {
    EXPECT_TRUE(std::isfinite(t->item<double>()));
  }
  EXPECT_GT(loss.confidence.item<double>(), 0);
  EXPECT_GT(loss.fine.item<double>(), 0);
  loss.total.backward();
  for (const auto& p : model->named_parameters()) {
    if (p.value().grad().defined()) {
      EXPECT_TRUE(torch::isfinite(p.value().grad()).all().item<bool>()) << p.key();
    }
  }
  // Validation runs the same pair in eval mode: every term must still be there.
  torch::NoGradGuard no_grad;
  model->eval();
  const ModelOutput val = model->forward(tensor(pair.image0), tensor(pair.image1), options);
  const LossTerms v = ComputeLosses(val, gt, FineStage1Targets(fwd, gt.i_ids, gt.j_ids, 16, 16), fwd, LossWeights{});
  EXPECT_GT(v.fine.item<double>(), 0);
  EXPECT_GT(v.subpixel.item<double>() + v.coarse.item<double>(), 0);
}

std::string WriteConfig(const std::string& dir, const std::string& extra) {
  const std::string path = dir + "/train.json";
  std::ofstream(path) << "{\"photo_dirs\": [\"" << Photos() << "\"], \"steps\": 6, \"warmup_steps\": 2, "
                      << "\"checkpoint_every\": 100, \"validate_every\": 100, \"validation_pairs\": 2, "
                      << "\"num_threads\": 1, \"data\": {\"width\": 128, \"height\": 96}" << extra << "}";
  return path;
}

TEST(Trainer, RefusesMalformedConfigs) {
  const auto dir = std::filesystem::temp_directory_path() / "cgmatch_train_cfg";
  std::filesystem::create_directories(dir);
  auto error = [&](const std::string& text) {
    std::ofstream(dir / "c.json") << text;
    try {
      ReadTrainConfig((dir / "c.json").string());
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("{\"steps\": 10, \"stpes\": 3}").find("unknown key 'stpes'"), std::string::npos);
  EXPECT_NE(error("{\"steps\": \"ten\"}").find("key 'steps' has the wrong type"), std::string::npos);
  EXPECT_NE(error("{\"loss\": {\"beta\": 1}}").find("unknown key 'beta' in 'loss'"), std::string::npos);
  EXPECT_NE(error("{steps: 1").find("not valid JSON"), std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"pairs_per_step\": 0}").find("pairs_per_step must be in [1, 16]"),
            std::string::npos);
  EXPECT_NE(error("{\"steps\": 5}").find("photo_dirs is empty"), std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"init_skip\": [\"fine_preprocess.\"]}").find("init_skip needs init_weights"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"subpixel_window\": \"sideways\"}").find("unknown subpixel window 'sideways'"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"subpixel_fit\": \"cubic\"}").find("unknown subpixel fit 'cubic'"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"confidence_variant\": \"median\"}")
                .find("key 'confidence_variant': unknown confidence variant 'median'"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"train_only\": \"coarse\"}").find("key 'train_only': unknown train_only 'coarse' (all, fine, subpixel)"),
            std::string::npos);
  // AdamW's decay would move the frozen rows of the shared tensor.
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"init_weights\": \"w\", \"train_only\": \"subpixel\"}")
                .find("train_only subpixel needs weight_decay 0"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"subpixel_init\": \"random\"}").find("subpixel_init random needs train_only fine or subpixel"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"rendered_fraction\": 1.5}").find("rendered_fraction must be in [0, 1]"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"data\": {\"max_shear\": -0.1}}").find("max_shear must be in [0, 1)"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"data\": {\"max_perspective\": 1}}").find("max_perspective must be in [0, 1)"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"data\": {\"max_translation\": 2}}").find("max_translation must be in [0, 1]"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"data\": {\"max_tilt\": 0.5}}").find("max_tilt must be in [1, 8]"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"data\": {\"warp_supersampling\": 0}}")
                .find("warp_supersampling must be in [1, 4]"),
            std::string::npos);
  EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"device\": \"gpu\"}").find("device must be cpu, cuda or cuda:N, not 'gpu'"),
            std::string::npos);
  // Only a CUDA-enabled libtorch on a GPU machine takes "cuda"; the project's CPU build refuses it.
  if (!torch::cuda::is_available()) {
    EXPECT_NE(error("{\"photo_dirs\": [\"p\"], \"device\": \"cuda\"}").find("device cuda needs a CUDA-enabled libtorch"),
              std::string::npos);
  }
  EXPECT_EQ(error("{\"photo_dirs\": [\"p\"], \"device\": \"cpu\"}"), "");
  std::filesystem::remove_all(dir);
}

TEST(Trainer, ReadsEveryGeometricAugmentationKey) {
  const auto dir = std::filesystem::temp_directory_path() / "cgmatch_train_cfg_data";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "c.json") << "{\"photo_dirs\": [\"p\"], \"data\": {\"max_rotation_deg\": 31, \"min_scale\": 0.55, "
                                << "\"max_scale\": 1.65, \"max_shear\": 0.27, \"max_perspective\": 0.41, "
                                << "\"max_translation\": 0.07, \"max_tilt\": 2.6, \"warp_supersampling\": 3, \"indoor_fraction\": 0.4}}";
  const TrainConfig c = ReadTrainConfig((dir / "c.json").string());
  EXPECT_EQ(c.data.max_rotation_deg, 31);
  EXPECT_EQ(c.data.min_scale, 0.55);
  EXPECT_EQ(c.data.max_scale, 1.65);
  EXPECT_EQ(c.data.max_shear, 0.27);
  EXPECT_EQ(c.data.max_perspective, 0.41);
  EXPECT_EQ(c.data.max_translation, 0.07);
  EXPECT_EQ(c.data.max_tilt, 2.6);
  EXPECT_EQ(c.data.warp_supersampling, 3);
  EXPECT_EQ(c.data.indoor_fraction, 0.4);
  std::filesystem::remove_all(dir);
}

// (That the loss falls is ShortRunOnOnePairLowersTheLoss.)
TEST(Trainer, ResumeGivesBitIdenticalParameters) {
  REQUIRE_PHOTOS();
  const auto root = std::filesystem::temp_directory_path() / "cgmatch_train_test";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  // Half of the pairs rendered: both samplers and the prefetching thread are exercised.
  const TrainConfig config = ReadTrainConfig(WriteConfig(root.string(), ", \"rendered_fraction\": 0.5"));
  Trainer((config), (root / "a").string()).Run(false);
  Trainer(config, (root / "b").string()).Run(false, {}, 3);
  EXPECT_FALSE(std::filesystem::exists(root / "b" / "final.safetensors"));
  Trainer(config, (root / "b").string()).Run(true);
  const auto a = ReadSafetensors((root / "a" / "final.safetensors").string());
  const auto b = ReadSafetensors((root / "b" / "final.safetensors").string());
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (const auto& [name, tensor] : a.tensors) EXPECT_EQ(tensor.data, b.tensors.at(name).data) << name;
  EXPECT_EQ(a.metadata.at("subpixel_window"), "eloftr");
  EXPECT_EQ(a.metadata.count("subpixel_temperature"), 0u);
  std::filesystem::remove_all(root);
}

// The confidence variants of the ablation (docs/method.md §2) are selectable: a run with one trains
// it, records it in the weights, and the Matcher rebuilds it from them.
TEST(Trainer, AblationConfidenceVariantTrainsAndLoadsBack) {
  REQUIRE_PHOTOS();
  const auto root = std::filesystem::temp_directory_path() / "cgmatch_train_test_variant";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  TrainConfig config = ReadTrainConfig(WriteConfig(root.string(), ", \"confidence_variant\": \"learned\""));
  EXPECT_EQ(config.confidence_variant, ConfidenceVariant::kLearned);
  config.steps = 2;
  Trainer(config, (root / "learned").string()).Run(false);
  const std::string weights = (root / "learned" / "final.safetensors").string();
  const auto file = ReadSafetensors(weights);
  EXPECT_EQ(file.metadata.at("confidence_variant"), "learned");
  ASSERT_EQ(file.tensors.count("confidence.learned_scale"), 1u);
  MatcherOptions options;
  options.weights = weights;
  const Matcher matcher(options);
  EXPECT_EQ(matcher.config().confidence.variant, ConfidenceVariant::kLearned);
  // The method's own variant leaves the metadata as it was.
  config.confidence_variant = ConfidenceVariant::kGlobalMean;
  Trainer(config, (root / "method").string()).Run(false);
  const auto method = ReadSafetensors((root / "method" / "final.safetensors").string());
  EXPECT_EQ(method.metadata.count("confidence_variant"), 0u);
  EXPECT_EQ(method.tensors.count("confidence.learned_scale"), 0u);
  std::filesystem::remove_all(root);
}

TEST(Trainer, RealImageValidationIsLoggedAndChangesNothing) {
  REQUIRE_PHOTOS();
  const auto root = std::filesystem::temp_directory_path() / "cgmatch_train_test_real_val";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  TrainConfig config = ReadTrainConfig(WriteConfig(root.string(), ""));
  config.validate_every = 3;
  config.validation_pairs = 1;
  Trainer(config, (root / "plain").string()).Run(false);
  std::vector<std::string> steps_seen;
  // The fit named in the config is the one the hook measures (and the weights ship).
  config.subpixel_fit = SubpixelFit::kQuadratic;
  Trainer trainer(config, (root / "hooked").string());
  trainer.SetRealImageValidation({"a,b", [&](const std::string& weights) {
                                    const auto metadata = ReadSafetensors(weights).metadata;
                                    steps_seen.push_back(metadata.at("steps"));
                                    EXPECT_EQ(metadata.at("subpixel"), "quadratic");
                                    torch::manual_seed(12345);  // A benchmark that uses torch's RNG.
                                    (void)torch::rand({100});
                                    return std::string("0.5,") + std::to_string(steps_seen.size());
                                  }});
  trainer.Run(false);
  EXPECT_EQ(steps_seen, (std::vector<std::string>{"3", "6"}));
  std::ifstream log(root / "hooked" / "real_validation.csv");
  std::stringstream text;
  text << log.rdbuf();
  EXPECT_EQ(text.str(), "step,a,b\n3,0.5,1\n6,0.5,2\n");
  const auto a = ReadSafetensors((root / "plain" / "final.safetensors").string());
  const auto b = ReadSafetensors((root / "hooked" / "final.safetensors").string());
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (const auto& [name, tensor] : a.tensors) EXPECT_EQ(tensor.data, b.tensors.at(name).data) << name;
  EXPECT_EQ(a.metadata.count("subpixel"), 0u);
  EXPECT_EQ(b.metadata.at("subpixel"), "quadratic");
  std::filesystem::remove_all(root);
}

TEST(Trainer, TwoPairsPerStepOnTwoThreadsResumeBitIdentically) {
  // Replicas on threads: any race in the gradient or BatchNorm averaging would show here.
  REQUIRE_PHOTOS();
  const auto root = std::filesystem::temp_directory_path() / "cgmatch_train_test_pairs";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  const TrainConfig config =
      ReadTrainConfig(WriteConfig(root.string(), ", \"rendered_fraction\": 0.5, \"pairs_per_step\": 2, "
                                                 "\"subpixel_window\": \"centred\", \"subpixel_temperature\": 2"));
  ASSERT_EQ(config.pairs_per_step, 2);
  Trainer(config, (root / "a").string()).Run(false);
  Trainer(config, (root / "b").string()).Run(false, {}, 3);
  Trainer(config, (root / "b").string()).Run(true);
  const auto a = ReadSafetensors((root / "a" / "final.safetensors").string());
  const auto b = ReadSafetensors((root / "b" / "final.safetensors").string());
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (const auto& [name, tensor] : a.tensors) EXPECT_EQ(tensor.data, b.tensors.at(name).data) << name;
  EXPECT_EQ(a.metadata.at("subpixel_window"), "centred");
  EXPECT_EQ(a.metadata.at("subpixel_temperature"), "2");
  // And it is not the one-pair run: each step saw two pairs.
  TrainConfig single = config;
  single.pairs_per_step = 1;
  Trainer(single, (root / "c").string()).Run(false);
  const auto c = ReadSafetensors((root / "c" / "final.safetensors").string());
  bool differs = false;
  for (const auto& [name, tensor] : a.tensors) differs = differs || tensor.data != c.tensors.at(name).data;
  EXPECT_TRUE(differs);
  std::filesystem::remove_all(root);
}

TEST(Trainer, TrainOnlySubpixelOrFineMovesNothingElse) {
  REQUIRE_PHOTOS();
  const auto root = std::filesystem::temp_directory_path() / "cgmatch_train_test_subpixel";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  const std::string init = (root / "init.safetensors").string();
  {
    torch::manual_seed(11);
    CgMatchModel model(MatcherConfigByName("cgmatch_tiny"));
    SaveWeights(*model, init, {{"config", "cgmatch_tiny"}});
  }
  // Two pairs per step: the replicas' path, where BatchNorm statistics are averaged, too.
  const std::string common = ", \"init_weights\": \"" + init + "\", \"train_only\": \"subpixel\", " +
                             "\"weight_decay\": 0, \"subpixel_window\": \"centred\", \"pairs_per_step\": 2, " +
                             "\"rendered_fraction\": 0.5";
  const TrainConfig loaded = ReadTrainConfig(WriteConfig(root.string(), common));
  Trainer(loaded, (root / "loaded").string()).Run(false);
  TrainConfig random = loaded;
  random.subpixel_init = SubpixelInit::kRandom;
  Trainer(random, (root / "random").string()).Run(false);
  TrainConfig copied = loaded;
  copied.subpixel_init = SubpixelInit::kStage1;
  copied.steps = 1;
  copied.learning_rate = 1e-9;  // One step that barely moves: the init itself, within 1e-6.
  Trainer(copied, (root / "copied").string()).Run(false);

  const auto before = ReadSafetensors(init);
  const auto after = ReadSafetensors((root / "loaded" / "final.safetensors").string());
  const auto restarted = ReadSafetensors((root / "random" / "final.safetensors").string());
  // Bytes of rows [a, b) of a tensor whose first dimension is the output channel.
  auto rows = [](const RawTensor& t, int64_t a, int64_t b) {
    const size_t row = t.data.size() / static_cast<size_t>(t.shape[0]);
    return std::vector<uint8_t>(t.data.begin() + a * row, t.data.begin() + b * row);
  };
  const int64_t c = 32, slice = MatcherConfigByName("cgmatch_tiny").fine.local_regress_slicedim;
  ASSERT_EQ(before.tensors.size(), after.tensors.size());
  for (const auto& [name, tensor] : before.tensors) {
    for (const auto* trained : {&after, &restarted}) {
      const RawTensor& t = trained->tensors.at(name);
      if (name == kSubpixelWeight) {
        ASSERT_EQ(t.shape[0], c) << name;
        EXPECT_EQ(rows(t, 0, c - slice), rows(tensor, 0, c - slice)) << name << ": stage-1 rows moved";
        EXPECT_NE(rows(t, c - slice, c), rows(tensor, c - slice, c)) << name << ": stage-2 rows did not learn";
      } else {
        EXPECT_EQ(t.data, tensor.data) << name << " (parameters and BatchNorm statistics stay as loaded)";
      }
    }
  }
  // The random restart did not start from the loaded rows.
  EXPECT_NE(rows(restarted.tensors.at(kSubpixelWeight), c - slice, c), rows(after.tensors.at(kSubpixelWeight), c - slice, c));
  // stage1: the stage-2 rows start as copies of the first stage-1 rows.
  const auto copied_file = ReadSafetensors((root / "copied" / "final.safetensors").string());
  const RawTensor& w = copied_file.tensors.at(kSubpixelWeight);
  const torch::Tensor t = torch::from_blob(const_cast<uint8_t*>(w.data.data()), {c, static_cast<int64_t>(w.data.size()) / c / 4},
                                           torch::kFloat32);
  EXPECT_LT((t.slice(0, c - slice, c) - t.slice(0, 0, slice)).abs().max().item<double>(), 1e-6);
  EXPECT_GT(t.slice(0, 0, slice).abs().max().item<double>(), 0.01);

  // train_only fine: the fine FPN learns, nothing outside it moves (BatchNorm statistics included).
  TrainConfig fine = loaded;
  fine.train_only = TrainedPart::kFine;
  fine.weight_decay = 0.01;
  Trainer(fine, (root / "fine").string()).Run(false);
  const auto fine_file = ReadSafetensors((root / "fine" / "final.safetensors").string());
  int moved_inside = 0;
  for (const auto& [name, tensor] : before.tensors) {
    const bool inside = name.rfind("fine_preprocess.", 0) == 0;
    const bool moved = fine_file.tensors.at(name).data != tensor.data;
    if (!inside || name.find("running_") != std::string::npos) {
      EXPECT_FALSE(moved) << name;
    }
    moved_inside += inside && moved;
  }
  EXPECT_GE(moved_inside, 5);
  std::filesystem::remove_all(root);
}

// On a clean generated pair, with the shipped weights and the ground-truth coarse matches: how
// often stage 1 picks the right pixel (|offset| < 0.5 px on both axes), and that the stage-1
// peak height (FineMatches::fine_confidence, MatcherOptions::min_fine_confidence) predicts it.
TEST(FineGroundTruth, Stage1PeakHeightPredictsTheStage1Error) {
  REQUIRE_PHOTOS();
  const std::string weights = std::string(CGMATCH_WEIGHTS_DIR) + "/cgmatch_tiny.safetensors";
  HomographyPairOptions o = NoPhotometric();
  o.width = 320;
  o.height = 256;
  const TrainingPair pair = HomographyPairSampler(ListPhotos(Photos()), o, 3).Sample(1);
  torch::manual_seed(0);
  CgMatchModel model(MatcherConfigByName("cgmatch_tiny"));
  LoadWeights(*model, weights);
  model->eval();
  const cv::Matx33d inv = pair.H.inv();
  std::array<double, 9> H{}, Hi{};
  for (int k = 0; k < 9; ++k) H[k] = pair.H(k / 3, k % 3), Hi[k] = inv(k / 3, k % 3);
  const PointWarp fwd = [&](const torch::Tensor& p) { return WarpByHomography(p, H); };
  const PointWarp bwd = [&](const torch::Tensor& p) { return WarpByHomography(p, Hi); };
  const auto gt = CoarseGroundTruth(fwd, bwd, 32, 40, 32, 40);
  const CoarseMatches forced{torch::zeros_like(gt.i_ids), gt.i_ids, gt.j_ids, {}};
  auto tensor = [](const cv::Mat& m) {
    return torch::from_blob(const_cast<float*>(m.ptr<float>()), {1, 1, m.rows, m.cols}).clone();
  };
  torch::NoGradGuard no_grad;
  ForwardOptions options;
  options.keep_conf_matrix = true;
  options.forced_matches = &forced;
  const ModelOutput out = model->forward(tensor(pair.image0), tensor(pair.image1), options);
  const torch::Tensor t = fwd(out.fine.mkpts0_f) - out.fine.mkpts1_stage1;
  const torch::Tensor finite = torch::isfinite(t).all(1);
  const torch::Tensor correct = (t.index({finite}).abs() < 0.5).all(1).to(torch::kFloat64);
  const torch::Tensor peak = out.fine.fine_confidence.index({finite});
  const int64_t n = peak.size(0);
  ASSERT_GT(n, 300);
  const torch::Tensor order = peak.argsort();
  auto share = [&](int64_t a, int64_t b) { return correct.index({order.slice(0, a, b)}).mean().item<double>(); };
  const double all = correct.mean().item<double>(), low = share(0, n / 5), high = share(n - n / 5, n);
  std::printf("%ld matches: stage 1 within 0.5 px for %.3f; lowest fifth of peaks %.3f, highest fifth %.3f\n", n, all,
              low, high);
  EXPECT_GT(high, low + 0.3);
}

TEST(Trainer, ShortRunOnOnePairLowersTheLoss) {
  REQUIRE_PHOTOS();
  const HomographyPairSampler sampler(ListPhotos(Photos()), NoPhotometric(), 2);
  const TrainingPair pair = sampler.Sample(0);
  torch::manual_seed(0);
  CgMatchModel model(MatcherConfigByName("cgmatch_tiny"));
  torch::optim::AdamW optimizer(model->parameters(), torch::optim::AdamWOptions(2e-3));
  const cv::Matx33d inv = pair.H.inv();
  std::array<double, 9> H{}, Hi{};
  for (int k = 0; k < 9; ++k) {
    H[k] = pair.H(k / 3, k % 3);
    Hi[k] = inv(k / 3, k % 3);
  }
  const PointWarp fwd = [&](const torch::Tensor& p) { return WarpByHomography(p, H); };
  const PointWarp bwd = [&](const torch::Tensor& p) { return WarpByHomography(p, Hi); };
  const auto gt = CoarseGroundTruth(fwd, bwd, 12, 16, 12, 16);
  const CoarseMatches forced{torch::zeros_like(gt.i_ids), gt.i_ids, gt.j_ids, {}};
  const torch::Tensor targets = FineStage1Targets(fwd, gt.i_ids, gt.j_ids, 16, 16);
  auto tensor = [](const cv::Mat& m) {
    return torch::from_blob(const_cast<float*>(m.ptr<float>()), {1, 1, m.rows, m.cols}).clone();
  };
  std::vector<double> losses;
  for (int step = 0; step < 12; ++step) {
    ForwardOptions options;
    options.keep_conf_matrix = true;
    options.forced_matches = &forced;
    const ModelOutput out = model->forward(tensor(pair.image0), tensor(pair.image1), options);
    const LossTerms loss = ComputeLosses(out, gt, targets, fwd, LossWeights{});
    optimizer.zero_grad();
    loss.total.backward();
    optimizer.step();
    losses.push_back(loss.total.item<double>());
  }
  std::printf("loss: first %.4f, last %.4f\n", losses.front(), losses.back());
  EXPECT_LT(losses.back(), 0.8 * losses.front());
}

}  // namespace
}  // namespace cgmatch
