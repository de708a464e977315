#pragma once

// A deliberately small RAII layer over the SQLite C API: one connection, one prepared statement,
// one transaction guard. Only what the store needs; every failure becomes a StoreError whose
// message names the database file, the operation and SQLite's own explanation.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "stereohil/store/error.h"

struct sqlite3;
struct sqlite3_stmt;

namespace stereohil::store::sql {

class Statement;

class Database {
 public:
  enum class Mode { ReadWriteCreate, ReadWrite, ReadOnly };

  Database(std::string path, Mode mode = Mode::ReadWriteCreate);
  ~Database();
  Database(Database&& other) noexcept;
  Database& operator=(Database&& other) noexcept;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements that return no rows of interest.
  void exec(std::string_view sql);
  Statement prepare(std::string_view sql);

  // Convenience for single-value queries (PRAGMA user_version, count(*), ...).
  std::optional<int64_t> query_int64(std::string_view sql);
  std::optional<std::string> query_text(std::string_view sql);

  int64_t last_insert_rowid() const;
  int64_t changes() const;
  void set_busy_timeout(int ms);

  const std::string& path() const { return path_; }
  sqlite3* handle() const { return db_; }

  // Throws a StoreError built from `what`, the file name and the connection's error state.
  [[noreturn]] void fail(std::string_view what, int rc) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
};

class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Parameters are 1-based, as in SQLite.
  Statement& bind(int idx, int64_t v);
  Statement& bind(int idx, int v) { return bind(idx, static_cast<int64_t>(v)); }
  Statement& bind(int idx, bool v) { return bind(idx, static_cast<int64_t>(v ? 1 : 0)); }
  Statement& bind(int idx, double v);
  Statement& bind(int idx, std::string_view v);
  Statement& bind(int idx, const std::string& v) { return bind(idx, std::string_view(v)); }
  Statement& bind(int idx, const char* v) { return bind(idx, std::string_view(v)); }
  Statement& bind(int idx, std::nullopt_t);
  template <typename T>
  Statement& bind(int idx, const std::optional<T>& v) {
    return v ? bind(idx, *v) : bind(idx, std::nullopt);
  }

  // Binds the arguments to parameters 1..N in order.
  template <typename... Args>
  Statement& bind_all(const Args&... args) {
    int idx = 0;
    (bind(++idx, args), ...);
    return *this;
  }

  // Advances; true when a row is available, false when done.
  bool step();
  // Steps to completion, expecting no rows, then resets for reuse.
  void run();
  // Makes the statement reusable and drops the previous bindings.
  void reset();

  bool is_null(int col) const;
  int64_t column_int64(int col) const;
  int column_int(int col) const;
  double column_double(int col) const;
  std::string column_text(int col) const;
  std::optional<int64_t> column_opt_int64(int col) const;
  std::optional<double> column_opt_double(int col) const;
  int column_count() const;
  std::string column_name(int col) const;

 private:
  Database* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;  // kept for error messages
};

// Scoped transaction in the SQLiteCpp style: commit() must be called explicitly; leaving the
// scope without it (an exception, an early return) rolls back.
class Transaction {
 public:
  enum class Behavior { Deferred, Immediate, Exclusive };

  // Immediate by default: a deferred transaction that later wants to write can hit SQLITE_BUSY
  // without the busy handler ever waiting, which is exactly the failure WAL writers must avoid.
  explicit Transaction(Database& db, Behavior behavior = Behavior::Immediate);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit();
  void rollback();
  bool active() const { return active_; }

 private:
  Database& db_;
  bool active_ = true;
};

}  // namespace stereohil::store::sql
