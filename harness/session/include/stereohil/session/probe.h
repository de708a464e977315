// Who is on the other end of a link: the handshake alone (HELLO -> BOARD_INFO), for `stereohil
// boards` and for checking that a board which came back after a disconnect is still the same one.
// A HELLO starts a new session on the board (PROTOCOL.md section 7.2): probe only links no run is
// using.
#pragma once
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "stereohil/protocol/messages.h"
#include "stereohil/transport/byte_stream.h"

namespace stereohil::session {

struct BoardIdentity {
  // Set when the board answered BOARD_INFO (our schema) or ERROR schema_mismatch (another one).
  bool answered = false;
  std::optional<proto::BoardInfo> info;  // BOARD_INFO, when the schemas agree
  std::uint32_t schema_hash = 0;         // the board's, from BOARD_INFO or the mismatch's text
  bool schema_matches = false;
  std::string firmware_version, build_id;  // empty after a mismatch (BOARD_INFO is not sent then)
  std::string error;  // why there is no identity: no answer in time, the link failed
};

// Runs `io` until the board answered or `timeout` passed, then closes the stream (and runs `io`
// until its handlers are done). HELLO is repeated every 300 ms: a board busy booting may miss the
// first.
BoardIdentity probe_board(boost::asio::io_context& io, transport::ByteStream& stream,
                          std::chrono::milliseconds timeout = std::chrono::milliseconds(2000));

// "0.1.0 (build abc123), schema 0x0350756F" or the mismatch / error, for people.
std::string describe(const BoardIdentity& id);

}  // namespace stereohil::session
