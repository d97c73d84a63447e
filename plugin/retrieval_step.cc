#include "plugin/retrieval_step.h"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>

#include "db_io/global_descriptor_store.h"
#include "db_io/hloc_files.h"
#include "db_io/retrieval_pairs.h"
#include "plugin/covisibility_step.h"
#include "plugin/image_loading.h"

namespace cgmatch {

namespace {

using Clock = std::chrono::steady_clock;
using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Every name once, database images first (the codebook's sample comes from them).
std::vector<std::string> AllNames(const RetrievalOptions& options) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (const auto* list : {&options.database_images, &options.query_images}) {
    for (const auto& n : *list) {
      if (seen.insert(n).second) names.push_back(n);
    }
  }
  return names;
}

// Every image's descriptor as a row of one matrix, in the order of AllNames (the database
// images first, so that rows [0, database) are the index the search multiplies by), allocated
// when the first descriptor gives the dimension: one copy of the descriptors at any size.
class DescriptorTable {
 public:
  explicit DescriptorTable(const std::vector<std::string>& names) {
    for (size_t i = 0; i < names.size(); ++i) row_.emplace(names[i], static_cast<Eigen::Index>(i));
  }
  void Set(const std::string& name, const std::vector<float>& d) {
    if (matrix_.size() == 0) matrix_.resize(static_cast<Eigen::Index>(row_.size()), static_cast<Eigen::Index>(d.size()));
    if (d.empty() || static_cast<Eigen::Index>(d.size()) != matrix_.cols()) {
      throw std::runtime_error("retrieval: the descriptor of '" + name + "' has " + std::to_string(d.size()) +
                               " dimensions, others have " + std::to_string(matrix_.cols()));
    }
    matrix_.row(Row(name)) = Eigen::Map<const Eigen::RowVectorXf>(d.data(), matrix_.cols());
  }
  Eigen::Index Row(const std::string& name) const { return row_.at(name); }
  std::vector<float> Get(const std::string& name) const {
    const auto r = matrix_.row(Row(name));
    return std::vector<float>(r.data(), r.data() + r.size());
  }
  const RowMatrix& matrix() const { return matrix_; }

 private:
  std::map<std::string, Eigen::Index> row_;
  RowMatrix matrix_;
};

// The network's side of the step: the feature maps and their aggregation.
class DescriptorExtractor {
 public:
  DescriptorExtractor(const RetrievalOptions& options, const StepCallbacks& callbacks) : options_(options) {
    MatcherOptions matcher = WithShippedWeights(options.matcher, callbacks);
    matcher.resize_max = options.resize_max;
    matcher.rotations = {0};
    matcher.scale_search = std::vector<double>{};
    matcher_ = std::make_unique<Matcher>(matcher);
    name_ = "cgmatch " + ToString(options.method) +
            (options.method == RetrievalMethod::kVlad ? "-" + std::to_string(options.num_words) : "") +
            " of " + CovisibilityScorerName(*matcher_, matcher);
  }
  const std::string& name() const { return name_; }

  FeatureMap Map(const std::string& image_name) const {
    const GrayImage image = LoadGrayImage((std::filesystem::path(options_.image_path) / image_name).string());
    return matcher_->CoarseFeatures(*matcher_->Extract(image));
  }

  std::vector<float> Describe(const FeatureMap& map) const {
    if (options_.method == RetrievalMethod::kGem) return GemDescriptor(map);
    return VladDescriptor(map, *codebook_);
  }

  void SetCodebook(VladCodebook codebook) { codebook_ = std::move(codebook); }
  const VladCodebook& codebook() const { return *codebook_; }
  int channels() const { return matcher_->config().d_model(); }

 private:
  const RetrievalOptions& options_;
  std::unique_ptr<Matcher> matcher_;
  std::string name_;
  std::optional<VladCodebook> codebook_;
};

// Computes the descriptors `store` lacks, batch by batch, and fills every name's row.
void ComputeDescriptors(const RetrievalOptions& options, const std::vector<std::string>& names,
                        const StepCallbacks& callbacks, DescriptorTable* table, RetrievalResult* result) {
  DescriptorExtractor extractor(options, callbacks);
  result->extractor = extractor.name();
  std::unique_ptr<GlobalDescriptorStore> store;
  if (!options.descriptors_path.empty()) {
    store = std::make_unique<GlobalDescriptorStore>(
        options.descriptors_path, extractor.name(),
        options.overwrite ? GlobalDescriptorStore::Stored::kReplace : GlobalDescriptorStore::Stored::kKeep);
  }
  const std::set<std::string> stored = store ? store->Names() : std::set<std::string>{};
  std::vector<std::string> missing;
  for (const auto& n : names) {
    if (!stored.count(n)) missing.push_back(n);
  }

  // Pending results of this run, stored every `batch`.
  std::vector<std::pair<std::string, std::vector<float>>> pending;
  size_t done = names.size() - missing.size();
  const auto flush = [&] {
    if (store && !pending.empty()) store->Write(pending);
    for (const auto& [n, d] : pending) table->Set(n, d);
    pending.clear();
  };
  const auto add = [&](const std::string& name, std::vector<float> d) {
    pending.emplace_back(name, std::move(d));
    ++result->num_computed;
    ++done;
    if (pending.size() >= options.batch) flush();
    if (callbacks.progress) callbacks.progress(PipelineStage::kDescribingImages, done, names.size());
  };
  if (callbacks.progress) callbacks.progress(PipelineStage::kDescribingImages, done, names.size());

  std::set<std::string> finished;
  if (options.method == RetrievalMethod::kVlad) {
    std::optional<std::vector<float>> words = store ? store->ReadCodebook() : std::nullopt;
    if (words) {
      VladCodebook codebook;
      codebook.dim = extractor.channels();
      codebook.num_words = static_cast<int>(words->size() / static_cast<size_t>(codebook.dim));
      codebook.words = std::move(*words);
      codebook.Check();
      extractor.SetCodebook(std::move(codebook));
    } else if (!missing.empty()) {
      // The codebook from database images spread over the list; their maps are aggregated
      // as soon as it exists, so they cost one network pass like every other image.
      const auto start = Clock::now();
      const std::vector<std::string>& pool = options.database_images.empty() ? names : options.database_images;
      const size_t take = std::min(pool.size(), static_cast<size_t>(options.codebook_images));
      std::vector<std::pair<std::string, FeatureMap>> maps;
      std::vector<float> samples;
      double map_ms = 0;
      for (size_t k = 0; k < take; ++k) {
        const std::string& name = pool[(2 * k + 1) * pool.size() / (2 * take)];
        const auto map_start = Clock::now();
        FeatureMap map = extractor.Map(name);
        map_ms += MsSince(map_start);
        SampleLocalFeatures(map, static_cast<size_t>(options.codebook_samples), &samples);
        maps.emplace_back(name, std::move(map));
      }
      const int dim = extractor.channels();
      const size_t num_samples = samples.size() / static_cast<size_t>(dim);
      if (num_samples < static_cast<size_t>(options.num_words)) {
        throw std::invalid_argument("retrieval: " + std::to_string(num_samples) + " local features for a codebook of " +
                                    std::to_string(options.num_words) + " words; give fewer --num_words");
      }
      extractor.SetCodebook(LearnVladCodebook(samples, dim, options.num_words, options.codebook_iterations, 0));
      // Stored before any descriptor made with it: a resumed pass reuses it.
      if (store) store->WriteCodebook(extractor.codebook().words);
      result->codebook_ms = MsSince(start) - map_ms;
      for (auto& [name, map] : maps) {
        const auto describe_start = Clock::now();
        if (!stored.count(name) && !finished.count(name)) {
          add(name, extractor.Describe(map));
          finished.insert(name);
        }
        result->descriptor_ms += MsSince(describe_start);
      }
      result->descriptor_ms += map_ms;
    }
  }
  for (const auto& name : missing) {
    if (finished.count(name)) continue;
    const auto start = Clock::now();
    add(name, extractor.Describe(extractor.Map(name)));
    result->descriptor_ms += MsSince(start);
  }
  flush();
  if (store) {
    std::vector<std::string> reused;
    for (const auto& n : names) {
      if (stored.count(n)) reused.push_back(n);
    }
    // Read in chunks straight into their rows: never a second copy of the store.
    constexpr size_t kChunk = 256;
    for (size_t i = 0; i < reused.size(); i += kChunk) {
      const std::vector<std::string> chunk(reused.begin() + static_cast<std::ptrdiff_t>(i),
                                           reused.begin() + static_cast<std::ptrdiff_t>(std::min(reused.size(), i + kChunk)));
      const auto read = store->Read(chunk);
      for (size_t k = 0; k < chunk.size(); ++k) table->Set(chunk[k], read[k]);
    }
    result->num_reused = reused.size();
  }
}

void ReadUserDescriptors(const std::string& path, const std::vector<std::string>& names, DescriptorTable* table,
                         RetrievalResult* result) {
  const HlocGlobalFeaturesFile file(path, HlocGlobalFeaturesFile::Mode::kRead);
  const auto available = file.Names();
  const std::set<std::string> have(available.begin(), available.end());
  for (const auto& n : names) {  // Every name first: a missing image is named before any is read.
    if (!have.count(n)) throw std::runtime_error(path + ": no global descriptor for image '" + n + "'");
  }
  for (const auto& n : names) {
    table->Set(n, file.Read(n));
    ++result->num_reused;
  }
  result->extractor = file.Extractor().value_or("global descriptors of " + path);
}

// COLMAP's SIFT of every image the store lacks (batch by batch), then the tree's pairs.
std::vector<ImagePair> VocabTreeRetrieval(const RetrievalOptions& options, const std::vector<std::string>& names,
                                          const StepCallbacks& callbacks, RetrievalResult* result) {
  const VocabTreeOptions& vt = options.vocab_tree;
  result->extractor = "colmap vocab tree over COLMAP SIFT (max_num_features " + std::to_string(vt.max_num_features) +
                      ", max_image_size " + std::to_string(vt.max_image_size) + ")";
  std::unique_ptr<GlobalDescriptorStore> store;
  std::map<std::string, std::vector<uint8_t>> in_memory;
  if (!options.descriptors_path.empty()) {
    store = std::make_unique<GlobalDescriptorStore>(
        options.descriptors_path, result->extractor,
        options.overwrite ? GlobalDescriptorStore::Stored::kReplace : GlobalDescriptorStore::Stored::kKeep);
  }
  const std::set<std::string> stored = store ? store->LocalNames() : std::set<std::string>{};
  size_t done = 0;
  std::vector<std::pair<std::string, std::vector<uint8_t>>> pending;
  const auto flush = [&] {
    if (store) {
      store->WriteLocal(pending);
    } else {
      for (auto& [n, b] : pending) in_memory[n] = std::move(b);
    }
    pending.clear();
  };
  for (const auto& name : names) {
    if (stored.count(name)) {
      ++done;
      ++result->num_reused;
      continue;
    }
    const auto start = Clock::now();
    SiftDescriptors d = ExtractColmapSift((std::filesystem::path(options.image_path) / name).string(), vt);
    result->descriptor_ms += MsSince(start);
    pending.emplace_back(name, std::move(d.bytes));
    ++result->num_computed;
    ++done;
    if (pending.size() >= options.batch) flush();
    if (callbacks.progress) callbacks.progress(PipelineStage::kDescribingImages, done, names.size());
  }
  flush();
  const SiftDescriptorsOf descriptors_of = [&](const std::string& name) {
    SiftDescriptors d;
    d.bytes = store ? store->ReadLocal(name) : in_memory.at(name);
    d.num_features = static_cast<int>(d.bytes.size() / 128);
    return d;
  };
  VocabTreeOptions with_tree = vt;
  if (with_tree.tree_path.empty() && store) with_tree.tree_path = options.descriptors_path + ".vocab_tree.bin";
  VocabTreeTimes times;
  std::vector<ImagePair> pairs =
      VocabTreePairs(options.database_images, options.query_images, options.num_matched, with_tree, descriptors_of, &times);
  result->codebook_ms = times.build_ms;
  result->search_ms = times.index_ms + times.search_ms;
  return pairs;
}

}  // namespace

std::string ToString(RetrievalMethod method) {
  switch (method) {
    case RetrievalMethod::kVlad: return "vlad";
    case RetrievalMethod::kGem: return "gem";
    case RetrievalMethod::kVocabTree: return "vocab_tree";
  }
  return "?";
}

RetrievalMethod RetrievalMethodFromString(const std::string& name) {
  if (name == "vlad") return RetrievalMethod::kVlad;
  if (name == "gem") return RetrievalMethod::kGem;
  if (name == "vocab_tree") return RetrievalMethod::kVocabTree;
  throw std::invalid_argument("unknown retrieval descriptor '" + name + "' (vlad, gem or vocab_tree)");
}

void RetrievalOptions::Check() const {
  if (num_matched < 1) throw std::invalid_argument("retrieval: --num_matched must be at least 1");
  if (database_images.empty()) throw std::invalid_argument("retrieval: no database images");
  if (query_images.empty()) throw std::invalid_argument("retrieval: no query images");
  {
    std::set<std::string> seen;
    for (const auto& n : database_images) {
      if (!seen.insert(n).second) throw std::invalid_argument("retrieval: the database list names '" + n + "' twice");
    }
  }
  if (num_words < 1) throw std::invalid_argument("retrieval: --num_words must be at least 1");
  if (resize_max < 32) throw std::invalid_argument("retrieval: --descriptor_resize_max must be at least 32");
  if (codebook_images < 1 || codebook_samples < 1 || codebook_iterations < 0 || batch < 1) {
    throw std::invalid_argument("retrieval: codebook sizes must be positive");
  }
  if (method == RetrievalMethod::kVocabTree) {
    vocab_tree.Check();
    if (!global_features.empty() || !export_global_features.empty()) {
      throw std::invalid_argument("retrieval: the vocabulary tree has no global descriptors to read or export");
    }
  }
  if (global_features.empty() && image_path.empty()) {
    throw std::invalid_argument("retrieval: give the images (--image_path) or their descriptors (--global_features)");
  }
}

RetrievalResult RetrieveImagePairs(const RetrievalOptions& options, const StepCallbacks& callbacks) {
  options.Check();
  RetrievalResult result;
  const std::vector<std::string> names = AllNames(options);
  if (options.method == RetrievalMethod::kVocabTree) {
    result.pairs = VocabTreeRetrieval(options, names, callbacks, &result);
    return result;
  }
  DescriptorTable table(names);
  if (options.global_features.empty()) {
    ComputeDescriptors(options, names, callbacks, &table, &result);
  } else {
    ReadUserDescriptors(options.global_features, names, &table, &result);
  }
  result.dimension = static_cast<int>(table.matrix().cols());
  if (!options.export_global_features.empty()) {
    HlocGlobalFeaturesFile out(options.export_global_features, HlocGlobalFeaturesFile::Mode::kWrite);
    for (const auto& n : names) out.Write(n, table.Get(n));
    out.SetExtractor(result.extractor);
    out.Commit();
  }

  // The database images are the table's first rows (AllNames), so the index is a view of it.
  const auto start = Clock::now();
  const auto dim = table.matrix().cols();
  const auto database = table.matrix().topRows(static_cast<Eigen::Index>(options.database_images.size()));
  constexpr size_t kBlock = 256;
  for (size_t q0 = 0; q0 < options.query_images.size(); q0 += kBlock) {
    const size_t q1 = std::min(options.query_images.size(), q0 + kBlock);
    RowMatrix queries(static_cast<Eigen::Index>(q1 - q0), dim);
    for (size_t q = q0; q < q1; ++q) {
      queries.row(static_cast<Eigen::Index>(q - q0)) = table.matrix().row(table.Row(options.query_images[q]));
    }
    const RowMatrix scores = queries * database.transpose();
    const std::vector<std::string> block(options.query_images.begin() + static_cast<std::ptrdiff_t>(q0),
                                         options.query_images.begin() + static_cast<std::ptrdiff_t>(q1));
    const auto pairs = PairsFromScoreMatrix(block, options.database_images,
                                            std::vector<float>(scores.data(), scores.data() + scores.size()),
                                            options.num_matched);
    result.pairs.insert(result.pairs.end(), pairs.begin(), pairs.end());
  }
  result.search_ms = MsSince(start);
  return result;
}

}  // namespace cgmatch
