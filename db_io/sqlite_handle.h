// Thin RAII layer over the SQLite C API: a connection, prepared statements and
// transactions, with errors that name the database file and the SQL that failed.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace cgmatch {

// Every database error carries the file path so a user knows which file is at fault.
class DatabaseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class SqliteConnection;

class SqliteStatement {
 public:
  SqliteStatement(const SqliteConnection& db, const std::string& sql);
  ~SqliteStatement();
  SqliteStatement(const SqliteStatement&) = delete;
  SqliteStatement& operator=(const SqliteStatement&) = delete;

  // Bind helpers take 1-based indices as SQLite does.
  void BindInt64(int index, int64_t value);
  void BindDouble(int index, double value);
  void BindText(int index, const std::string& value);
  void BindBlob(int index, const void* data, size_t num_bytes);
  void BindNull(int index);

  // Returns true while a row is available; false when done.
  bool Step();
  void Reset();

  int64_t ColumnInt64(int col) const;
  double ColumnDouble(int col) const;
  std::string ColumnText(int col) const;
  std::vector<uint8_t> ColumnBlob(int col) const;
  bool ColumnIsNull(int col) const;

 private:
  const SqliteConnection& db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

class SqliteConnection {
 public:
  // Opens (and with `create` creates) the file. Waits up to busy_timeout_ms for locks
  // held by other processes before reporting the database as locked.
  SqliteConnection(const std::string& path, bool create, int busy_timeout_ms = 5000);
  ~SqliteConnection();
  SqliteConnection(const SqliteConnection&) = delete;
  SqliteConnection& operator=(const SqliteConnection&) = delete;

  void Execute(const std::string& sql) const;
  bool TableExists(const std::string& table) const;
  bool ColumnExists(const std::string& table, const std::string& column) const;
  int64_t LastInsertRowId() const;
  std::string IntegrityCheck() const;

  const std::string& path() const { return path_; }
  sqlite3* handle() const { return db_; }

  // Throws DatabaseError with the path, the context and SQLite's own message.
  [[noreturn]] void Fail(const std::string& context, int code) const;
  void Check(int code, const std::string& context) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

// BEGIN IMMEDIATE on construction, ROLLBACK on destruction unless Commit() was called,
// so an exception or a kill in the middle never leaves half of a unit of work behind.
class SqliteTransaction {
 public:
  explicit SqliteTransaction(const SqliteConnection& db);
  ~SqliteTransaction();
  SqliteTransaction(const SqliteTransaction&) = delete;
  SqliteTransaction& operator=(const SqliteTransaction&) = delete;
  void Commit();

 private:
  const SqliteConnection& db_;
  bool done_ = false;
};

}  // namespace cgmatch
