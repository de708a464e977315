// Base fixture of the tests that run the real `stereohil` binary: each test gets a fresh directory
// with its own runs.db (named after the test, so parallel ctest jobs never share one), removed
// afterwards, and `cmd` builds an argv that points the binary at that database.
#pragma once
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace stereohil::testing {

class CliTest : public ::testing::Test {
 protected:
  explicit CliTest(std::string prefix) : prefix_(std::move(prefix)) {}

  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           (prefix_ + "-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "runs.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // bin, then args, then `--db <this test's runs.db>`.
  std::vector<std::string> cmd(const std::string& bin, std::vector<std::string> args) const {
    args.insert(args.begin(), bin);
    args.push_back("--db");
    args.push_back(db_);
    return args;
  }

  std::filesystem::path dir_;
  std::string db_;

 private:
  std::string prefix_;
};

}  // namespace stereohil::testing
