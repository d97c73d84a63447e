#include "db_io/pair_order.h"

#include <algorithm>
#include <deque>
#include <map>
#include <stdexcept>
#include <tuple>

namespace cgmatch {

std::vector<size_t> PairProcessingOrder(const std::vector<ImagePair>& pairs) {
  // Images numbered by name, so that nothing below depends on the list's order.
  std::map<std::string, size_t> id;
  for (const auto& p : pairs) id.try_emplace(p.name0, 0), id.try_emplace(p.name1, 0);
  size_t next = 0;
  for (auto& [name, i] : id) i = next++;
  std::vector<std::vector<size_t>> neighbours(id.size());
  std::vector<std::pair<size_t, size_t>> ends(pairs.size());
  for (size_t k = 0; k < pairs.size(); ++k) {
    const size_t a = id.at(pairs[k].name0), b = id.at(pairs[k].name1);
    ends[k] = {a, b};
    neighbours[a].push_back(b);
    neighbours[b].push_back(a);
  }
  // Cuthill–McKee: breadth first from a least-connected image of each component, neighbours
  // in order of degree (then name); reversed, which shrinks the profile further.
  const auto fewer = [&](size_t a, size_t b) {
    return std::make_pair(neighbours[a].size(), a) < std::make_pair(neighbours[b].size(), b);
  };
  for (auto& n : neighbours) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  for (auto& n : neighbours) std::sort(n.begin(), n.end(), fewer);
  std::vector<size_t> starts(id.size());
  for (size_t i = 0; i < starts.size(); ++i) starts[i] = i;
  std::sort(starts.begin(), starts.end(), fewer);
  std::vector<size_t> order;
  std::vector<bool> seen(id.size(), false);
  for (size_t start : starts) {
    if (seen[start]) continue;
    std::deque<size_t> queue{start};
    seen[start] = true;
    while (!queue.empty()) {
      const size_t image = queue.front();
      queue.pop_front();
      order.push_back(image);
      for (size_t n : neighbours[image]) {
        if (!seen[n]) seen[n] = true, queue.push_back(n);
      }
    }
  }
  std::vector<size_t> position(id.size());
  for (size_t i = 0; i < order.size(); ++i) position[order[order.size() - 1 - i]] = i;
  // Each pair when the later of its images comes; among those, by the earlier one.
  std::vector<size_t> result(pairs.size());
  for (size_t k = 0; k < result.size(); ++k) result[k] = k;
  const auto key = [&](size_t k) {
    const size_t a = position[ends[k].first], b = position[ends[k].second];
    return std::make_tuple(std::max(a, b), std::min(a, b), k);
  };
  std::sort(result.begin(), result.end(), [&](size_t x, size_t y) { return key(x) < key(y); });
  return result;
}

PairShard ParsePairShard(const std::string& text) {
  const auto slash = text.find('/');
  PairShard shard;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    size_t used0 = 0, used1 = 0;
    shard.index = std::stoi(text.substr(0, slash), &used0);
    shard.count = std::stoi(text.substr(slash + 1), &used1);
    if (used0 != slash || used1 != text.size() - slash - 1) throw std::invalid_argument("trailing text");
  } catch (const std::logic_error&) {
    throw std::invalid_argument("shard '" + text + "': expected K/N, e.g. 2/8");
  }
  if (shard.count < 1 || shard.index < 1 || shard.index > shard.count) {
    throw std::invalid_argument("shard '" + text + "': K/N needs 1 <= K <= N");
  }
  return shard;
}

std::pair<size_t, size_t> ShardRange(size_t size, const PairShard& shard) {
  const size_t k = static_cast<size_t>(shard.index - 1), c = static_cast<size_t>(shard.count);
  return {k * size / c, (k + 1) * size / c};
}

std::vector<ImagePair> ShardOfPairs(const std::vector<ImagePair>& pairs, const PairShard& shard) {
  const std::vector<ImagePair> unique = DeduplicatePairs(pairs);
  const std::vector<size_t> order = PairProcessingOrder(unique);
  const auto [first, last] = ShardRange(order.size(), shard);
  std::vector<ImagePair> run;
  for (size_t i = first; i < last; ++i) run.push_back(unique[order[i]]);
  return run;
}

}  // namespace cgmatch
