// Where `pairs retrieval` keeps each image's global descriptor, so that it is computed once: a
// SQLite file of cgmatch's own tables (the COLMAP database of the collection, or a file of its
// own). Table cgmatch_global_descriptors (image name, float32 descriptor) and, in
// cgmatch_global_descriptor_model, what made them (the extractor: matcher, aggregation,
// resolution) and their codebook when the aggregation has one. Each write is one transaction,
// so a killed pass loses at most the batch it was computing and resumes from the next.
// Descriptors of another extractor are refused, not mixed.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <cstdint>
#include <string>
#include <vector>

namespace cgmatch {

class SqliteConnection;

class GlobalDescriptorStore {
 public:
  // Creates the file and the tables if missing. kKeep throws std::runtime_error naming the
  // file when its descriptors come from another extractor; kReplace drops them first.
  enum class Stored { kKeep, kReplace };
  GlobalDescriptorStore(const std::string& path, const std::string& extractor, Stored stored = Stored::kKeep);
  ~GlobalDescriptorStore();

  std::set<std::string> Names() const;
  // The descriptors of `names`, in their order; throws when one is missing.
  std::vector<std::vector<float>> Read(const std::vector<std::string>& names) const;
  // One transaction: all of them or none. Every descriptor has the store's dimension (the
  // first one written sets it).
  void Write(const std::vector<std::pair<std::string, std::vector<float>>>& descriptors);

  // Per image a blob of local descriptors (COLMAP's SIFT for the vocabulary tree: rows of 128
  // bytes), in table cgmatch_local_descriptors; one transaction per Write.
  std::set<std::string> LocalNames() const;
  std::vector<uint8_t> ReadLocal(const std::string& name) const;  // Throws when missing.
  void WriteLocal(const std::vector<std::pair<std::string, std::vector<uint8_t>>>& blobs);

  // The extractor's codebook (float32 words), when one was stored.
  std::optional<std::vector<float>> ReadCodebook() const;
  void WriteCodebook(const std::vector<float>& words);

  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string extractor_;
  std::unique_ptr<SqliteConnection> db_;
};

}  // namespace cgmatch
