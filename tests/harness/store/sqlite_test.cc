// The RAII layer under the store: transactions and error messages.
#include <gtest/gtest.h>

#include <stdexcept>

#include "stereohil/store/sqlite.h"
#include "store_test_util.h"

namespace stereohil::store::testing {
namespace {

using sql::Database;
using sql::Transaction;

class SqliteTest : public TempDirTest {};

int64_t count_rows(Database& db) { return db.query_int64("SELECT count(*) FROM t").value_or(-1); }

TEST_F(SqliteTest, TransactionRollsBackOnException) {
  Database db(db_path("t.db"));
  db.exec("CREATE TABLE t (x INTEGER)");
  EXPECT_THROW(
      {
        Transaction tx(db);
        db.exec("INSERT INTO t VALUES (1)");
        db.exec("INSERT INTO t VALUES (2)");
        throw std::runtime_error("caller failed half-way");
      },
      std::runtime_error);
  EXPECT_EQ(count_rows(db), 0);
  // The connection is usable again: no transaction was left open.
  Transaction tx(db);
  db.exec("INSERT INTO t VALUES (3)");
  tx.commit();
  EXPECT_EQ(count_rows(db), 1);
}

TEST_F(SqliteTest, TransactionWithoutCommitRollsBack) {
  Database db(db_path("t.db"));
  db.exec("CREATE TABLE t (x INTEGER)");
  {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (1)");
  }
  EXPECT_EQ(count_rows(db), 0);
}

TEST_F(SqliteTest, CommittedTransactionIsVisibleToAnotherConnection) {
  Database a(db_path("t.db"));
  a.exec("PRAGMA journal_mode = WAL");
  a.exec("CREATE TABLE t (x INTEGER)");
  {
    Transaction tx(a);
    for (int i = 0; i < 10; ++i) a.prepare("INSERT INTO t VALUES (?)").bind(1, i).run();
    tx.commit();
    EXPECT_FALSE(tx.active());
  }
  Database b(db_path("t.db"), Database::Mode::ReadOnly);
  EXPECT_EQ(count_rows(b), 10);
}

TEST_F(SqliteTest, ExplicitRollbackAndDoubleCommit) {
  Database db(db_path("t.db"));
  db.exec("CREATE TABLE t (x INTEGER)");
  Transaction tx(db);
  db.exec("INSERT INTO t VALUES (1)");
  tx.rollback();
  EXPECT_EQ(count_rows(db), 0);
  EXPECT_THROW(tx.commit(), StoreError);
}

TEST_F(SqliteTest, ErrorsNameTheFileAndTheStatement) {
  std::string path = db_path("t.db");
  Database db(path);
  try {
    db.prepare("SELECT * FROM no_such_table");
    FAIL() << "prepare should have thrown";
  } catch (const StoreError& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("no_such_table"), std::string::npos) << msg;
  }
}

TEST_F(SqliteTest, OpenFailureNamesTheFile) {
  std::string path = db_path("missing-dir/t.db");
  try {
    Database db(path);
    FAIL() << "open should have thrown";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST_F(SqliteTest, BindsNullsAndOptionals) {
  Database db(db_path("t.db"));
  db.exec("CREATE TABLE t (a INTEGER, b REAL, c TEXT)");
  std::optional<int64_t> none;
  std::optional<double> some = 2.5;
  db.prepare("INSERT INTO t VALUES (?,?,?)").bind_all(none, some, std::string("x")).run();
  auto st = db.prepare("SELECT a, b, c FROM t");
  ASSERT_TRUE(st.step());
  EXPECT_FALSE(st.column_opt_int64(0).has_value());
  EXPECT_EQ(st.column_opt_double(1), 2.5);
  EXPECT_EQ(st.column_text(2), "x");
  EXPECT_FALSE(st.step());
}

}  // namespace
}  // namespace stereohil::store::testing
