// The co-visibility scores of a match job's pre-pass (`match --min_covisibility`,
// `--keep_top_k`), kept in the job's database so that a resumed job scores only the pairs it
// had not scored: table cgmatch_covisibility (COLMAP's pair_id, score) and, in
// cgmatch_covisibility_scorer, what scored them. Scores from another scorer (other weights,
// config or network size) are refused, not mixed.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "db_io/blob.h"
#include "db_io/colmap_database.h"

namespace cgmatch {

class CovisibilityScores {
 public:
  // Creates the tables if missing. kKeep throws std::runtime_error naming the database when
  // its scores come from another scorer than `scorer`; kReplace drops every stored score
  // first (a job run with --overwrite).
  enum class Stored { kKeep, kReplace };
  CovisibilityScores(ColmapDatabase* db, const std::string& scorer, Stored stored = Stored::kKeep);
  // Every stored score by pair_id (unordered pairs: pair_id is).
  std::map<pair_id_t, double> ReadAll() const;
  // One transaction: all of them or none.
  void Write(const std::vector<std::pair<pair_id_t, double>>& scores);

 private:
  ColmapDatabase* db_;
  std::string scorer_;
};

}  // namespace cgmatch
