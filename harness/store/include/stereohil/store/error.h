#pragma once

#include <stdexcept>
#include <string>

namespace stereohil::store {

// Every failure of the runs database surfaces as this one type, so callers (the CLI maps it to
// exit 2, the session to a failed run) need a single catch. The message always names the
// database file and the operation that failed.
class StoreError : public std::runtime_error {
 public:
  explicit StoreError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace stereohil::store
