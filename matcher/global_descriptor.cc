#include "matcher/global_descriptor.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string_view>

#include "db_io/fnv1a.h"

namespace cgmatch {

namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void CheckMap(const FeatureMap& map) {
  if (map.channels <= 0 || map.width <= 0 || map.height <= 0 ||
      map.values.size() != map.size() * static_cast<size_t>(map.channels)) {
    throw std::invalid_argument("FeatureMap: values do not match its size");
  }
}

// The map's locations as unit rows (a zero feature stays zero).
RowMatrix UnitRows(const FeatureMap& map) {
  RowMatrix rows = Eigen::Map<const RowMatrix>(map.values.data(), static_cast<Eigen::Index>(map.size()), map.channels);
  for (Eigen::Index i = 0; i < rows.rows(); ++i) {
    const float n = rows.row(i).norm();
    if (n > 0) rows.row(i) /= n;
  }
  return rows;
}

void Normalize(std::vector<float>* v) {
  double sum = 0;
  for (float x : *v) sum += static_cast<double>(x) * x;
  if (sum <= 0) return;
  const auto inv = static_cast<float>(1 / std::sqrt(sum));
  for (float& x : *v) x *= inv;
}

}  // namespace

std::string ToString(GlobalDescriptorKind kind) { return kind == GlobalDescriptorKind::kVlad ? "vlad" : "gem"; }

GlobalDescriptorKind GlobalDescriptorKindFromString(const std::string& s) {
  if (s == "vlad") return GlobalDescriptorKind::kVlad;
  if (s == "gem") return GlobalDescriptorKind::kGem;
  throw std::invalid_argument("unknown global descriptor '" + s + "' (vlad or gem)");
}

std::vector<float> GemDescriptor(const FeatureMap& map, double p) {
  CheckMap(map);
  if (!(p > 0)) throw std::invalid_argument("GeM exponent must be positive");
  std::vector<double> sums(static_cast<size_t>(map.channels), 0.0);
  for (size_t i = 0; i < map.size(); ++i) {
    const float* f = map.values.data() + i * static_cast<size_t>(map.channels);
    for (int c = 0; c < map.channels; ++c) sums[static_cast<size_t>(c)] += std::pow(std::max(f[c], 1e-6f), p);
  }
  std::vector<float> out(sums.size());
  for (size_t c = 0; c < sums.size(); ++c) {
    out[c] = static_cast<float>(std::pow(sums[c] / static_cast<double>(map.size()), 1 / p));
  }
  Normalize(&out);
  return out;
}

uint64_t VladCodebook::Fingerprint() const {
  return Fnv1a(std::string_view(reinterpret_cast<const char*>(words.data()), words.size() * sizeof(float)));
}

void VladCodebook::Check() const {
  if (num_words <= 0 || dim <= 0 || words.size() != static_cast<size_t>(num_words) * static_cast<size_t>(dim)) {
    throw std::invalid_argument("VladCodebook: words do not match its size");
  }
}

void SampleLocalFeatures(const FeatureMap& map, size_t per_image, std::vector<float>* samples) {
  CheckMap(map);
  const size_t n = map.size();
  const size_t take = std::min(per_image, n);
  for (size_t k = 0; k < take; ++k) {
    // Evenly spaced over the row-major locations, centred in each stride.
    const size_t i = (2 * k + 1) * n / (2 * take);
    std::vector<float> f(map.values.begin() + static_cast<std::ptrdiff_t>(i * static_cast<size_t>(map.channels)),
                         map.values.begin() + static_cast<std::ptrdiff_t>((i + 1) * static_cast<size_t>(map.channels)));
    Normalize(&f);
    samples->insert(samples->end(), f.begin(), f.end());
  }
}

VladCodebook LearnVladCodebook(const std::vector<float>& samples, int dim, int num_words, int iterations,
                               uint64_t seed) {
  if (dim <= 0 || num_words <= 0 || samples.size() % static_cast<size_t>(dim) != 0) {
    throw std::invalid_argument("LearnVladCodebook: samples are not rows of the given dimension");
  }
  const auto n = static_cast<Eigen::Index>(samples.size() / static_cast<size_t>(dim));
  if (n < num_words) {
    throw std::invalid_argument("LearnVladCodebook: " + std::to_string(n) + " samples for " +
                                std::to_string(num_words) + " words");
  }
  const Eigen::Map<const RowMatrix> x(samples.data(), n, dim);
  RowMatrix words(num_words, dim);
  // k-means++ on the cosine distance 1 - x.w.
  std::mt19937_64 rng(seed);
  std::vector<double> nearest(static_cast<size_t>(n), std::numeric_limits<double>::infinity());
  Eigen::Index first = static_cast<Eigen::Index>(rng() % static_cast<uint64_t>(n));
  words.row(0) = x.row(first);
  for (int w = 1; w < num_words; ++w) {
    const Eigen::VectorXf dots = x * words.row(w - 1).transpose();
    double total = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      nearest[static_cast<size_t>(i)] = std::min(nearest[static_cast<size_t>(i)], std::max(0.0, 1.0 - dots[i]));
      total += nearest[static_cast<size_t>(i)];
    }
    Eigen::Index pick = 0;
    if (total > 0) {
      double target = std::uniform_real_distribution<double>(0, total)(rng);
      for (pick = 0; pick + 1 < n; ++pick) {
        target -= nearest[static_cast<size_t>(pick)];
        if (target <= 0) break;
      }
    } else {
      pick = static_cast<Eigen::Index>(rng() % static_cast<uint64_t>(n));
    }
    words.row(w) = x.row(pick);
  }
  std::vector<int> assignment(static_cast<size_t>(n));
  for (int it = 0; it < iterations; ++it) {
    const RowMatrix dots = x * words.transpose();  // n x num_words
    RowMatrix sums = RowMatrix::Zero(num_words, dim);
    std::vector<Eigen::Index> counts(static_cast<size_t>(num_words), 0);
    std::vector<float> best(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::Index w;
      best[static_cast<size_t>(i)] = dots.row(i).maxCoeff(&w);
      assignment[static_cast<size_t>(i)] = static_cast<int>(w);
      sums.row(w) += x.row(i);
      ++counts[static_cast<size_t>(w)];
    }
    for (int w = 0; w < num_words; ++w) {
      if (counts[static_cast<size_t>(w)] == 0) {
        // The worst-placed sample starts the empty word again.
        const auto worst = std::min_element(best.begin(), best.end()) - best.begin();
        words.row(w) = x.row(worst);
        best[static_cast<size_t>(worst)] = 1;
        continue;
      }
      const float norm = sums.row(w).norm();
      if (norm > 0) words.row(w) = sums.row(w) / norm;
    }
  }
  VladCodebook codebook;
  codebook.num_words = num_words;
  codebook.dim = dim;
  codebook.words.assign(words.data(), words.data() + words.size());
  return codebook;
}

std::vector<float> VladDescriptor(const FeatureMap& map, const VladCodebook& codebook) {
  CheckMap(map);
  codebook.Check();
  if (map.channels != codebook.dim) {
    throw std::invalid_argument("VLAD: features of " + std::to_string(map.channels) + " channels, codebook of " +
                                std::to_string(codebook.dim));
  }
  const RowMatrix x = UnitRows(map);
  const Eigen::Map<const RowMatrix> words(codebook.words.data(), codebook.num_words, codebook.dim);
  const RowMatrix dots = x * words.transpose();
  RowMatrix vlad = RowMatrix::Zero(codebook.num_words, codebook.dim);
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    if (x.row(i).squaredNorm() == 0) continue;
    Eigen::Index w;
    dots.row(i).maxCoeff(&w);
    vlad.row(w) += x.row(i) - words.row(w);
  }
  for (Eigen::Index w = 0; w < vlad.rows(); ++w) {
    const float n = vlad.row(w).norm();
    if (n > 0) vlad.row(w) /= n;  // Intra-normalisation: no word's burst dominates.
  }
  std::vector<float> out(vlad.data(), vlad.data() + vlad.size());
  for (float& v : out) v = std::copysign(std::sqrt(std::abs(v)), v);
  Normalize(&out);
  return out;
}

}  // namespace cgmatch
