#include "db_io/pair_order.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>

namespace cgmatch {
namespace {

std::string Name(size_t i) { return "img" + std::to_string(i) + ".jpg"; }

// Images on a line, each with the next `window` (a video, or covisibility along a street).
std::vector<ImagePair> Banded(size_t num_images, size_t window) {
  std::vector<ImagePair> pairs;
  for (size_t i = 0; i < num_images; ++i) {
    for (size_t j = i + 1; j <= i + window && j < num_images; ++j) pairs.push_back({Name(i), Name(j)});
  }
  return pairs;
}

// The most pairs the import job holds staged when it takes the pairs in `order`: a pair stays
// staged until both its images have had all their pairs.
size_t MostStaged(const std::vector<ImagePair>& pairs, const std::vector<size_t>& order) {
  std::map<std::string, size_t> remaining;
  std::map<std::string, std::vector<size_t>> staged_of;
  for (const auto& p : pairs) ++remaining[p.name0], ++remaining[p.name1];
  std::set<size_t> staged;
  size_t most = 0;
  for (size_t k : order) {
    staged.insert(k);
    for (const std::string* name : {&pairs[k].name0, &pairs[k].name1}) {
      staged_of[*name].push_back(k);
      if (--remaining[*name] > 0) continue;
      for (size_t s : staged_of[*name]) {
        if (remaining[pairs[s].name0] == 0 && remaining[pairs[s].name1] == 0) staged.erase(s);
      }
    }
    most = std::max(most, staged.size());
  }
  return most;
}

std::vector<size_t> ListOrder(size_t n) {
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  return order;
}

TEST(PairOrder, IsAPermutationThatIgnoresTheListOrderAndOrientation) {
  std::mt19937 rng(7);
  std::vector<ImagePair> pairs;
  std::set<std::string> keys;
  while (pairs.size() < 300) {
    const size_t a = rng() % 60, b = rng() % 60;
    if (a != b && keys.insert(UnorderedPairKey({Name(a), Name(b)})).second) pairs.push_back({Name(a), Name(b)});
  }
  const auto sequence = [](const std::vector<ImagePair>& list) {
    std::vector<std::string> s;
    for (size_t k : PairProcessingOrder(list)) s.push_back(UnorderedPairKey(list[k]));
    return s;
  };
  const auto reference = sequence(pairs);
  std::vector<size_t> sorted_order = PairProcessingOrder(pairs);
  std::sort(sorted_order.begin(), sorted_order.end());
  EXPECT_EQ(sorted_order, ListOrder(pairs.size()));
  for (int trial = 0; trial < 5; ++trial) {
    std::shuffle(pairs.begin(), pairs.end(), rng);
    for (auto& p : pairs) {
      if (rng() % 2) std::swap(p.name0, p.name1);
    }
    EXPECT_EQ(sequence(pairs), reference) << "trial " << trial;
  }
  EXPECT_TRUE(PairProcessingOrder({}).empty());
}

// What the order is for: a shuffled pairs file keeps almost every pair staged until the end;
// the processing order keeps a band of the graph's width, the same for 400 and 2,000 images.
TEST(PairOrder, StagedPairsStayWithinTheBandWhateverTheFileOrder) {
  std::mt19937 rng(3);
  size_t most_small = 0;
  for (size_t num_images : {400u, 2000u}) {
    std::vector<ImagePair> pairs = Banded(num_images, 5);
    std::shuffle(pairs.begin(), pairs.end(), rng);
    const size_t shuffled = MostStaged(pairs, ListOrder(pairs.size()));
    const size_t ordered = MostStaged(pairs, PairProcessingOrder(pairs));
    EXPECT_GT(shuffled, pairs.size() / 2) << num_images;
    EXPECT_LE(ordered, 5u * 5u) << num_images;
    if (num_images == 400u) {
      most_small = ordered;
    } else {
      EXPECT_EQ(ordered, most_small);
    }
  }
}

// Every split of lists of every size: contiguous runs of the processing order, sizes within
// one of each other, together the deduplicated job.
TEST(PairOrder, ShardsAreContiguousRunsOfTheProcessingOrder) {
  for (size_t n : {0u, 1u, 2u, 5u, 12u, 30u}) {
    std::vector<ImagePair> pairs = Banded(n, 3);
    pairs.insert(pairs.end(), pairs.begin(), pairs.begin() + static_cast<std::ptrdiff_t>(std::min<size_t>(2, pairs.size())));
    const std::vector<ImagePair> unique = DeduplicatePairs(pairs);
    std::vector<ImagePair> ordered;
    for (size_t k : PairProcessingOrder(unique)) ordered.push_back(unique[k]);
    for (int count = 1; count <= 7; ++count) {
      std::vector<ImagePair> joined;
      size_t smallest = ordered.size(), largest = 0;
      for (int k = 1; k <= count; ++k) {
        const auto shard = ShardOfPairs(pairs, {k, count});
        joined.insert(joined.end(), shard.begin(), shard.end());
        smallest = std::min(smallest, shard.size());
        largest = std::max(largest, shard.size());
      }
      EXPECT_EQ(joined, ordered) << n << " images, " << count << " shards";
      EXPECT_LE(largest - smallest, 1u);
    }
  }
  EXPECT_EQ(ParsePairShard("2/8").index, 2);
  EXPECT_EQ(ParsePairShard("2/8").count, 8);
  for (const char* bad : {"0/3", "4/3", "3", "1/0", "a/b", "1/3x", "-1/3", ""}) {
    EXPECT_THROW(ParsePairShard(bad), std::invalid_argument) << bad;
  }
}

}  // namespace
}  // namespace cgmatch
