// The raw-matches text format of `cgmatch import-matches` and `cgmatch match-pair`:
//
//   # comments and blank lines are allowed
//   name0 name1            <- starts the block of a pair
//   x0 y0 x1 y1 score      <- one match per line, COLMAP pixel coordinates
//
// Coordinates follow COLMAP: the centre of the first pixel is (0.5, 0.5).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "db_io/match_source.h"

namespace cgmatch {

struct PairMatches {
  ImagePair pair;
  std::vector<RawMatch> matches;
};

// Parses the whole file; errors name the file and line. A pair given twice is an error.
std::vector<PairMatches> ReadRawMatchesText(const std::string& path);
void WriteRawMatchesText(const std::string& path, const std::vector<PairMatches>& pairs);

class TextMatchSource : public MatchSource {
 public:
  explicit TextMatchSource(const std::string& path);
  std::vector<RawMatch> Load(const ImagePair& pair) override;
  // The pairs in file order.
  std::vector<ImagePair> Pairs() const;

 private:
  std::string path_;
  std::vector<PairMatches> blocks_;
  std::map<std::pair<std::string, std::string>, size_t> index_;
};

}  // namespace cgmatch
