#include "db_io/sqlite_handle.h"

#include <filesystem>

namespace cgmatch {

SqliteConnection::SqliteConnection(const std::string& path, bool create, int busy_timeout_ms)
    : path_(path) {
  if (!create && !std::filesystem::exists(path)) {
    throw DatabaseError("database does not exist: " + path);
  }
  const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0);
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw DatabaseError("cannot open database " + path + ": " + msg);
  }
  sqlite3_busy_timeout(db_, busy_timeout_ms);
  sqlite3_extended_result_codes(db_, 1);
  // A file that is not a database is only detected on the first read.
  try {
    Execute("SELECT count(*) FROM sqlite_master;");
  } catch (...) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
}

SqliteConnection::~SqliteConnection() {
  if (db_) sqlite3_close_v2(db_);
}

namespace {

// The statement that failed, as one short line: a schema script would otherwise put a
// dozen lines of SQL into the user's error message.
std::string OneLine(const std::string& sql) {
  std::string line;
  for (char c : sql) {
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
    if (c == ' ' && (line.empty() || line.back() == ' ')) continue;
    line += c;
  }
  constexpr size_t kMax = 72;
  if (line.size() > kMax) line = line.substr(0, kMax) + "...";
  return line;
}

}  // namespace

void SqliteConnection::Fail(const std::string& context, int code) const {
  std::string msg = db_ ? sqlite3_errmsg(db_) : "";
  if (msg.empty() || msg == "not an error") msg = sqlite3_errstr(code);
  switch (code & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      msg = "database is locked by another process (" + msg + ")";
      break;
    case SQLITE_READONLY:
      msg = "database is read-only (" + msg + "; check the permissions of the file and its folder)";
      break;
    case SQLITE_FULL:
      msg = "the disk is full (" + msg + "); nothing of this step was written";
      break;
    default:
      break;
  }
  throw DatabaseError(path_ + ": " + msg + " [" + OneLine(context) + "]");
}

void SqliteConnection::Check(int code, const std::string& context) const {
  if (code != SQLITE_OK && code != SQLITE_DONE && code != SQLITE_ROW) Fail(context, code);
}

void SqliteConnection::Execute(const std::string& sql) const {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    sqlite3_free(err);
    Fail(sql, rc);
  }
}

bool SqliteConnection::TableExists(const std::string& table) const {
  SqliteStatement stmt(*this, "SELECT 1 FROM sqlite_master WHERE type='table' AND name=?;");
  stmt.BindText(1, table);
  return stmt.Step();
}

bool SqliteConnection::ColumnExists(const std::string& table, const std::string& column) const {
  SqliteStatement stmt(*this, "SELECT 1 FROM pragma_table_info(?) WHERE name=?;");
  stmt.BindText(1, table);
  stmt.BindText(2, column);
  return stmt.Step();
}

int64_t SqliteConnection::LastInsertRowId() const { return sqlite3_last_insert_rowid(db_); }

std::string SqliteConnection::IntegrityCheck() const {
  SqliteStatement stmt(*this, "PRAGMA integrity_check;");
  std::string result;
  while (stmt.Step()) result += (result.empty() ? "" : "\n") + stmt.ColumnText(0);
  return result;
}

SqliteStatement::SqliteStatement(const SqliteConnection& db, const std::string& sql)
    : db_(db), sql_(sql) {
  db_.Check(sqlite3_prepare_v2(db_.handle(), sql.c_str(), -1, &stmt_, nullptr), "prepare " + sql);
}

SqliteStatement::~SqliteStatement() { sqlite3_finalize(stmt_); }

void SqliteStatement::BindInt64(int index, int64_t value) {
  db_.Check(sqlite3_bind_int64(stmt_, index, value), "bind " + sql_);
}
void SqliteStatement::BindDouble(int index, double value) {
  db_.Check(sqlite3_bind_double(stmt_, index, value), "bind " + sql_);
}
void SqliteStatement::BindText(int index, const std::string& value) {
  db_.Check(sqlite3_bind_text(stmt_, index, value.c_str(), static_cast<int>(value.size()),
                              SQLITE_TRANSIENT),
            "bind " + sql_);
}
void SqliteStatement::BindBlob(int index, const void* data, size_t num_bytes) {
  // An empty vector's data() may be null, which SQLite binds as NULL, not as an empty blob
  // (a pair with no matches would then break NOT NULL columns).
  if (num_bytes == 0) {
    db_.Check(sqlite3_bind_zeroblob(stmt_, index, 0), "bind " + sql_);
    return;
  }
  db_.Check(sqlite3_bind_blob64(stmt_, index, data, num_bytes, SQLITE_TRANSIENT), "bind " + sql_);
}
void SqliteStatement::BindNull(int index) {
  db_.Check(sqlite3_bind_null(stmt_, index), "bind " + sql_);
}

bool SqliteStatement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_.Fail(sql_, rc);
}

void SqliteStatement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

int64_t SqliteStatement::ColumnInt64(int col) const { return sqlite3_column_int64(stmt_, col); }
double SqliteStatement::ColumnDouble(int col) const { return sqlite3_column_double(stmt_, col); }
bool SqliteStatement::ColumnIsNull(int col) const {
  return sqlite3_column_type(stmt_, col) == SQLITE_NULL;
}
std::string SqliteStatement::ColumnText(int col) const {
  const auto* text = sqlite3_column_text(stmt_, col);
  return text ? std::string(reinterpret_cast<const char*>(text),
                            static_cast<size_t>(sqlite3_column_bytes(stmt_, col)))
              : std::string();
}
std::vector<uint8_t> SqliteStatement::ColumnBlob(int col) const {
  const auto* data = static_cast<const uint8_t*>(sqlite3_column_blob(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);
  return data ? std::vector<uint8_t>(data, data + n) : std::vector<uint8_t>();
}

SqliteTransaction::SqliteTransaction(const SqliteConnection& db) : db_(db) {
  db_.Execute("BEGIN IMMEDIATE;");
}

SqliteTransaction::~SqliteTransaction() {
  if (!done_) sqlite3_exec(db_.handle(), "ROLLBACK;", nullptr, nullptr, nullptr);
}

void SqliteTransaction::Commit() {
  db_.Execute("COMMIT;");
  done_ = true;
}

}  // namespace cgmatch
