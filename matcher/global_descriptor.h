// Global image descriptors for retrieval (`cgmatch pairs retrieval`), made from the network's own
// coarse features: no retrieval weights from outside, and any codebook is learned from the
// collection being indexed. Plain C++ and Eigen (no torch): the sanitizer job covers it.
//
// The local features are the backbone's 1/8-resolution map (Matcher::CoarseFeatures), each
// location L2-normalised. Two aggregations (docs/retrieval.md measures them):
//  - VLAD (Jégou et al. 2010, with intra-normalisation, Arandjelović & Zisserman 2013): the
//    residuals to the nearest of K visual words, summed per word, each word's sum normalised,
//    signed square root, then L2. K x channels dimensions. The words come from spherical
//    k-means on features sampled from the collection (LearnVladCodebook).
//  - GeM (generalised-mean pooling, Radenović et al. 2018) of the raw features, then L2:
//    channels dimensions, no codebook.
// Both are unit vectors, so the dot product is the cosine similarity hloc's
// pairs_from_retrieval ranks by.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cgmatch {

// A dense feature map, channel-last: values[(y * width + x) * channels + c].
struct FeatureMap {
  int channels = 0;
  int width = 0;
  int height = 0;
  std::vector<float> values;
  size_t size() const { return static_cast<size_t>(width) * static_cast<size_t>(height); }
};

enum class GlobalDescriptorKind { kVlad, kGem };
std::string ToString(GlobalDescriptorKind kind);                          // "vlad", "gem"
GlobalDescriptorKind GlobalDescriptorKindFromString(const std::string& s);  // throws std::invalid_argument

// GeM pooling with exponent p of the map's (non-negative; negatives clamp to 0) features, L2-normalised.
std::vector<float> GemDescriptor(const FeatureMap& map, double p = 3);

struct VladCodebook {
  int num_words = 0;
  int dim = 0;
  std::vector<float> words;  // num_words x dim, row-major, unit rows.
  // What identifies the codebook in a descriptor file's model name: FNV-1a of the words' bytes.
  uint64_t Fingerprint() const;
  void Check() const;  // Sizes agree, at least one word; throws std::invalid_argument.
};

// Appends up to `per_image` of the map's locations, unit-normalised, spread evenly over the
// map (deterministic: the same map gives the same samples).
void SampleLocalFeatures(const FeatureMap& map, size_t per_image, std::vector<float>* samples);

// Spherical k-means on unit samples (rows of `dim` floats): k-means++ seeding from `seed`,
// then `iterations` rounds of assignment by the largest dot product and renormalised means.
// A word that loses every sample takes the sample farthest from its own word. Fewer samples
// than words is an error.
VladCodebook LearnVladCodebook(const std::vector<float>& samples, int dim, int num_words, int iterations,
                               uint64_t seed);

std::vector<float> VladDescriptor(const FeatureMap& map, const VladCodebook& codebook);

}  // namespace cgmatch
