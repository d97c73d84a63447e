// The retrieval step (`cgmatch pairs retrieval`, hloc's extract_features with a global
// descriptor + pairs_from_retrieval): one global descriptor per image, computed once and kept
// (db_io/global_descriptor_store.h), then each query's `num_matched` most similar database
// images, itself excluded, best first. The descriptors aggregate the network's own coarse
// features (matcher/global_descriptor.h: VLAD over a codebook learned from the database
// images, or GeM); or they are the user's, read from hloc's global-feats.h5 (NetVLAD etc.
// computed elsewhere); or COLMAP's vocabulary tree over COLMAP's SIFT, through the linked
// library (localization/vocab_tree_retrieval.h). docs/retrieval.md measures them.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "db_io/pairs.h"
#include "localization/vocab_tree_retrieval.h"
#include "matcher/global_descriptor.h"
#include "matcher/matcher.h"
#include "plugin/step.h"

namespace cgmatch {

// What the images are compared by: the network's features aggregated (VLAD, the default, or
// GeM; a global descriptor each), or COLMAP's vocabulary tree over SIFT.
enum class RetrievalMethod { kVlad, kGem, kVocabTree };
std::string ToString(RetrievalMethod method);                           // "vlad", "gem", "vocab_tree"
RetrievalMethod RetrievalMethodFromString(const std::string& name);  // throws std::invalid_argument

struct RetrievalOptions {
  std::string image_path;                    // Image root; names are relative to it.
  std::vector<std::string> database_images;  // Ranked for each query.
  std::vector<std::string> query_images;     // May be the database images themselves (SfM).
  int num_matched = 10;
  RetrievalMethod method = RetrievalMethod::kVlad;
  int num_words = 64;       // VLAD's codebook size.
  int resize_max = 640;     // Longest side the network sees for a descriptor.
  // The codebook: up to codebook_images database images, evenly spread, codebook_samples
  // local features each; k-means rounds.
  int codebook_images = 64;
  int codebook_samples = 256;
  int codebook_iterations = 20;
  std::string descriptors_path;  // SQLite store (a COLMAP database is fine); empty: kept in memory only.
  bool overwrite = false;        // Drop stored descriptors of another extractor instead of refusing.
  size_t batch = 16;             // Descriptors stored per transaction.
  std::string global_features;         // hloc global-feats.h5 to read instead of computing; empty: compute.
  std::string export_global_features;  // Writes every image's descriptor in hloc's layout; empty: none.
  MatcherOptions matcher;              // No weights: the shipped ones. resize_max and rotations are set here.
  // kVocabTree: COLMAP's SIFT and tree settings. Without a tree_path, a tree built from the
  // database images is kept beside the store (descriptors_path + ".vocab_tree.bin") and reused.
  VocabTreeOptions vocab_tree;
  void Check() const;
};

struct RetrievalResult {
  std::vector<ImagePair> pairs;  // Query by query in their order, best first.
  std::string extractor;         // What made the descriptors (the store's and the h5's name for it).
  int dimension = 0;             // Of the global descriptors (0 for the vocabulary tree).
  size_t num_computed = 0;  // Descriptors computed in this run.
  size_t num_reused = 0;    // Found in the store.
  double codebook_ms = 0;   // Learning the codebook or the tree (0 when stored).
  double descriptor_ms = 0; // Reading, network and aggregation of the computed descriptors.
  double search_ms = 0;     // Similarities and top-K of every query (the tree: indexing the database too).
};

RetrievalResult RetrieveImagePairs(const RetrievalOptions& options, const StepCallbacks& callbacks = {});

}  // namespace cgmatch
