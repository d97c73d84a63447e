#include "localization/vocab_tree_retrieval.h"

#include <feature/sift.h>
#include <retrieval/visual_index.h>
#include <util/bitmap.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <stdexcept>


namespace cgmatch {

namespace {

using Clock = std::chrono::steady_clock;
using Index = colmap::retrieval::VisualIndex<uint8_t, 128, 64>;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

Index::DescType ToMatrix(const SiftDescriptors& d) {
  Index::DescType m(d.num_features, 128);
  if (d.num_features > 0) std::memcpy(m.data(), d.bytes.data(), d.bytes.size());
  return m;
}

}  // namespace

void VocabTreeOptions::Check() const {
  if (num_visual_words < 2 || max_training_descriptors < num_visual_words) {
    throw std::invalid_argument("vocabulary tree: --num_visual_words must be at least 2 and at most the training descriptors");
  }
  if (max_num_features < 1 || max_image_size < 32) {
    throw std::invalid_argument("vocabulary tree: SIFT needs at least one feature and images of 32 px");
  }
}

SiftDescriptors ExtractColmapSift(const std::string& path, const VocabTreeOptions& options) {
  colmap::Bitmap bitmap;
  if (!std::filesystem::is_regular_file(path) || !bitmap.Read(path, /*as_rgb=*/false)) {
    throw std::runtime_error(path + ": cannot decode image");
  }
  // As COLMAP's extractor thread does before SIFT: the longest side down to max_image_size.
  const int longest = std::max(bitmap.Width(), bitmap.Height());
  if (longest > options.max_image_size) {
    const double scale = static_cast<double>(options.max_image_size) / longest;
    bitmap.Rescale(static_cast<int>(std::round(bitmap.Width() * scale)),
                   static_cast<int>(std::round(bitmap.Height() * scale)));
  }
  colmap::SiftExtractionOptions sift;
  sift.use_gpu = false;
  sift.num_threads = options.num_threads;
  sift.max_image_size = options.max_image_size;
  sift.max_num_features = options.max_num_features;
  colmap::FeatureKeypoints keypoints;
  colmap::FeatureDescriptors descriptors;
  if (!colmap::ExtractSiftFeaturesCPU(sift, bitmap, &keypoints, &descriptors)) {
    throw std::runtime_error(path + ": COLMAP's SIFT extraction failed");
  }
  SiftDescriptors out;
  out.num_features = static_cast<int>(descriptors.rows());
  out.bytes.assign(descriptors.data(), descriptors.data() + descriptors.size());
  return out;
}

std::vector<ImagePair> VocabTreePairs(const std::vector<std::string>& database_images,
                                      const std::vector<std::string>& query_images, int num_matched,
                                      const VocabTreeOptions& options, const SiftDescriptorsOf& descriptors_of,
                                      VocabTreeTimes* times) {
  options.Check();
  if (num_matched < 1) throw std::invalid_argument("num_matched must be at least 1");
  Index index;
  const bool read_tree = !options.tree_path.empty() && std::filesystem::is_regular_file(options.tree_path);
  auto start = Clock::now();
  if (read_tree) {
    index.Read(options.tree_path);
  } else {
    // The words from descriptors spread evenly over the database images: at most the cap's
    // share of each image, read one image at a time, so memory stays at the cap whatever the
    // collection's size.
    const size_t per_image = (static_cast<size_t>(options.max_training_descriptors) + database_images.size() - 1) /
                             std::max<size_t>(database_images.size(), 1);
    std::vector<uint8_t> training;
    for (const auto& name : database_images) {
      const SiftDescriptors d = descriptors_of(name);
      const auto n = static_cast<size_t>(d.num_features);
      const size_t take = std::min(n, per_image);
      for (size_t k = 0; k < take; ++k) {
        const size_t r = (2 * k + 1) * n / (2 * take);
        training.insert(training.end(), d.bytes.begin() + static_cast<std::ptrdiff_t>(r * 128),
                        d.bytes.begin() + static_cast<std::ptrdiff_t>((r + 1) * 128));
      }
    }
    const auto rows = static_cast<Eigen::Index>(training.size() / 128);
    if (rows < options.num_visual_words) {
      throw std::invalid_argument("vocabulary tree: " + std::to_string(rows) + " SIFT descriptors for " +
                                  std::to_string(options.num_visual_words) + " visual words; give fewer --num_visual_words");
    }
    Index::DescType matrix(rows, 128);
    std::memcpy(matrix.data(), training.data(), training.size());
    Index::BuildOptions build;
    build.num_visual_words = options.num_visual_words;
    build.num_threads = options.num_threads;
    index.Build(build, matrix);
    if (!options.tree_path.empty()) index.Write(options.tree_path);
    if (times) times->build_ms = MsSince(start);
  }
  start = Clock::now();
  Index::IndexOptions add;
  add.num_threads = options.num_threads;
  for (size_t i = 0; i < database_images.size(); ++i) {
    const SiftDescriptors d = descriptors_of(database_images[i]);
    // The geometries only serve spatial verification, which this ranking does not run.
    const colmap::FeatureKeypoints keypoints(static_cast<size_t>(d.num_features));
    index.Add(add, static_cast<int>(i), keypoints, ToMatrix(d));
  }
  index.Prepare();
  if (times) times->index_ms = MsSince(start);
  start = Clock::now();
  Index::QueryOptions query;
  query.max_num_images = num_matched + 1;  // One more: the query itself may be a database image.
  query.num_threads = options.num_threads;
  std::vector<ImagePair> pairs;
  for (const auto& name : query_images) {
    std::vector<colmap::retrieval::ImageScore> scores;
    index.Query(query, ToMatrix(descriptors_of(name)), &scores);
    int taken = 0;
    for (const auto& s : scores) {
      const std::string& db = database_images.at(static_cast<size_t>(s.image_id));
      if (db == name || !(s.score >= 0) || taken == num_matched) continue;
      pairs.push_back({name, db});
      ++taken;
    }
  }
  if (times) times->search_ms = MsSince(start);
  return pairs;
}

}  // namespace cgmatch
