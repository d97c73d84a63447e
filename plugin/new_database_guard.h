// A database that a failed command created is not left behind.
#pragma once

#include <exception>
#include <filesystem>
#include <string>

#include "db_io/colmap_database.h"
#include "db_io/sqlite_handle.h"

namespace cgmatch {

// Removes the database that a command created when the command fails before a match job
// committed any pair: a failed first run (a bad pairs file or model, unreadable images, a
// wrong flag found late) leaves no empty database behind, while a run that committed pairs
// keeps them for --resume. Declare it before the ColmapDatabase, so that it runs after the
// database is closed, and hand it the database once opened: only a database that this
// command created is removed, never one that another process created at the same moment.
class NewDatabaseGuard {
 public:
  explicit NewDatabaseGuard(std::string path) : path_(std::move(path)) {}
  void Watch(const ColmapDatabase& db) { created_ = db.created(); }
  ~NewDatabaseGuard() {
    if (!created_ || std::uncaught_exceptions() == 0) return;
    bool has_progress = false;
    try {
      SqliteConnection db(path_, /*create=*/false);
      // A match job's committed pairs, or an hloc import's committed images.
      for (const char* table : {"cgmatch_pair_state", "keypoints"}) {
        if (!db.TableExists(table)) continue;
        SqliteStatement count(db, std::string("SELECT count(*) FROM ") + table + ";");
        has_progress = has_progress || (count.Step() && count.ColumnInt64(0) > 0);
      }
    } catch (...) {
      // Not even a readable database (e.g. the disk filled before the schema was written):
      // nothing in it to keep.
    }
    if (has_progress) return;
    std::error_code ignored;
    for (const char* suffix : {"", "-journal", "-wal", "-shm"}) std::filesystem::remove(path_ + suffix, ignored);
  }

 private:
  std::string path_;
  bool created_ = false;
};

}  // namespace cgmatch
