// The raw-matches text format of `cgmatch import-matches` and `cgmatch match-pair`:
//
//   # comments and blank lines are allowed
//   name0 name1            <- starts the block of a pair
//   x0 y0 x1 y1 score      <- one match per line, COLMAP pixel coordinates
//
// Coordinates in the file follow COLMAP: the centre of the first pixel is (0.5, 0.5). In
// memory they are RawMatch's (hloc's convention); reading and writing convert.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "db_io/match_source.h"

namespace cgmatch {

struct PairMatches {
  ImagePair pair;
  std::vector<RawMatch> matches;
};

class RawMatchesParseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses the whole file; errors (RawMatchesParseError) name the file and line. A pair given
// twice is an error; a pair with no match lines is a pair with zero matches.
std::vector<PairMatches> ReadRawMatchesText(const std::string& path);
std::vector<PairMatches> ParseRawMatchesText(const std::string& text, const std::string& source_name);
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
