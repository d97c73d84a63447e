#include "db_io/raw_matches_text.h"

#include "db_io/atomic_file.h"
#include "db_io/text_fields.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace cgmatch {

std::vector<PairMatches> ReadRawMatchesText(const std::string& path) {
  if (std::filesystem::is_directory(path)) throw RawMatchesParseError(path + ": is a folder, not a raw matches file");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw RawMatchesParseError(path + ": cannot open raw matches file");
  std::ostringstream text;
  text << file.rdbuf();
  if (file.bad()) throw RawMatchesParseError(path + ": read error");
  return ParseRawMatchesText(text.str(), path);
}

std::vector<PairMatches> ParseRawMatchesText(const std::string& text, const std::string& source_name) {
  std::istringstream in(text);
  std::vector<PairMatches> blocks;
  std::set<std::pair<std::string, std::string>> seen;
  std::string line;
  int line_number = 0;
  auto fail = [&](const std::string& why) {
    throw RawMatchesParseError(source_name + ":" + std::to_string(line_number) + ": " + why);
  };
  std::vector<std::string> tokens;
  while (std::getline(in, line)) {
    ++line_number;
    if (!SplitFields(line, &tokens)) fail("binary data, not a raw matches file");
    if (tokens.empty()) continue;
    if (tokens.size() == 2) {
      if (tokens[0] == tokens[1]) fail("self-pair '" + tokens[0] + "'");
      const auto key = tokens[0] < tokens[1] ? std::make_pair(tokens[0], tokens[1])
                                             : std::make_pair(tokens[1], tokens[0]);
      if (!seen.insert(key).second) fail("pair '" + tokens[0] + " " + tokens[1] + "' appears twice");
      blocks.push_back({{tokens[0], tokens[1]}, {}});
      continue;
    }
    if (tokens.size() != 5) {
      fail("expected 'name0 name1' or 'x0 y0 x1 y1 score', found " + std::to_string(tokens.size()) +
           " fields");
    }
    if (blocks.empty()) fail("match line before the first 'name0 name1' line");
    float v[5];
    for (int i = 0; i < 5; ++i) {
      char* end = nullptr;
      v[i] = std::strtof(tokens[i].c_str(), &end);
      if (end == tokens[i].c_str() || *end != '\0' || !std::isfinite(v[i])) {
        fail("'" + tokens[i] + "' is not a finite number");
      }
    }
    if (v[4] < 0) fail("negative score " + tokens[4]);
    blocks.back().matches.push_back(RawMatchFromColmap(v[0], v[1], v[2], v[3], v[4]));
  }
  return blocks;
}

void WriteRawMatchesText(const std::string& path, const std::vector<PairMatches>& pairs) {
  AtomicFile file(path);
  std::FILE* f = file.stream();
  std::fprintf(f, "# cgmatch raw matches: x0 y0 x1 y1 score, COLMAP pixels (first pixel centre 0.5,0.5)\n");
  for (const auto& block : pairs) {
    CheckNameForTextFormats(block.pair.name0, path);
    CheckNameForTextFormats(block.pair.name1, path);
    std::fprintf(f, "%s %s\n", block.pair.name0.c_str(), block.pair.name1.c_str());
    for (const auto& m : block.matches) {
      std::fprintf(f, "%.9g %.9g %.9g %.9g %.9g\n", HlocToColmap(m.x0), HlocToColmap(m.y0), HlocToColmap(m.x1),
                   HlocToColmap(m.y1), m.score);
    }
  }
  file.Commit();
}

TextMatchSource::TextMatchSource(const std::string& path) : path_(path), blocks_(ReadRawMatchesText(path)) {
  for (size_t i = 0; i < blocks_.size(); ++i) {
    index_[{blocks_[i].pair.name0, blocks_[i].pair.name1}] = i;
  }
}

std::vector<RawMatch> TextMatchSource::Load(const ImagePair& pair) {
  auto it = index_.find({pair.name0, pair.name1});
  if (it != index_.end()) return blocks_[it->second].matches;
  it = index_.find({pair.name1, pair.name0});
  if (it == index_.end()) {
    throw PairSourceError(path_ + ": no block for pair '" + pair.name0 + " " + pair.name1 + "'");
  }
  std::vector<RawMatch> swapped = blocks_[it->second].matches;
  for (auto& m : swapped) {
    std::swap(m.x0, m.x1);
    std::swap(m.y0, m.y1);
  }
  return swapped;
}

std::vector<ImagePair> TextMatchSource::Pairs() const {
  std::vector<ImagePair> pairs;
  for (const auto& b : blocks_) pairs.push_back(b.pair);
  return pairs;
}

}  // namespace cgmatch
