#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

namespace stereohil::store::detail {

// 'SHIL' in PRAGMA application_id marks a file as a stereohil runs database, so `--db` pointed at
// some other application's SQLite file is refused instead of having our tables added to it.
inline constexpr int32_t kApplicationId = 0x5348494C;

// migrations()[i] takes the schema from user_version i to i + 1. Append only: a released step is
// never edited, since existing databases already ran it.
const std::vector<std::string_view>& migrations();

}  // namespace stereohil::store::detail
