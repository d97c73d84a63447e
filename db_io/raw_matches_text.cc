#include "db_io/raw_matches_text.h"

#include "db_io/atomic_file.h"
#include "db_io/text_fields.h"

#include <cmath>
#include <set>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace cgmatch {

namespace {

enum class LineKind { kNothing, kPair, kMatch };

// One line of the format: a pair line fills `tokens` with the two names, a match line fills
// `match`; anything else calls fail(why), which throws naming the file and line.
template <typename Fail>
LineKind ParseLine(const std::string& line, std::vector<std::string>* tokens, RawMatch* match, const Fail& fail) {
  if (!SplitFields(line, tokens)) fail("binary data, not a raw matches file");
  if (tokens->empty()) return LineKind::kNothing;
  const std::vector<std::string>& t = *tokens;
  if (t.size() == 2) {
    // Two numbers are a match line cut short (a truncated file, a lost column), not a pair of
    // images named like numbers: image files have extensions.
    const auto is_number = [](const std::string& field) {
      char* end = nullptr;
      std::strtod(field.c_str(), &end);
      return end != field.c_str() && *end == '\0';
    };
    if (is_number(t[0]) && is_number(t[1])) {
      fail("a match line with 2 numbers, expected 5 (x0 y0 x1 y1 score): a line cut short?");
    }
    if (t[0] == t[1]) fail("self-pair '" + t[0] + "'");
    return LineKind::kPair;
  }
  if (t.size() != 5) fail("expected 'name0 name1' or 'x0 y0 x1 y1 score', found " + std::to_string(t.size()) + " fields");
  float v[5];
  for (int i = 0; i < 5; ++i) {
    char* end = nullptr;
    v[i] = std::strtof(t[i].c_str(), &end);
    if (end == t[i].c_str() || *end != '\0' || !std::isfinite(v[i])) fail("'" + t[i] + "' is not a finite number");
  }
  if (v[4] < 0) fail("negative score " + t[4]);
  *match = RawMatchFromColmap(v[0], v[1], v[2], v[3], v[4]);
  return LineKind::kMatch;
}

// Reads the whole stream line by line, checking every line; on_pair(pair, offset, line) at each
// pair line (offset: where its match lines start), on_match for each match line.
template <typename OnPair, typename OnMatch>
void ScanRawMatches(std::istream& in, const std::string& source_name, const OnPair& on_pair, const OnMatch& on_match) {
  std::set<std::pair<std::string, std::string>> seen;
  std::string line;
  int line_number = 0;
  auto fail = [&](const std::string& why) {
    throw RawMatchesParseError(source_name + ":" + std::to_string(line_number) + ": " + why);
  };
  std::vector<std::string> tokens;
  RawMatch match;
  bool in_block = false;
  while (std::getline(in, line)) {
    ++line_number;
    switch (ParseLine(line, &tokens, &match, fail)) {
      case LineKind::kNothing:
        break;
      case LineKind::kPair: {
        const auto key = tokens[0] < tokens[1] ? std::make_pair(tokens[0], tokens[1]) : std::make_pair(tokens[1], tokens[0]);
        if (!seen.insert(key).second) fail("pair '" + tokens[0] + " " + tokens[1] + "' appears twice");
        in_block = true;
        // At the end of a file without a final newline there is no next line (tellg() fails).
        const std::streamoff next = in.eof() ? -1 : static_cast<std::streamoff>(in.tellg());
        on_pair(ImagePair{tokens[0], tokens[1]}, next, line_number);
        break;
      }
      case LineKind::kMatch:
        if (!in_block) fail("match line before the first 'name0 name1' line");
        on_match(match);
        break;
    }
  }
  if (in.bad()) throw RawMatchesParseError(source_name + ": read error");
}

std::ifstream OpenRawMatches(const std::string& path) {
  if (std::filesystem::is_directory(path)) throw RawMatchesParseError(path + ": is a folder, not a raw matches file");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw RawMatchesParseError(path + ": cannot open raw matches file");
  return file;
}

std::vector<PairMatches> ParseStream(std::istream& in, const std::string& source_name) {
  std::vector<PairMatches> blocks;
  ScanRawMatches(
      in, source_name, [&](const ImagePair& pair, std::streamoff, int) { blocks.push_back({pair, {}}); },
      [&](const RawMatch& m) { blocks.back().matches.push_back(m); });
  return blocks;
}

}  // namespace

std::vector<PairMatches> ReadRawMatchesText(const std::string& path) {
  std::ifstream file = OpenRawMatches(path);
  return ParseStream(file, path);
}

std::vector<PairMatches> ParseRawMatchesText(const std::string& text, const std::string& source_name) {
  std::istringstream in(text);
  return ParseStream(in, source_name);
}

struct RawMatchesTextWriter::File {
  explicit File(const std::string& path) : atomic(path) {}
  AtomicFile atomic;
};

RawMatchesTextWriter::RawMatchesTextWriter(const std::string& path)
    : path_(path), file_(std::make_unique<File>(path)) {
  std::fprintf(file_->atomic.stream(), "# cgmatch raw matches: x0 y0 x1 y1 score, COLMAP pixels (first pixel centre 0.5,0.5)\n");
}

RawMatchesTextWriter::~RawMatchesTextWriter() = default;

void RawMatchesTextWriter::Append(const PairMatches& block) {
  CheckNameForTextFormats(block.pair.name0, path_);
  CheckNameForTextFormats(block.pair.name1, path_);
  std::FILE* f = file_->atomic.stream();
  std::fprintf(f, "%s %s\n", block.pair.name0.c_str(), block.pair.name1.c_str());
  for (const auto& m : block.matches) {
    std::fprintf(f, "%.9g %.9g %.9g %.9g %.9g\n", HlocToColmap(m.x0), HlocToColmap(m.y0), HlocToColmap(m.x1),
                 HlocToColmap(m.y1), m.score);
  }
}

void RawMatchesTextWriter::Commit() { file_->atomic.Commit(); }

void WriteRawMatchesText(const std::string& path, const std::vector<PairMatches>& pairs) {
  RawMatchesTextWriter writer(path);
  for (const auto& block : pairs) writer.Append(block);
  writer.Commit();
}

TextMatchSource::TextMatchSource(const std::string& path) : path_(path), file_(OpenRawMatches(path)) {
  // Every line is checked now (a bad line fails before any work); only where each pair's
  // lines start is kept.
  ScanRawMatches(
      file_, path,
      [&](const ImagePair& pair, std::streamoff offset, int line) {
        index_[{pair.name0, pair.name1}] = {offset, line};
        pairs_.push_back(pair);
      },
      [](const RawMatch&) {});
}

std::vector<RawMatch> TextMatchSource::ReadBlock(const Block& block) {
  if (block.offset < 0) return {};  // A pair line without a newline at the end of the file.
  if (!file_.is_open()) {
    file_.open(path_, std::ios::binary);
    if (!file_) throw PairSourceError(path_ + ": cannot reopen raw matches file");
  }
  file_.clear();
  file_.seekg(block.offset);
  std::vector<RawMatch> matches;
  std::vector<std::string> tokens;
  RawMatch match;
  std::string line;
  int line_number = block.line;
  auto fail = [&](const std::string& why) {  // The file changed since it was checked.
    throw PairSourceError(path_ + ":" + std::to_string(line_number) + ": " + why);
  };
  last_lines_.clear();
  while (std::getline(file_, line)) {
    ++line_number;
    const LineKind kind = ParseLine(line, &tokens, &match, fail);
    if (kind == LineKind::kPair) break;
    if (kind == LineKind::kMatch) {
      matches.push_back(match);
      last_lines_.push_back(line_number);
    }
  }
  if (file_.bad()) throw PairSourceError(path_ + ": read error");
  return matches;
}

std::vector<RawMatch> TextMatchSource::Load(const ImagePair& pair) {
  last_pair_ = {pair.name0, pair.name1};
  last_lines_.clear();  // Also when the pair is not in the file (ReadBlock refills it).
  auto it = index_.find({pair.name0, pair.name1});
  if (it != index_.end()) return ReadBlock(it->second);
  it = index_.find({pair.name1, pair.name0});
  if (it == index_.end()) {
    throw PairSourceError(path_ + ": no block for pair '" + pair.name0 + " " + pair.name1 + "'");
  }
  std::vector<RawMatch> swapped = ReadBlock(it->second);
  for (auto& m : swapped) {
    std::swap(m.x0, m.x1);
    std::swap(m.y0, m.y1);
  }
  return swapped;
}

std::string TextMatchSource::Where(const ImagePair& pair, size_t index) const {
  const bool last = (last_pair_.first == pair.name0 && last_pair_.second == pair.name1) ||
                    (last_pair_.first == pair.name1 && last_pair_.second == pair.name0);
  if (!last || index >= last_lines_.size()) return "";
  return path_ + ":" + std::to_string(last_lines_[index]);
}

std::vector<ImagePair> TextMatchSource::Pairs() const { return pairs_; }
TextMatchSources::TextMatchSources(const std::vector<std::string>& paths) {
  if (paths.empty()) throw RawMatchesParseError("no raw matches files given");
  for (const auto& path : paths) {
    files_.push_back(std::make_unique<TextMatchSource>(path));
    files_.back()->Close();  // Thousands of shards must not hold thousands of open files.
    for (const ImagePair& pair : files_.back()->Pairs()) {
      const auto [it, added] = file_of_.emplace(UnorderedPairKey(pair), files_.size() - 1);
      if (!added) {
        throw RawMatchesParseError("pair '" + pair.name0 + " " + pair.name1 + "' is in both " + paths[it->second] + " and " +
                                   path);
      }
    }
  }
}

std::vector<RawMatch> TextMatchSources::Load(const ImagePair& pair) {
  const auto it = file_of_.find(UnorderedPairKey(pair));
  if (it == file_of_.end()) throw PairSourceError("no raw matches file holds pair '" + pair.name0 + " " + pair.name1 + "'");
  if (it->second != open_) files_[open_]->Close();
  open_ = it->second;
  return files_[it->second]->Load(pair);
}

std::string TextMatchSources::Where(const ImagePair& pair, size_t index) const {
  const auto it = file_of_.find(UnorderedPairKey(pair));
  return it == file_of_.end() ? "" : files_[it->second]->Where(pair, index);
}

std::vector<ImagePair> TextMatchSources::Pairs() const {
  std::vector<ImagePair> pairs;
  for (const auto& file : files_) {
    for (const auto& p : file->Pairs()) pairs.push_back(p);
  }
  return pairs;
}

}  // namespace cgmatch
