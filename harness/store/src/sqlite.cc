#include "stereohil/store/sqlite.h"

#include <sqlite3.h>

#include <cstdio>
#include <utility>

#include <fmt/format.h>

namespace stereohil::store::sql {

namespace {

std::string describe(sqlite3* db, int rc) {
  // The connection's message is more specific than the generic code string, but only when the
  // last API call on it is the one that failed (sqlite3_errcode agrees with rc).
  std::string detail;
  if (db != nullptr && sqlite3_extended_errcode(db) == rc) {
    detail = sqlite3_errmsg(db);
  } else {
    detail = sqlite3_errstr(rc);
  }
  if ((rc & 0xff) == SQLITE_NOTADB) {
    return fmt::format("not a SQLite database ({})", detail);
  }
  return detail;
}

std::string abbreviate(std::string_view sql) {
  constexpr std::size_t kMax = 80;
  std::string s;
  s.reserve(std::min(sql.size(), kMax + 3));
  for (char c : sql) {
    if (s.size() >= kMax) {
      s += "...";
      break;
    }
    bool space = c == '\n' || c == '\t' || c == '\r' || c == ' ';
    if (space && (s.empty() || s.back() == ' ')) continue;
    s += space ? ' ' : c;
  }
  return s;
}

}  // namespace

Database::Database(std::string path, Mode mode) : path_(std::move(path)) {
  int flags = SQLITE_OPEN_EXRESCODE;
  switch (mode) {
    case Mode::ReadWriteCreate: flags |= SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE; break;
    case Mode::ReadWrite: flags |= SQLITE_OPEN_READWRITE; break;
    case Mode::ReadOnly: flags |= SQLITE_OPEN_READONLY; break;
  }
  int rc = sqlite3_open_v2(path_.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = describe(db_, rc);
    sqlite3_close_v2(db_);  // a handle is returned even on failure and must be released
    db_ = nullptr;
    throw StoreError(fmt::format("{}: cannot open database: {}", path_, msg));
  }
  sqlite3_extended_result_codes(db_, 1);
}

Database::~Database() {
  if (db_ != nullptr) {
    // close_v2 defers the close until outstanding statements are finalized instead of failing.
    sqlite3_close_v2(db_);
  }
}

Database::Database(Database&& other) noexcept
    : path_(std::move(other.path_)), db_(std::exchange(other.db_, nullptr)) {}

Database& Database::operator=(Database&& other) noexcept {
  if (this != &other) {
    if (db_ != nullptr) sqlite3_close_v2(db_);
    path_ = std::move(other.path_);
    db_ = std::exchange(other.db_, nullptr);
  }
  return *this;
}

void Database::fail(std::string_view what, int rc) const {
  throw StoreError(fmt::format("{}: {}: {}", path_, what, describe(db_, rc)));
}

void Database::exec(std::string_view sql) {
  std::string owned(sql);
  char* err = nullptr;
  int rc = sqlite3_exec(db_, owned.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string detail = err != nullptr ? err : describe(db_, rc);
    sqlite3_free(err);
    if ((rc & 0xff) == SQLITE_NOTADB) detail = fmt::format("not a SQLite database ({})", detail);
    throw StoreError(fmt::format("{}: cannot execute '{}': {}", path_, abbreviate(sql), detail));
  }
}

Statement Database::prepare(std::string_view sql) { return Statement(*this, sql); }

std::optional<int64_t> Database::query_int64(std::string_view sql) {
  Statement st(*this, sql);
  if (!st.step() || st.is_null(0)) return std::nullopt;
  return st.column_int64(0);
}

std::optional<std::string> Database::query_text(std::string_view sql) {
  Statement st(*this, sql);
  if (!st.step() || st.is_null(0)) return std::nullopt;
  return st.column_text(0);
}

int64_t Database::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
int64_t Database::changes() const { return sqlite3_changes64(db_); }

void Database::set_busy_timeout(int ms) {
  int rc = sqlite3_busy_timeout(db_, ms);
  if (rc != SQLITE_OK) fail("cannot set busy timeout", rc);
}

Statement::Statement(Database& db, std::string_view sql) : db_(&db), sql_(sql) {
  int rc = sqlite3_prepare_v3(db.handle(), sql_.data(), static_cast<int>(sql_.size()),
                              SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr);
  if (rc != SQLITE_OK) {
    db.fail(fmt::format("cannot prepare '{}'", abbreviate(sql_)), rc);
  }
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_), stmt_(std::exchange(other.stmt_, nullptr)), sql_(std::move(other.sql_)) {}

Statement& Statement::operator=(Statement&& other) noexcept {
  if (this != &other) {
    sqlite3_finalize(stmt_);
    db_ = other.db_;
    stmt_ = std::exchange(other.stmt_, nullptr);
    sql_ = std::move(other.sql_);
  }
  return *this;
}

Statement& Statement::bind(int idx, int64_t v) {
  int rc = sqlite3_bind_int64(stmt_, idx, v);
  if (rc != SQLITE_OK) db_->fail(fmt::format("cannot bind parameter {} of '{}'", idx, abbreviate(sql_)), rc);
  return *this;
}

Statement& Statement::bind(int idx, double v) {
  int rc = sqlite3_bind_double(stmt_, idx, v);
  if (rc != SQLITE_OK) db_->fail(fmt::format("cannot bind parameter {} of '{}'", idx, abbreviate(sql_)), rc);
  return *this;
}

Statement& Statement::bind(int idx, std::string_view v) {
  // SQLITE_TRANSIENT: the caller's buffer may be a temporary that dies before step().
  int rc = sqlite3_bind_text64(stmt_, idx, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) db_->fail(fmt::format("cannot bind parameter {} of '{}'", idx, abbreviate(sql_)), rc);
  return *this;
}

Statement& Statement::bind(int idx, std::nullopt_t) {
  int rc = sqlite3_bind_null(stmt_, idx);
  if (rc != SQLITE_OK) db_->fail(fmt::format("cannot bind parameter {} of '{}'", idx, abbreviate(sql_)), rc);
  return *this;
}

bool Statement::step() {
  int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  // Reset first so the statement holds no read lock while the exception unwinds.
  sqlite3_reset(stmt_);
  db_->fail(fmt::format("cannot execute '{}'", abbreviate(sql_)), rc);
}

void Statement::run() {
  while (step()) {
  }
  reset();
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

bool Statement::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
int64_t Statement::column_int64(int col) const { return sqlite3_column_int64(stmt_, col); }
int Statement::column_int(int col) const { return sqlite3_column_int(stmt_, col); }
double Statement::column_double(int col) const { return sqlite3_column_double(stmt_, col); }
int Statement::column_count() const { return sqlite3_column_count(stmt_); }

std::string Statement::column_name(int col) const {
  const char* name = sqlite3_column_name(stmt_, col);
  return name != nullptr ? name : "";
}

std::string Statement::column_text(int col) const {
  const unsigned char* p = sqlite3_column_text(stmt_, col);
  if (p == nullptr) return {};
  return std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col)));
}

std::optional<int64_t> Statement::column_opt_int64(int col) const {
  if (is_null(col)) return std::nullopt;
  return column_int64(col);
}

std::optional<double> Statement::column_opt_double(int col) const {
  if (is_null(col)) return std::nullopt;
  return column_double(col);
}

Transaction::Transaction(Database& db, Behavior behavior) : db_(db) {
  switch (behavior) {
    case Behavior::Deferred: db_.exec("BEGIN DEFERRED"); break;
    case Behavior::Immediate: db_.exec("BEGIN IMMEDIATE"); break;
    case Behavior::Exclusive: db_.exec("BEGIN EXCLUSIVE"); break;
  }
}

Transaction::~Transaction() {
  if (!active_) return;
  // Never throw from a destructor. If SQLite already rolled back on its own (some errors such as
  // SQLITE_FULL do that), ROLLBACK fails harmlessly with "no transaction is active".
  if (sqlite3_get_autocommit(db_.handle()) == 0) {
    int rc = sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) {
      std::fprintf(stderr, "stereohil store: %s: rollback failed: %s\n", db_.path().c_str(),
                   sqlite3_errmsg(db_.handle()));
    }
  }
}

void Transaction::commit() {
  if (!active_) throw StoreError(fmt::format("{}: commit of a transaction that is no longer active", db_.path()));
  db_.exec("COMMIT");
  active_ = false;
}

void Transaction::rollback() {
  if (!active_) return;
  active_ = false;
  if (sqlite3_get_autocommit(db_.handle()) == 0) db_.exec("ROLLBACK");
}

}  // namespace stereohil::store::sql
