#include "db_io/covisibility_scores.h"

#include <stdexcept>

#include "db_io/sqlite_handle.h"

namespace cgmatch {

CovisibilityScores::CovisibilityScores(ColmapDatabase* db, const std::string& scorer, Stored stored)
    : db_(db), scorer_(scorer) {
  SqliteConnection& c = db_->connection();
  SqliteTransaction transaction(c);
  c.Execute(
      "CREATE TABLE IF NOT EXISTS cgmatch_covisibility (pair_id INTEGER PRIMARY KEY NOT NULL, score REAL NOT NULL);"
      "CREATE TABLE IF NOT EXISTS cgmatch_covisibility_scorer (scorer TEXT NOT NULL);");
  if (stored == Stored::kReplace) c.Execute("DELETE FROM cgmatch_covisibility; DELETE FROM cgmatch_covisibility_scorer;");
  {
    SqliteStatement read(c, "SELECT scorer FROM cgmatch_covisibility_scorer;");
    if (read.Step()) {
      const std::string stored = read.ColumnText(0);
      if (stored != scorer_) {
        throw std::runtime_error(db_->path() + ": its co-visibility scores come from another scorer (" + stored +
                                 "), not " + scorer_ + "; give --overwrite to score the pairs again");
      }
    } else {
      SqliteStatement insert(c, "INSERT INTO cgmatch_covisibility_scorer (scorer) VALUES (?1);");
      insert.BindText(1, scorer_);
      insert.Step();
    }
  }
  transaction.Commit();
}

std::map<pair_id_t, double> CovisibilityScores::ReadAll() const {
  std::map<pair_id_t, double> scores;
  SqliteStatement read(db_->connection(), "SELECT pair_id, score FROM cgmatch_covisibility;");
  while (read.Step()) scores[static_cast<pair_id_t>(read.ColumnInt64(0))] = read.ColumnDouble(1);
  return scores;
}

void CovisibilityScores::Write(const std::vector<std::pair<pair_id_t, double>>& scores) {
  SqliteTransaction transaction(db_->connection());
  {
    SqliteStatement insert(db_->connection(),
                           "INSERT OR REPLACE INTO cgmatch_covisibility (pair_id, score) VALUES (?1, ?2);");
    for (const auto& [pair_id, score] : scores) {
      insert.Reset();
      insert.BindInt64(1, static_cast<int64_t>(pair_id));
      insert.BindDouble(2, score);
      insert.Step();
    }
  }
  transaction.Commit();
}

}  // namespace cgmatch
