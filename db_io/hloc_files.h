// hloc's HDF5 files: features.h5 (per image `keypoints` N x 2 float32 and `scores` N
// float32) and matches.h5 (per pair `matches0` int32 with -1 for unmatched and
// `matching_scores0` float16), with hloc's names: an image is the group of its name
// ('/' nests groups), a pair is names_to_pair(name0, name1) = "name0-/name1-" with '/'
// in each name replaced by '-'.
//
// Coordinates: these classes store hloc's convention (db_io/points.h converts).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "db_io/blob.h"
#include "db_io/match_source.h"

namespace cgmatch {

std::string HlocPairKey(const std::string& name0, const std::string& name1);

struct HlocFeatures {
  std::vector<Keypoint> keypoints;  // hloc convention.
  std::vector<double> scores;       // Empty when the file has none.
};

struct HlocMatches {
  std::vector<int32_t> matches0;  // For every keypoint of image0: index in image1 or -1.
  std::vector<float> scores0;     // Same length; empty when the file has none.
};

class Hdf5File;

class HlocFeaturesFile {
 public:
  // kWrite builds a new file; it replaces `path` only with Commit() (until then it lives
  // under a temporary name, which the destructor removes).
  enum class Mode { kRead, kWrite };
  HlocFeaturesFile(const std::string& path, Mode mode);
  ~HlocFeaturesFile();
  void Write(const std::string& image_name, const HlocFeatures& features);
  void Commit();   // Finish(), then Publish().
  void Finish();   // Flush, close and sync the temporary file (throws on a write error).
  void Publish();  // Rename it over the final name.
  HlocFeatures Read(const std::string& image_name) const;
  bool Contains(const std::string& image_name) const;

 private:
  HlocFeatures ReadImage(const std::string& image_name) const;
  std::unique_ptr<Hdf5File> file_;
};

class HlocMatchesFile {
 public:
  using Mode = HlocFeaturesFile::Mode;
  HlocMatchesFile(const std::string& path, Mode mode);
  ~HlocMatchesFile();
  void Write(const std::string& name0, const std::string& name1, const HlocMatches& matches);
  void Commit();   // Finish(), then Publish().
  void Finish();
  void Publish();
  // Finds the pair as hloc does: "name0/name1", then reversed, then the old flat
  // "name0_name1" keys. A reversed pair is returned as index pairs already swapped.
  std::optional<std::vector<std::pair<uint32_t, uint32_t>>> ReadPairs(
      const std::string& name0, const std::string& name1, std::vector<float>* scores) const;

 private:
  std::optional<HlocMatches> ReadKey(const std::string& key) const;
  std::unique_ptr<Hdf5File> file_;
};


// Confidence maps W1, W2 of image pairs (`match-pair --confidence_output`, `pairs score
// --confidence_output`), in hloc's layout: per pair the group HlocPairKey(name0, name1) with
// `confidence0` (height0 x width0 float32, row-major over the coarse grid), `confidence1`,
// `image_size0` and `image_size1` (int32 width, height of the original images: a cell covers
// image_size / grid size pixels) and `score` (float64, the pair's co-visibility score).
struct ConfidenceGrid {
  int width = 0, height = 0;  // Coarse grid.
  std::vector<float> values;  // Row-major, width * height.
  int image_width = 0, image_height = 0;
};
struct PairConfidence {
  ConfidenceGrid map0, map1;
  double score = 0;
};

class ConfidenceMapsFile {
 public:
  using Mode = HlocFeaturesFile::Mode;
  ConfidenceMapsFile(const std::string& path, Mode mode);
  ~ConfidenceMapsFile();
  void Write(const std::string& name0, const std::string& name1, const PairConfidence& pair);
  void Commit();  // Writes the file under its final name (until then it is a temporary).
  std::optional<PairConfidence> Read(const std::string& name0, const std::string& name1) const;

 private:
  std::unique_ptr<Hdf5File> file_;
};

// Global descriptors for retrieval in hloc's global-feats.h5 layout (extract_features with
// NetVLAD, OpenIBL, MegaLoc...): per image the group of its name with `global_descriptor`, a
// vector of D floats (float32; hloc's float16 reads too). hloc's pairs_from_retrieval reads
// cgmatch's; cgmatch reads hloc's (`pairs retrieval --global_features`). cgmatch's files also
// carry the root attribute `cgmatch_extractor`: what made the descriptors.
class HlocGlobalFeaturesFile {
 public:
  using Mode = HlocFeaturesFile::Mode;
  HlocGlobalFeaturesFile(const std::string& path, Mode mode);
  ~HlocGlobalFeaturesFile();
  void Write(const std::string& image_name, const std::vector<float>& descriptor);
  void SetExtractor(const std::string& extractor);
  void Commit();  // Writes the file under its final name (until then it is a temporary).
  std::vector<std::string> Names() const;  // Every image with a descriptor, sorted.
  std::vector<float> Read(const std::string& image_name) const;
  std::optional<std::string> Extractor() const;  // Absent in hloc's own files.

 private:
  std::unique_ptr<Hdf5File> file_;
};

}  // namespace cgmatch
