#include "matcher/global_descriptor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <random>

namespace cgmatch {
namespace {

double Dot(const std::vector<float>& a, const std::vector<float>& b) {
  return std::inner_product(a.begin(), a.end(), b.begin(), 0.0);
}

// A map whose locations are noisy copies of a few "part" vectors, chosen by `parts`.
FeatureMap MapOf(const std::vector<std::vector<float>>& part_vectors, const std::vector<int>& parts, uint64_t seed) {
  FeatureMap map;
  map.channels = static_cast<int>(part_vectors[0].size());
  map.width = static_cast<int>(parts.size());
  map.height = 1;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> noise(0, 0.05f);
  for (int p : parts) {
    for (float v : part_vectors[static_cast<size_t>(p)]) map.values.push_back(std::max(0.0f, v + noise(rng)));
  }
  return map;
}

std::vector<std::vector<float>> Parts(int num, int dim, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<std::vector<float>> parts(static_cast<size_t>(num), std::vector<float>(static_cast<size_t>(dim)));
  for (auto& p : parts) {
    for (auto& v : p) v = u(rng) < 0.2f ? u(rng) + 0.5f : 0.0f;
  }
  return parts;
}

TEST(GlobalDescriptor, GemIsUnitAndIgnoresTheFeaturesScale) {
  const auto parts = Parts(4, 16, 1);
  FeatureMap map = MapOf(parts, {0, 1, 2, 3, 0, 1}, 2);
  const auto a = GemDescriptor(map);
  EXPECT_NEAR(Dot(a, a), 1.0, 1e-5);
  for (float& v : map.values) v *= 7;
  const auto b = GemDescriptor(map);
  EXPECT_NEAR(Dot(a, b), 1.0, 1e-5);
}

TEST(GlobalDescriptor, CodebookFindsTheParts) {
  const auto parts = Parts(6, 32, 3);
  std::vector<float> samples;
  std::vector<int> layout;
  for (int i = 0; i < 300; ++i) layout.push_back(i % 6);
  SampleLocalFeatures(MapOf(parts, layout, 4), 300, &samples);
  const VladCodebook codebook = LearnVladCodebook(samples, 32, 6, 10, 5);
  codebook.Check();
  // Every part has a word within a small angle of it.
  for (auto part : parts) {
    double norm = std::sqrt(Dot(part, part));
    for (float& v : part) v /= static_cast<float>(norm);
    double best = -1;
    for (int w = 0; w < codebook.num_words; ++w) {
      const std::vector<float> word(codebook.words.begin() + w * 32, codebook.words.begin() + (w + 1) * 32);
      best = std::max(best, Dot(part, word));
    }
    EXPECT_GT(best, 0.98);
  }
  // Deterministic for one seed.
  EXPECT_EQ(LearnVladCodebook(samples, 32, 6, 10, 5).words, codebook.words);
}

TEST(GlobalDescriptor, VladRanksTheMapWithTheSamePartsFirst) {
  const auto parts = Parts(8, 32, 6);
  std::vector<float> samples;
  std::vector<int> all;
  for (int i = 0; i < 400; ++i) all.push_back(i % 8);
  SampleLocalFeatures(MapOf(parts, all, 7), 400, &samples);
  const VladCodebook codebook = LearnVladCodebook(samples, 32, 8, 10, 8);
  // The query and another view of the same scene: the same local features, slightly
  // perturbed; the distractor shows other parts.
  const FeatureMap query_map = MapOf(parts, {0, 1, 2, 3, 0, 1, 2, 3}, 9);
  FeatureMap same_map = query_map;
  std::mt19937_64 rng(10);
  std::normal_distribution<float> noise(0, 0.01f);
  for (float& v : same_map.values) v = std::max(0.0f, v + noise(rng));
  const auto query = VladDescriptor(query_map, codebook);
  const auto same = VladDescriptor(same_map, codebook);
  const auto other = VladDescriptor(MapOf(parts, {4, 5, 6, 7, 4, 5, 6, 7}, 11), codebook);
  EXPECT_NEAR(Dot(query, query), 1.0, 1e-5);
  EXPECT_EQ(query.size(), 8u * 32u);
  EXPECT_GT(Dot(query, same), Dot(query, other) + 0.3);
}

TEST(GlobalDescriptor, RejectsMismatchedInput) {
  FeatureMap map;
  map.channels = 4;
  map.width = 2;
  map.height = 2;
  map.values.assign(15, 1.0f);  // One short.
  EXPECT_THROW(GemDescriptor(map), std::invalid_argument);
  map.values.assign(16, 1.0f);
  VladCodebook codebook;
  codebook.num_words = 2;
  codebook.dim = 8;
  codebook.words.assign(16, 0.25f);
  EXPECT_THROW(VladDescriptor(map, codebook), std::invalid_argument);  // 4 channels, 8-dim words.
  EXPECT_THROW(LearnVladCodebook(std::vector<float>(8, 1.0f), 4, 3, 5, 1), std::invalid_argument);  // 2 samples, 3 words.
  EXPECT_THROW(GlobalDescriptorKindFromString("netvlad"), std::invalid_argument);
  EXPECT_EQ(GlobalDescriptorKindFromString(ToString(GlobalDescriptorKind::kGem)), GlobalDescriptorKind::kGem);
}

}  // namespace
}  // namespace cgmatch
