// hloc's pairs_from_retrieval on given similarity scores: which names are queries and which
// are database images (parse_names), and each query's best database images
// (pairs_from_score_matrix with min_score 0, self-pairs excluded by name).
#pragma once

#include <string>
#include <vector>

#include "db_io/pairs.h"

namespace cgmatch {

// hloc's parse_names: the names of `all` that start with any of `prefixes` (none is an error
// naming `what`), else `list` as given, else all of `all`.
std::vector<std::string> SelectRetrievalNames(const std::vector<std::string>& all,
                                              const std::vector<std::string>& prefixes,
                                              const std::vector<std::string>& list, const std::string& what);

// For each query in order, up to `num_matched` database images by descending score, best
// first: a score below 0 (or NaN) and the query itself (the same name) are never paired. Ties
// go to the earlier database image. scores is row-major, queries x database.
std::vector<ImagePair> PairsFromScoreMatrix(const std::vector<std::string>& queries,
                                            const std::vector<std::string>& database,
                                            const std::vector<float>& scores, int num_matched);

}  // namespace cgmatch
