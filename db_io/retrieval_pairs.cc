#include "db_io/retrieval_pairs.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace cgmatch {

std::vector<std::string> SelectRetrievalNames(const std::vector<std::string>& all,
                                              const std::vector<std::string>& prefixes,
                                              const std::vector<std::string>& list, const std::string& what) {
  if (!prefixes.empty()) {
    std::vector<std::string> names;
    for (const auto& name : all) {
      if (std::any_of(prefixes.begin(), prefixes.end(),
                      [&](const std::string& p) { return name.compare(0, p.size(), p) == 0; })) {
        names.push_back(name);
      }
    }
    if (names.empty()) throw std::invalid_argument("no " + what + " image starts with the given prefix");
    return names;
  }
  if (!list.empty()) return list;
  return all;
}

std::vector<ImagePair> PairsFromScoreMatrix(const std::vector<std::string>& queries,
                                            const std::vector<std::string>& database,
                                            const std::vector<float>& scores, int num_matched) {
  if (num_matched < 1) throw std::invalid_argument("num_matched must be at least 1");
  if (scores.size() != queries.size() * database.size()) {
    throw std::invalid_argument("PairsFromScoreMatrix: scores are not queries x database");
  }
  std::vector<ImagePair> pairs;
  std::vector<size_t> order(database.size());
  for (size_t q = 0; q < queries.size(); ++q) {
    const float* row = scores.data() + q * database.size();
    order.clear();
    for (size_t d = 0; d < database.size(); ++d) {
      // min_score=0 and the self-match mask of hloc; !(s >= 0) also drops NaN.
      if (row[d] >= 0 && database[d] != queries[q]) order.push_back(d);
    }
    const size_t keep = std::min(order.size(), static_cast<size_t>(num_matched));
    std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(keep), order.end(),
                      [&](size_t a, size_t b) { return row[a] > row[b] || (row[a] == row[b] && a < b); });
    for (size_t k = 0; k < keep; ++k) pairs.push_back({queries[q], database[order[k]]});
  }
  return pairs;
}

}  // namespace cgmatch
