// Image pair lists: hloc/COLMAP text files (`name0 name1` per line) and the generators
// hloc offers (exhaustive, sequential, covisibility in a reference model).
#pragma once

#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace cgmatch {

struct ImagePair {
  std::string name0;
  std::string name1;
  bool operator==(const ImagePair& o) const { return name0 == o.name0 && name1 == o.name1; }
};

class PairsParseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The same text for (a, b) and (b, a): a pair's identity whatever its orientation.
std::string UnorderedPairKey(const ImagePair& pair);

// Removes repeated pairs, treating (a, b) and (b, a) as the same pair; the first
// occurrence wins, so the order of the list is kept.
std::vector<ImagePair> DeduplicatePairs(const std::vector<ImagePair>& pairs);

// Parses a pairs file: one pair per line, fields separated by whitespace, '#' starts a
// comment, blank lines allowed. A line with other than two names, a self-pair, or a name
// not in `known_names` (when non-empty) is an error naming file and line. Duplicates are
// removed as DeduplicatePairs does.
std::vector<ImagePair> ReadPairsFile(const std::string& path, const std::set<std::string>& known_names);
std::vector<ImagePair> ParsePairsText(const std::string& text, const std::string& source_name,
                                      const std::set<std::string>& known_names);
void WritePairsFile(const std::string& path, const std::vector<ImagePair>& pairs);

// Every unordered pair, in the order of `names`.
std::vector<ImagePair> ExhaustivePairs(const std::vector<std::string>& names);
// Each image with the next `window` images of the sorted list (a video or a capture sequence).
std::vector<ImagePair> SequentialPairs(const std::vector<std::string>& names, int window);

// An image of a reference model with the ids of the 3D points it observes.
struct ImageObservations {
  std::string name;
  std::vector<uint64_t> point3D_ids;
};
// hloc's pairs_from_covisibility: for each image, the `num_matched` images that share the
// most 3D points with it (ties by name); pairs without a shared point are not formed.
std::vector<ImagePair> CovisibilityPairs(const std::vector<ImageObservations>& images, int num_matched);

// Which scored pairs to keep (`match --min_covisibility T --keep_top_k K`, `pairs prune`):
// a pair stays when its score is at least min_score and, with keep_top_k > 0, when it is among
// the keep_top_k best-scored pairs of either of its images (ties by the pairs' order). Returns
// the kept pairs in their given order. scores[i] belongs to pairs[i].
struct PairSelection {
  double min_score = 0;
  int keep_top_k = 0;  // 0: no per-image cap.
  void Check() const;
};
std::vector<ImagePair> SelectScoredPairs(const std::vector<ImagePair>& pairs, const std::vector<double>& scores,
                                         const PairSelection& selection);

}  // namespace cgmatch
