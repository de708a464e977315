// The USB transport (harness/transport/usb.h) against a virtual board under umockdev: the real
// libusb code on one side; on the other the firmware's own USB driver on a register-level fake of
// the OTG FS core, with the real BoardEndpoint and core behind it (virtual_usb_board.h). Runs
// under umockdev-wrapper (ctest does that); without it every test skips.
#include <gtest/gtest.h>

#include <boost/asio/error.hpp>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "protocol_client.h"
#include "stereohil/endpoint/board_endpoint.h"
#include "stereohil/protocol/schema.h"
#include "stereohil/recording/recording.h"
#include "stereohil/transport/transports.h"
#include "stereohil/transport/usb.h"
#include "virtual_usb_board.h"

namespace stereohil {
namespace {

using namespace std::chrono_literals;
using testing::ProtocolClient;
using testing::UsbTestbed;
using testing::VirtualUsbBoard;
using testing::VirtualUsbBoardOptions;
using transport::UsbErrc;
using Bytes = std::vector<std::uint8_t>;

UsbTestbed& testbed() { return UsbTestbed::shared(); }

class UsbTransport : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!UsbTestbed::available()) GTEST_SKIP() << "not under umockdev-wrapper";
  }
  // Fast fakes for the fault tests; the protocol tests keep full-speed timing.
  std::unique_ptr<VirtualUsbBoard> board(VirtualUsbBoardOptions o = {}) {
    return std::make_unique<VirtualUsbBoard>(testbed(), o);
  }
  boost::asio::io_context io_;
};

// Frame pairs of the shipped Aloe recording, planar.
std::vector<Bytes> aloe_pairs(std::size_t n) {
  const auto rec = recording::Recording::open(std::filesystem::path(STEREOHIL_SOURCE_DIR) / "recordings" / "aloe-pan");
  std::vector<Bytes> out;
  for (std::size_t i = 0; i < n; ++i) {
    const auto f = rec.load(i % rec.size());
    Bytes px(f.left);
    px.insert(px.end(), f.right.begin(), f.right.end());
    out.push_back(std::move(px));
  }
  return out;
}

proto::FramePair pair_of(const Bytes& px, std::uint32_t seq) {
  proto::FramePair p;
  p.frame_seq = seq;
  p.pixels = px.data();
  p.pixel_bytes = static_cast<std::uint32_t>(px.size());
  return p;
}

// A RESULT's payload with the board-time fields zeroed: what the core computed, bit for bit.
Bytes computed_part(const proto::Frame& f) {
  proto::Result r;
  EXPECT_EQ(proto::decode(f, &r), proto::Status::kOk);
  r.board_rx_time = r.board_done_time = 0;
  for (auto& t : r.stage_time) t = 0;
  Bytes out(proto::max_payload_size<proto::Result>());
  std::size_t n = 0;
  EXPECT_EQ(proto::encode_payload(r, proto::ByteSpan(out.data(), out.size()), &n), proto::Status::kOk);
  out.resize(n);
  return out;
}

// The same byte stream straight into an in-process endpoint.
struct InProcessBoard {
  InProcessBoard() : buffer(proto::kMaxEncodedFrame), decoder(proto::ByteSpan(buffer.data(), buffer.size())) {
    endpoint::BoardIdentity id;
    id.build_id = "in-process";
    board = std::make_unique<endpoint::BoardEndpoint>(id, endpoint::ByteSink{&InProcessBoard::sink, this});
  }
  void feed(const Bytes& b) {
    board->feed(b.data(), b.size());
    while (board->poll()) {
    }
  }
  static void sink(void* self, const std::uint8_t* d, std::size_t n) {
    auto* s = static_cast<InProcessBoard*>(self);
    s->decoder.feed(proto::ConstByteSpan(d, n), [&](const proto::Frame& f) {
      if (f.header.type == proto::MsgType::kResult) s->results.push_back(computed_part(f));
    });
  }
  Bytes buffer;
  proto::StreamDecoder decoder;
  std::unique_ptr<endpoint::BoardEndpoint> board;
  std::vector<Bytes> results;
};

// ---- enumeration ---------------------------------------------------------------------------------

TEST_F(UsbTransport, ListsTheBoardWithTheSerialItsUniqueIdGives) {
  auto b = board();
  const auto boards = transport::list_usb_boards();
  ASSERT_EQ(boards.size(), 1u);
  EXPECT_EQ(boards[0].vid, 0x1209);
  EXPECT_EQ(boards[0].pid, 0x0001);
  EXPECT_EQ(boards[0].serial, "004700363038510D30393734");
  EXPECT_EQ(boards[0].serial, b->serial());
  EXPECT_EQ(boards[0].manufacturer, "stereohil");
  EXPECT_EQ(boards[0].product, "stereohil stereo camera board");
  EXPECT_EQ(boards[0].speed, "full");
  EXPECT_EQ(boards[0].bus, 1);
  EXPECT_TRUE(boards[0].error.empty()) << boards[0].error;
}

TEST_F(UsbTransport, OtherVidPidAndNoBoardAreNotBoards) {
  VirtualUsbBoardOptions o;
  o.vid = 0x0483;  // someone else's device
  o.pid = 0x5740;
  auto other = board(o);
  EXPECT_TRUE(transport::list_usb_boards().empty());
  try {
    transport::open_usb(io_, "");
    FAIL() << "opened a device that is not a board";
  } catch (const transport::TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("no stereohil board attached"), std::string::npos) << e.what();
  }
  transport::UsbMatch m{0x0483, 0x5740};
  EXPECT_EQ(transport::list_usb_boards(m).size(), 1u);  // the build's VID/PID is a parameter
}

TEST_F(UsbTransport, SeveralBoardsAreChosenBySerial) {
  auto a = board();
  VirtualUsbBoardOptions o;
  o.bus = 2;
  o.unique_id = {0x11111111u, 0x22222222u, 0x33333333u};
  auto b = board(o);
  ASSERT_EQ(transport::list_usb_boards().size(), 2u);
  try {
    transport::open_usb(io_, "");
    FAIL() << "chose one of two boards by itself";
  } catch (const transport::TransportError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("2 boards attached"), std::string::npos) << what;
    EXPECT_NE(what.find(a->serial()), std::string::npos) << what;
    EXPECT_NE(what.find("usb:SERIAL"), std::string::npos) << what;
  }
  try {
    transport::open_usb(io_, "DEADBEEF");
    FAIL();
  } catch (const transport::TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("no board with serial DEADBEEF"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(b->serial()), std::string::npos) << e.what();
  }
  auto s = transport::open_usb(io_, b->serial());
  EXPECT_EQ(s->settings().value("serial", ""), "111111112222222233333333");
  EXPECT_EQ(s->settings().value("bus", 0), 2);
}

// ---- the protocol over it ------------------------------------------------------------------------

TEST_F(UsbTransport, HandshakeAndFramesGiveTheInProcessEndpointsResultsBitForBit) {
  auto b = board();
  auto stream = transport::open_usb(io_, b->serial());
  const transport::LinkInfo link = stream->link();
  EXPECT_EQ(link.kind, "usb");
  ASSERT_TRUE(link.bytes_per_second.has_value());
  EXPECT_DOUBLE_EQ(*link.bytes_per_second, transport::kUsbFullSpeedBytesPerSecond);
  EXPECT_NE(link.description.find("full speed"), std::string::npos) << link.description;

  ProtocolClient client(io_, *stream);
  InProcessBoard reference;
  auto both = [&](const Bytes& bytes) {
    reference.feed(bytes);
    return client.write(bytes, 5s);
  };
  proto::Hello hello;
  hello.schema_hash = proto::kSchemaHash;
  ASSERT_FALSE(both(client.encode(hello)));
  boost::system::error_code ec;
  auto info = client.expect(proto::MsgType::kBoardInfo, 5s, &ec);
  ASSERT_TRUE(info) << ec.message();
  proto::BoardInfo bi;
  ASSERT_EQ(proto::decode(info->view(), &bi), proto::Status::kOk);
  EXPECT_EQ(bi.schema_hash, proto::kSchemaHash);
  EXPECT_EQ(std::string(bi.build_id), "virtual-usb-board");
  ASSERT_FALSE(both(client.encode(proto::Configure{})));
  ASSERT_TRUE(client.expect(proto::MsgType::kAck, 5s, &ec)) << ec.message();

  // Two credits: the next pair crosses the bus while the board computes the last one.
  const auto pairs = aloe_pairs(8);
  std::vector<Bytes> results;
  std::size_t sent = 0;
  while (results.size() < pairs.size()) {
    while (sent < pairs.size() && sent - results.size() < endpoint::kFrameBuffers) {
      ASSERT_FALSE(both(client.encode(pair_of(pairs[sent], static_cast<std::uint32_t>(sent)))));
      ++sent;
    }
    auto r = client.expect(proto::MsgType::kResult, 10s, &ec);
    ASSERT_TRUE(r) << "result " << results.size() << ": " << ec.message();
    results.push_back(computed_part(r->view()));
  }
  ASSERT_EQ(reference.results.size(), pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) EXPECT_EQ(results[i], reference.results[i]) << "frame " << i;
  EXPECT_EQ(b->results_sent(), pairs.size());
  EXPECT_EQ(client.stats().rejected_crc + client.stats().rejected_cobs, 0u);
  // What the board received is exactly what was sent, nothing lost or doubled on the way.
  EXPECT_EQ(b->link_stats().frames_ok, 2 + pairs.size());
  EXPECT_EQ(b->link_stats().rejected_crc, 0u);
  EXPECT_GT(b->stats().naks, 0u) << "the board's flow control was never exercised";
}

// ---- faults --------------------------------------------------------------------------------------

VirtualUsbBoardOptions fast() {
  VirtualUsbBoardOptions o;
  o.full_speed_timing = false;
  return o;
}

proto::Ping ping(std::uint32_t nonce) {
  proto::Ping p;
  p.nonce = nonce;
  return p;
}

TEST_F(UsbTransport, AStalledInEndpointIsClearedAndReadingGoesOn) {
  auto b = board(fast());
  auto stream = transport::open_usb(io_, "");
  const auto clears = b->stats().clear_halts;
  b->stall(drivers::usb::kEndpointIn, 2);
  ProtocolClient client(io_, *stream);
  ASSERT_FALSE(client.send(ping(7)));
  boost::system::error_code ec;
  auto pong = client.expect(proto::MsgType::kPong, 5s, &ec);
  ASSERT_TRUE(pong) << ec.message();
  EXPECT_GE(b->stats().clear_halts, clears + 2);
}

TEST_F(UsbTransport, AStalledOutEndpointIsClearedAndTheWriteCompletes) {
  auto b = board(fast());
  auto stream = transport::open_usb(io_, "");
  b->stall(drivers::usb::kEndpointOut, 2);
  ProtocolClient client(io_, *stream);
  std::size_t n = 0;
  const Bytes msg = client.encode(ping(8));
  EXPECT_FALSE(client.write(msg, 5s, &n));
  EXPECT_EQ(n, msg.size());
  EXPECT_TRUE(client.expect(proto::MsgType::kPong, 5s));
}

TEST_F(UsbTransport, AnEndpointThatKeepsStallingFailsTheStreamWithAStall) {
  auto b = board(fast());
  auto stream = transport::open_usb(io_, "");
  b->stall(drivers::usb::kEndpointOut, 1000);
  ProtocolClient client(io_, *stream);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(client.write(client.encode(ping(9)), 10s), make_error_code(UsbErrc::kStall));
  b->stall(drivers::usb::kEndpointIn, 1000);
  boost::system::error_code ec;
  EXPECT_FALSE(client.expect(proto::MsgType::kPong, 10s, &ec));
  EXPECT_EQ(ec, make_error_code(UsbErrc::kStall));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s);
}

TEST_F(UsbTransport, ABoardThatStopsTakingDataTimesTheWriteOut) {
  auto b = board(fast());
  transport::UsbOptions o;
  o.write_timeout = 300ms;
  auto stream = transport::open_usb(io_, "", o);
  b->pause(true);
  ProtocolClient client(io_, *stream);
  const auto pairs = aloe_pairs(1);
  // 24.7 kB against a 16 KiB ring that nobody empties: the OUT endpoint NAKs for good.
  std::size_t n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto ec = client.write(client.encode(pair_of(pairs[0], 0)), 10s, &n);
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(ec, make_error_code(UsbErrc::kTimeout)) << ec.message();
  EXPECT_GT(n, 0u);
  EXPECT_LT(n, 24576u);
  EXPECT_GE(took, 300ms);
  EXPECT_LT(took, 3s);
  EXPECT_GT(b->stats().discards, 0u);
  b->pause(false);
}

TEST_F(UsbTransport, AShortWriteIsAnError) {
  auto b = board(fast());
  auto stream = transport::open_usb(io_, "");
  b->short_next_write(10);
  ProtocolClient client(io_, *stream);
  std::size_t n = 0;
  const Bytes msg = client.encode(ping(10));
  EXPECT_EQ(client.write(msg, 5s, &n), make_error_code(UsbErrc::kShortWrite));
  EXPECT_EQ(n, 10u);
}

TEST_F(UsbTransport, ABabbleIsAnError) {
  auto b = board(fast());
  auto stream = transport::open_usb(io_, "");
  b->babble_next_read();
  ProtocolClient client(io_, *stream);
  boost::system::error_code ec;
  EXPECT_FALSE(client.expect(proto::MsgType::kPong, 5s, &ec));
  EXPECT_EQ(ec, make_error_code(UsbErrc::kBabble)) << ec.message();
}

TEST_F(UsbTransport, AnUnpluggedBoardEndsReadsAndWritesAsRemoved) {
  auto b = board(fast());
  auto stream = transport::open_usb(io_, "");
  ProtocolClient client(io_, *stream);
  ASSERT_FALSE(client.send(ping(11)));
  ASSERT_TRUE(client.expect(proto::MsgType::kPong, 5s));
  b->unplug();
  boost::system::error_code ec;
  EXPECT_FALSE(client.expect(proto::MsgType::kPong, 5s, &ec));
  EXPECT_EQ(ec, make_error_code(UsbErrc::kRemoved)) << ec.message();
  EXPECT_EQ(client.write(client.encode(ping(12)), 5s), make_error_code(UsbErrc::kRemoved));
  EXPECT_TRUE(transport::list_usb_boards().empty());
}

// Polls the watch as the reopener does, until an arrival or the time is up.
bool arrives_within(transport::UsbArrivalWatch& watch, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (watch.take_arrival()) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

TEST_F(UsbTransport, AnArrivalIsSeenThroughHotplugCallbacks) {
  testbed();  // first: umockdev redirects udev monitors created once the testbed exists
  transport::UsbArrivalWatch watch;
  if (!watch.hotplug()) GTEST_SKIP() << "libusb has no hot-plug support here: reconnects poll";
  EXPECT_FALSE(watch.take_arrival());
  auto b = board(fast());
  EXPECT_TRUE(arrives_within(watch, 5s));
  b->unplug();
  b->replug();
  EXPECT_TRUE(arrives_within(watch, 5s)) << "no arrival after a replug";
  // And the replugged board answers as a fresh one.
  auto stream = transport::open_usb(io_, b->serial());
  ProtocolClient client(io_, *stream);
  ASSERT_FALSE(client.send(ping(21)));
  EXPECT_TRUE(client.expect(proto::MsgType::kPong, 5s));
}

// Arrivals are counted per VID/PID: another product plugged in is not the board coming back.
// One hot-plug dispatch serves both watches, so once the other product's watch has counted the
// arrival, the board's watch would have too if it counted other products.
TEST_F(UsbTransport, AnArrivalOfAnotherProductIsNotTheBoards) {
  testbed();
  transport::UsbArrivalWatch boards;  // the board's VID/PID
  if (!boards.hotplug()) GTEST_SKIP() << "libusb has no hot-plug support here: reconnects poll";
  VirtualUsbBoardOptions o = fast();
  o.pid = static_cast<std::uint16_t>(drivers::usb::kDefaultPid + 1);
  transport::UsbArrivalWatch others(transport::UsbMatch{o.vid, o.pid});
  auto b = board(o);
  ASSERT_TRUE(arrives_within(others, 5s)) << "the other product's arrival was not seen";
  EXPECT_FALSE(boards.take_arrival());
}

TEST_F(UsbTransport, ClosingWithTransfersInFlightReturnsPromptly) {
  auto b = board(fast());
  const auto t0 = std::chrono::steady_clock::now();
  {
    auto stream = transport::open_usb(io_, "");
    ProtocolClient client(io_, *stream);
    boost::system::error_code ec;
    EXPECT_FALSE(client.expect(proto::MsgType::kPong, 100ms, &ec));  // a read stays out
    EXPECT_EQ(ec, boost::asio::error::timed_out);
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3s);
  // And the board is free for the next one.
  auto again = transport::open_usb(io_, "");
  ProtocolClient client(io_, *again);
  ASSERT_FALSE(client.send(ping(13)));
  EXPECT_TRUE(client.expect(proto::MsgType::kPong, 5s));
}

}  // namespace
}  // namespace stereohil
