// The network as a MatchSource for the import job: images are read and their backbone
// features cached (least recently used first out, under a memory cap, but always the last two
// images), so each image's backbone runs once per job when its pairs are near each other in
// the list. A cap of 0 caches nothing: both backbones run for every pair.
#pragma once

#include <list>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "db_io/match_source.h"
#include "matcher/matcher.h"

namespace cgmatch {

// The default cap of the per-image backbone feature cache (`--cache_mb`).
constexpr size_t kDefaultFeatureCacheBytes = size_t{2} << 30;

class NetworkMatchSource : public MatchSource {
 public:
  NetworkMatchSource(const Matcher& matcher, std::string image_path, size_t cache_bytes);
  std::vector<RawMatch> Load(const ImagePair& pair) override;
  // The network's own output for the pair (COLMAP convention), with the same cache.
  MatchResult Match(const ImagePair& pair);
  // The pair's co-visibility from the confidence maps alone, with the same cache. When the
  // matcher picks a pair's rotation by co-visibility, the scored turn is kept (an int per
  // scored pair) and a later Match of the pair skips scoring it again (the same result).
  CovisibilityResult Covisibility(const ImagePair& pair);
  size_t num_extracted() const { return num_extracted_; }
  size_t cached_bytes() const { return cached_bytes_; }  // What the cap is held against.
  const std::string& image_path() const { return image_path_; }

 private:
  std::shared_ptr<const ImageFeatures> Features(const std::string& name);
  // Counts a cached image's bytes again (a scale search adds views after Extract).
  void Recount(const std::string& name);
  // Drops the least recently used images until the cap holds (always keeping the last two).
  void EvictOverCap();
  struct Entry {
    std::shared_ptr<const ImageFeatures> features;
    std::list<std::string>::iterator lru;
    size_t counted_bytes = 0;  // Its share of cached_bytes_.
  };
  const Matcher& matcher_;
  std::string image_path_;
  size_t cache_bytes_;
  size_t cached_bytes_ = 0;
  size_t num_extracted_ = 0;
  std::list<std::string> lru_;  // Most recent first.
  std::map<std::string, Entry> cache_;
  std::map<std::pair<std::string, std::string>, int> scored_rotations_;
};

}  // namespace cgmatch
