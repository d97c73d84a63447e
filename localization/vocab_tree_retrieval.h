// COLMAP's vocabulary-tree retrieval through the linked COLMAP library, as `colmap
// feature_extractor` + `vocab_tree_builder` + `vocab_tree_retriever` run it: COLMAP's SIFT per
// image (its CPU extractor and defaults), a tree of visual words built from the database
// images' descriptors (or a tree file the user has, e.g. COLMAP's published ones), every
// database image added to the tree's inverted index, and each query's images ranked by the
// index's Hamming-embedding votes. `pairs retrieval --method vocab_tree` (plugin/retrieval_step.h)
// runs it; docs/retrieval.md measures it against cgmatch's own descriptors.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "db_io/pairs.h"

namespace cgmatch {

struct VocabTreeOptions {
  int num_visual_words = 256 * 256;     // vocab_tree_builder's default.
  int max_training_descriptors = 1000000;  // Descriptors the words are learned from: an equal share of each database image.
  int max_num_features = 8192;          // COLMAP's SIFT defaults.
  int max_image_size = 3200;
  int num_threads = -1;                 // COLMAP's: all cores.
  // An existing file is read as the tree (COLMAP's format); otherwise the tree is built and,
  // when a path is given, written there for the next run.
  std::string tree_path;
  void Check() const;
};

// COLMAP's SIFT descriptors of one image (rows of 128 bytes).
struct SiftDescriptors {
  int num_features = 0;
  std::vector<uint8_t> bytes;  // num_features x 128.
};
SiftDescriptors ExtractColmapSift(const std::string& path, const VocabTreeOptions& options);

// Where the step gets each image's descriptors (a store that keeps them, plugin/retrieval_step.cc).
using SiftDescriptorsOf = std::function<SiftDescriptors(const std::string& name)>;

struct VocabTreeTimes {
  double build_ms = 0;  // Learning the words (0 when read from a file).
  double index_ms = 0;  // Adding the database images.
  double search_ms = 0;
};

// For each query in order, up to num_matched database images by the index's score, best first,
// itself excluded (hloc's pairs_from_retrieval semantics).
std::vector<ImagePair> VocabTreePairs(const std::vector<std::string>& database_images,
                                      const std::vector<std::string>& query_images, int num_matched,
                                      const VocabTreeOptions& options, const SiftDescriptorsOf& descriptors_of,
                                      VocabTreeTimes* times);

}  // namespace cgmatch
