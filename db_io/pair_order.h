// The order in which a job's pairs are matched and imported, and its split over machines.
//
// An image's keypoints can only be written once every pair of it has been staged (the
// quantizer sums all of an image's matches: db_io/match_import_job.h), so the pairs of an
// image taken far apart keep its staged matches in the database for that long. Matching
// image by image — the images in reverse Cuthill–McKee order over the graph the pairs form,
// each pair when the later of its two images comes — bounds the staged pairs by the graph's
// bandwidth (a covisibility or retrieval graph's is small), whatever the order of the pairs
// file; and a contiguous run of that order is a set of pairs sharing images, which one
// machine's feature cache serves.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "db_io/pairs.h"

namespace cgmatch {

// A permutation of the indices of `pairs`. It depends on the set of pairs (the image names
// break ties), not on their order in the list nor on their orientation.
std::vector<size_t> PairProcessingOrder(const std::vector<ImagePair>& pairs);

// Shard K of N (1-based, "K/N" on the command line) of a job's pairs: the K-th of N contiguous
// runs, as equal as can be, of the job's deduplicated pairs in PairProcessingOrder. The union
// of the N shards is the job.
struct PairShard {
  int index = 1;  // K, in [1, count].
  int count = 1;  // N.
};
PairShard ParsePairShard(const std::string& text);  // "K/N"; throws std::invalid_argument.
std::vector<ImagePair> ShardOfPairs(const std::vector<ImagePair>& pairs, const PairShard& shard);
// The K-th of N contiguous runs of [0, size): [first, last).
std::pair<size_t, size_t> ShardRange(size_t size, const PairShard& shard);

}  // namespace cgmatch
