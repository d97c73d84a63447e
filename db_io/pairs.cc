#include "db_io/pairs.h"

#include "db_io/atomic_file.h"
#include "db_io/text_fields.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

namespace cgmatch {
namespace {

}  // namespace

std::string UnorderedPairKey(const ImagePair& p) {
  return p.name0 < p.name1 ? p.name0 + '\n' + p.name1 : p.name1 + '\n' + p.name0;
}

// As hloc reads a pairs file: parse_retrieval groups the pairs by their first image (in the
// order of first appearance), then find_unique_new_pairs keeps the first orientation of each
// pair in that order. The orientation decides hloc's matches0 and its pair order.
std::vector<ImagePair> DeduplicatePairs(const std::vector<ImagePair>& pairs) {
  std::vector<std::string> firsts;
  std::unordered_map<std::string, std::vector<size_t>> by_first;
  for (size_t i = 0; i < pairs.size(); ++i) {
    auto& group = by_first[pairs[i].name0];
    if (group.empty()) firsts.push_back(pairs[i].name0);
    group.push_back(i);
  }
  std::unordered_set<std::string> seen;
  std::vector<ImagePair> unique;
  for (const auto& first : firsts) {
    for (size_t i : by_first.at(first)) {
      if (seen.insert(UnorderedPairKey(pairs[i])).second) unique.push_back(pairs[i]);
    }
  }
  return unique;
}

std::vector<ImagePair> ParsePairsText(const std::string& text, const std::string& source_name,
                                      const std::set<std::string>& known_names) {
  std::vector<ImagePair> pairs;
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  auto fail = [&](const std::string& why) {
    throw PairsParseError(source_name + ":" + std::to_string(line_number) + ": " + why);
  };
  while (std::getline(in, line)) {
    ++line_number;
    std::vector<std::string> tokens;
    if (!SplitFields(line, &tokens)) fail("binary data, not a pairs list");
    if (tokens.empty()) continue;
    if (tokens.size() != 2) {
      fail("expected two image names, found " + std::to_string(tokens.size()) + " fields");
    }
    if (tokens[0] == tokens[1]) fail("self-pair '" + tokens[0] + "'");
    if (!known_names.empty()) {
      for (const auto& name : tokens) {
        if (!known_names.count(name)) fail("unknown image '" + name + "'");
      }
    }
    pairs.push_back({tokens[0], tokens[1]});
  }
  if (in.bad()) throw PairsParseError(source_name + ": read error");
  return DeduplicatePairs(pairs);
}

std::vector<ImagePair> ReadPairsFile(const std::string& path, const std::set<std::string>& known_names) {
  if (std::filesystem::is_directory(path)) throw PairsParseError(path + ": is a folder, not a pairs file");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw PairsParseError(path + ": cannot open pairs file");
  std::ostringstream text;
  text << file.rdbuf();
  return ParsePairsText(text.str(), path, known_names);
}

void WritePairsFile(const std::string& path, const std::vector<ImagePair>& pairs) {
  AtomicFile file(path);
  for (const auto& p : pairs) {
    CheckNameForTextFormats(p.name0, path);
    CheckNameForTextFormats(p.name1, path);
    file.Write(p.name0 + ' ' + p.name1 + '\n');
  }
  file.Commit();
}

std::vector<ImagePair> ExhaustivePairs(const std::vector<std::string>& names) {
  std::vector<ImagePair> pairs;
  for (size_t i = 0; i < names.size(); ++i) {
    for (size_t j = i + 1; j < names.size(); ++j) pairs.push_back({names[i], names[j]});
  }
  return DeduplicatePairs(pairs);
}

std::vector<ImagePair> SequentialPairs(const std::vector<std::string>& names, int window) {
  if (window < 1) throw std::invalid_argument("sequential window must be >= 1");
  std::vector<std::string> sorted = names;
  std::sort(sorted.begin(), sorted.end());
  std::vector<ImagePair> pairs;
  for (size_t i = 0; i < sorted.size(); ++i) {
    for (size_t j = i + 1; j < sorted.size() && j <= i + static_cast<size_t>(window); ++j) {
      pairs.push_back({sorted[i], sorted[j]});
    }
  }
  return DeduplicatePairs(pairs);
}

std::vector<ImagePair> CovisibilityPairs(const std::vector<ImageObservations>& images, int num_matched) {
  if (num_matched < 1) throw std::invalid_argument("covisibility num_matched must be >= 1");
  std::unordered_map<uint64_t, std::vector<size_t>> observers;
  for (size_t i = 0; i < images.size(); ++i) {
    std::vector<uint64_t> ids = images[i].point3D_ids;
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    for (uint64_t id : ids) observers[id].push_back(i);
  }
  std::vector<ImagePair> pairs;
  for (size_t i = 0; i < images.size(); ++i) {
    std::map<size_t, int> shared;
    std::vector<uint64_t> ids = images[i].point3D_ids;
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    for (uint64_t id : ids) {
      for (size_t j : observers[id]) {
        if (j != i) ++shared[j];
      }
    }
    std::vector<std::pair<int, size_t>> ranked;
    for (const auto& [j, count] : shared) ranked.push_back({count, j});
    std::sort(ranked.begin(), ranked.end(), [&](const auto& a, const auto& b) {
      if (a.first != b.first) return a.first > b.first;
      return images[a.second].name < images[b.second].name;
    });
    for (size_t k = 0; k < ranked.size() && k < static_cast<size_t>(num_matched); ++k) {
      pairs.push_back({images[i].name, images[ranked[k].second].name});
    }
  }
  return DeduplicatePairs(pairs);
}

void PairSelection::Check() const {
  if (!std::isfinite(min_score)) throw std::invalid_argument("min_covisibility must be a number");
  if (keep_top_k < 0) throw std::invalid_argument("keep_top_k must be >= 0");
}

std::vector<ImagePair> SelectScoredPairs(const std::vector<ImagePair>& pairs, const std::vector<double>& scores,
                                         const PairSelection& selection) {
  selection.Check();
  if (scores.size() != pairs.size()) throw std::invalid_argument("SelectScoredPairs: one score per pair");
  std::vector<bool> keep(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) keep[i] = scores[i] >= selection.min_score;
  if (selection.keep_top_k > 0) {
    std::map<std::string, std::vector<size_t>> of_image;
    for (size_t i = 0; i < pairs.size(); ++i) {
      if (!keep[i]) continue;
      of_image[pairs[i].name0].push_back(i);
      if (pairs[i].name1 != pairs[i].name0) of_image[pairs[i].name1].push_back(i);
    }
    std::vector<bool> top(pairs.size(), false);
    for (auto& [name, indices] : of_image) {
      std::stable_sort(indices.begin(), indices.end(), [&](size_t a, size_t b) { return scores[a] > scores[b]; });
      for (size_t k = 0; k < indices.size() && k < static_cast<size_t>(selection.keep_top_k); ++k) top[indices[k]] = true;
    }
    for (size_t i = 0; i < pairs.size(); ++i) keep[i] = keep[i] && top[i];
  }
  std::vector<ImagePair> kept;
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (keep[i]) kept.push_back(pairs[i]);
  }
  return kept;
}

}  // namespace cgmatch
