// A database that a failed command created is not left behind.
#pragma once

#include <exception>
#include <filesystem>
#include <string>

#include "db_io/colmap_database.h"

namespace cgmatch {

// Removes the database that a command created when the command fails before a match job
// committed any pair: a failed first run (a bad pairs file or model, unreadable images, a
// wrong flag found late) leaves no empty database behind, while a run that committed pairs
// keeps them for --resume. Declare it before the ColmapDatabase, so that it runs after the
// database is closed.
class NewDatabaseGuard {
 public:
  explicit NewDatabaseGuard(std::string path) : path_(std::move(path)), created_(!std::filesystem::exists(path_)) {}
  ~NewDatabaseGuard() {
    if (!created_ || std::uncaught_exceptions() == 0) return;
    try {
      {
        ColmapDatabase db(path_, ColmapDatabase::Mode::kOpenExisting);
        if (db.connection().TableExists("cgmatch_pair_state") && db.CountRows("cgmatch_pair_state") > 0) return;
      }
      for (const char* suffix : {"", "-journal", "-wal", "-shm"}) std::filesystem::remove(path_ + suffix);
    } catch (...) {
      // Leave whatever is there; the command's own error is the one to report.
    }
  }

 private:
  std::string path_;
  bool created_;
};

}  // namespace cgmatch
