// The raw-matches text format of `cgmatch import-matches` and `cgmatch match-pair`:
//
//   # comments and blank lines are allowed
//   name0 name1            <- starts the block of a pair
//   x0 y0 x1 y1 score      <- one match per line, COLMAP pixel coordinates
//
// Coordinates in the file follow COLMAP: the centre of the first pixel is (0.5, 0.5). In
// memory they are RawMatch's (hloc's convention); reading and writing convert.
#pragma once

#include <fstream>
#include <map>
#include <memory>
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

// Writes the format block by block (nothing held in memory) under a temporary name; Commit()
// renames it into place, so a killed writer leaves no partial file under `path`.
class RawMatchesTextWriter {
 public:
  explicit RawMatchesTextWriter(const std::string& path);
  ~RawMatchesTextWriter();
  void Append(const PairMatches& block);
  void Commit();

 private:
  std::string path_;
  struct File;
  std::unique_ptr<File> file_;
};

// A raw-matches file as a MatchSource, streamed: the constructor checks every line and keeps
// only where each pair's lines start, Load() reads that pair's lines again, so memory holds the
// pairs' names, not their matches (an Aachen-size file has hundreds of millions of lines).
class TextMatchSource : public MatchSource {
 public:
  explicit TextMatchSource(const std::string& path);  // Throws RawMatchesParseError.
  std::vector<RawMatch> Load(const ImagePair& pair) override;
  std::string Where(const ImagePair& pair, size_t index) const override;
  // The pairs in file order.
  std::vector<ImagePair> Pairs() const;
  // Closes the file until the next Load() (a job over many files keeps one open).
  void Close() { file_.close(); }

 private:
  struct Block {
    std::streamoff offset = 0;  // The first line after the pair line; -1: the pair line ends the file.
    int line = 0;               // The pair line's number.
  };
  std::vector<RawMatch> ReadBlock(const Block& block);
  std::string path_;
  std::pair<std::string, std::string> last_pair_;  // The pair Load() read last (either order).
  std::vector<int> last_lines_;                    // Its match lines' numbers.
  std::ifstream file_;
  std::vector<ImagePair> pairs_;
  std::map<std::pair<std::string, std::string>, Block> index_;
};

// Several raw-matches files (the shards of one job) as one source: each pair is read from the
// file that holds it; a pair in two files is an error naming both.
class TextMatchSources : public MatchSource {
 public:
  explicit TextMatchSources(const std::vector<std::string>& paths);
  std::vector<RawMatch> Load(const ImagePair& pair) override;
  std::string Where(const ImagePair& pair, size_t index) const override;
  std::vector<ImagePair> Pairs() const;  // File by file, each in file order.

 private:
  std::vector<std::unique_ptr<TextMatchSource>> files_;
  std::map<std::string, size_t> file_of_;  // By UnorderedPairKey.
  size_t open_ = 0;  // The one file that may be open.
};

}  // namespace cgmatch
