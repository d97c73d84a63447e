#include "matcher/config_resolution.h"

#include <gtest/gtest.h>

namespace cgmatch {
namespace {

TEST(ResolveMatcherConfig, TheWeightsMetadataChoosesAndTheOptionsOverride) {
  MatcherOptions options;
  options.weights = "w.safetensors";
  const std::map<std::string, std::string> metadata = {
      {"config", "cgmatch_tiny"}, {"refinement", "patch"},     {"scale_search", "1.4,2,1.4,1"},
      {"subpixel", "quadratic"},  {"subpixel_temperature", "2.5"}, {"attention", "eloftr"}};
  ResolvedMatcherConfig r = ResolveMatcherConfig(options, metadata);
  EXPECT_EQ(r.config.name, "cgmatch_tiny");
  EXPECT_TRUE(r.patch_refinement);
  EXPECT_EQ(r.downscales, (std::vector<double>{1.4, 2}));  // Deduplicated, without 1.
  EXPECT_TRUE(r.config.fine.quadratic_subpixel);
  EXPECT_EQ(r.config.fine.local_regress_temperature, 2.5);
  EXPECT_EQ(r.config.confidence.mode, AttentionMode::kEloftr);

  options.refinement = Refinement::kNone;
  options.scale_search = std::vector<double>{1};
  options.subpixel = SubpixelFit::kExpectation;
  options.threshold = 0.5;
  options.max_matches = 100;
  r = ResolveMatcherConfig(options, metadata);
  EXPECT_FALSE(r.patch_refinement);
  EXPECT_TRUE(r.downscales.empty());
  EXPECT_FALSE(r.config.fine.quadratic_subpixel);
  EXPECT_EQ(r.config.coarse_matching.threshold, 0.5);
  EXPECT_EQ(r.config.coarse_matching.max_matches, 100);
}

TEST(ResolveMatcherConfig, WithoutWeightsTheDefaultConfigAndNoRefinement) {
  const ResolvedMatcherConfig r = ResolveMatcherConfig(MatcherOptions{}, {});
  EXPECT_EQ(r.config.name, "cgmatch_tiny");
  EXPECT_FALSE(r.patch_refinement);
  EXPECT_TRUE(r.downscales.empty());
  // A config key that names no config (the parity tensors' "full") is not a config.
  MatcherOptions eloftr;
  eloftr.config = "eloftr_full";
  EXPECT_EQ(ResolveMatcherConfig(eloftr, {{"config", "full"}}).config.name, "eloftr_full");
}

TEST(ResolveMatcherConfig, BadMetadataAndContradictionsNameTheFileAndTheKey) {
  MatcherOptions options;
  options.weights = "w.safetensors";
  const auto message = [&](const std::map<std::string, std::string>& metadata) {
    try {
      ResolveMatcherConfig(options, metadata);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({{"refinement", "fancy"}}).find("w.safetensors: metadata refinement"), std::string::npos);
  EXPECT_NE(message({{"scale_search", "1.4,x"}}).find("metadata scale_search"), std::string::npos);
  EXPECT_NE(message({{"scale_search", "9"}}).find("must be in [1, 8]"), std::string::npos);
  EXPECT_NE(message({{"subpixel_temperature", "-1"}}).find("is not a positive number"), std::string::npos);
  options.config = "cgmatch_full";
  EXPECT_NE(message({{"config", "cgmatch_tiny"}}).find("trained for config 'cgmatch_tiny', not 'cgmatch_full'"),
            std::string::npos);
}

}  // namespace
}  // namespace cgmatch
