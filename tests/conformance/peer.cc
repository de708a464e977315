#include "peer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <sstream>

#include "stereohil/protocol/schema.h"

namespace stereohil::conformance {
namespace {

using proto::MsgType;

const char* type_name(std::uint8_t t) {
  static const char* names[] = {"0x00",  "HELLO",  "BOARD_INFO", "CONFIGURE", "ACK",
                                "FRAME_PAIR", "RESULT", "PING", "PONG", "LOG", "ERROR",
                                "LINK_STATS_REQUEST", "LINK_STATS", "RESET"};
  return t < sizeof names / sizeof names[0] ? names[t] : "unknown";
}

bool payload_decodes(const Msg& m) {
  const proto::ConstByteSpan p(m.payload.data(), m.payload.size());
  switch (m.type()) {
    case MsgType::kBoardInfo: { proto::BoardInfo x; return proto::decode_payload(p, &x) == proto::Status::kOk; }
    case MsgType::kAck: { proto::Ack x; return proto::decode_payload(p, &x) == proto::Status::kOk; }
    case MsgType::kResult: { auto x = std::make_unique<proto::Result>(); return proto::decode_payload(p, x.get()) == proto::Status::kOk; }
    case MsgType::kPing: { proto::Ping x; return proto::decode_payload(p, &x) == proto::Status::kOk; }
    case MsgType::kPong: { proto::Pong x; return proto::decode_payload(p, &x) == proto::Status::kOk; }
    case MsgType::kLog: { proto::Log x; return proto::decode_payload(p, &x) == proto::Status::kOk; }
    case MsgType::kError: { proto::Error x; return proto::decode_payload(p, &x) == proto::Status::kOk; }
    case MsgType::kLinkStats: { proto::LinkStats x; return proto::decode_payload(p, &x) == proto::Status::kOk; }
    default: return false;
  }
}

bool gate_is_zero(const proto::Gate& g) {
  return g.cx == 0 && g.cy == 0 && g.half_width == 0 && g.half_height == 0 && g.theta == 0 &&
         g.fitness == 0 && g.sides == 0 && g.bearing_rad == 0 && g.elevation_rad == 0 &&
         g.width_rad == 0 && g.height_rad == 0;
}

bool same_gate(const proto::Gate& a, const proto::Gate& b) {
  return std::memcmp(&a.cx, &b.cx, sizeof(float) * 6) == 0 && a.sides == b.sides &&
         std::memcmp(&a.bearing_rad, &b.bearing_rad, sizeof(float) * 4) == 0;
}

}  // namespace

bool Msg::is_error(proto::ErrorCode code) const {
  return is(MsgType::kError) && decode_as<proto::Error>(*this).code == code;
}

std::string error_text(const proto::Error& e) { return std::string(e.text, e.length); }

std::string describe(const Msg& m) {
  std::ostringstream s;
  s << type_name(m.header.type) << " seq " << m.header.seq;
  if (m.is(MsgType::kError)) {
    const auto e = decode_as<proto::Error>(m);
    s << " {code " << static_cast<int>(e.code) << ", ref " << type_name(e.ref_type) << " seq " << e.ref_seq
      << ", \"" << error_text(e) << "\"}";
  } else if (m.is(MsgType::kAck)) {
    const auto a = decode_as<proto::Ack>(m);
    s << " {" << type_name(static_cast<std::uint8_t>(a.acked_type)) << " seq " << a.acked_seq
      << (a.status == proto::AckStatus::kOk ? ", ok}" : ", rejected}");
  } else if (m.is(MsgType::kResult)) {
    s << " {frame_seq " << decode_as<proto::Result>(m).frame_seq << "}";
  }
  return s.str();
}

Peer::Peer(Backend& backend)
    : backend_(backend),
      name_(backend.name()),
      // Near the wrap, so the suite's own traffic crosses 2^32 early: receivers must not care.
      tx_seq_(0xFFFFFFF0u) {}

void Peer::violation(const std::string& text) {
  ADD_FAILURE() << "[" << name_ << "] " << text << diagnostics();
}

std::string Peer::diagnostics() {
  std::string out;
  for (const auto& line : backend_.drain_diagnostics()) out += "\n  board: " + line;
  return out;
}

void Peer::start_board() {
  link_ = &backend_.start();
  rx_partial_.clear();
  board_seq_.reset();
  inbox_.clear();
  logs_.clear();
  pending_.clear();
  in_flight_.clear();
  announcement_.reset();
  board_info_.reset();
  params_.reset();
  last_result_.reset();
  bytes_written_ = bytes_read_ = typed_frames_written_ = frames_read_ = 0;
  batching_ = false;
  batch_.clear();
  const auto got = until([](const Msg& m) { return m.is(MsgType::kBoardInfo); }, "the announcement BOARD_INFO at board start");
  if (!got.empty() && got.size() != 1) violation("the board sent something before its announcement: " + describe(got[0]));
  pristine_ = true;
}

// ---- sending --------------------------------------------------------------------------------

SentInfo Peer::transmit(const Bytes& wire_bytes, Sent sent, bool typed) {
  sent.order = ++order_;
  ++tx_seq_;
  if (sent.expect == Expect::kFrameAnswer) in_flight_.push_back(sent);
  if (sent.expect == Expect::kAnswer || sent.expect == Expect::kBadFrame) pending_.push_back(sent);
  if (typed) ++typed_frames_written_;
  write(wire_bytes);
  return SentInfo{sent.seq, sent.order};
}

SentInfo Peer::send_raw(RawHeader header, const Bytes& payload, Expect expect, std::uint32_t crc_xor) {
  pristine_ = false;
  header.seq = tx_seq_;
  Sent sent;
  sent.type = header.type;
  sent.seq = header.seq;
  sent.expect = expect;
  if (expect == Expect::kFrameAnswer && payload.size() >= 4) {
    sent.frame_seq = std::uint32_t{payload[0]} | std::uint32_t{payload[1]} << 8 | std::uint32_t{payload[2]} << 16 |
                     std::uint32_t{payload[3]} << 24;
  }
  return transmit(wire(raw_frame(header, payload, crc_xor)), sent, false);
}

void Peer::send_bytes(const Bytes& bytes, std::size_t bad_frames) {
  pristine_ = false;
  for (std::size_t i = 0; i < bad_frames; ++i) {
    Sent sent;
    sent.order = ++order_;
    sent.expect = Expect::kBadFrame;
    pending_.push_back(sent);
  }
  write(bytes);
}

void Peer::write(const Bytes& bytes) {
  bytes_written_ += bytes.size();
  if (batching_) {
    batch_.insert(batch_.end(), bytes.begin(), bytes.end());
    return;
  }
  link_->write(bytes.data(), bytes.size());
}

void Peer::begin_batch() { batching_ = true; }

Bytes Peer::take_batch() {
  batching_ = false;
  Bytes bytes;
  bytes.swap(batch_);
  return bytes;
}

void Peer::write_taken(const Bytes& bytes) { link_->write(bytes.data(), bytes.size()); }

void Peer::end_batch() {
  batching_ = false;
  Bytes bytes;
  bytes.swap(batch_);
  if (!bytes.empty()) link_->write(bytes.data(), bytes.size());
}

// ---- receiving ------------------------------------------------------------------------------

bool Peer::pump(std::chrono::milliseconds timeout) {
  std::uint8_t buffer[65536];
  std::size_t n = link_->read(buffer, sizeof buffer, timeout);
  if (n == 0) return false;
  while (n > 0) {
    bytes_read_ += n;
    for (std::size_t i = 0; i < n; ++i) {
      if (buffer[i] != 0) {
        rx_partial_.push_back(buffer[i]);
        continue;
      }
      Bytes frame;
      frame.swap(rx_partial_);
      if (!frame.empty()) on_frame(frame);  // empty frames are padding (section 1)
    }
    n = link_->read(buffer, sizeof buffer, std::chrono::milliseconds(0));
  }
  return true;
}

void Peer::on_frame(const Bytes& encoded) {
  std::string why;
  const auto parsed = parse_wire_frame(encoded, &why);
  if (!parsed) {
    violation("the board sent a frame that breaks sections 1-3: " + why);
    return;
  }
  ++frames_read_;
  Msg m{parsed->header, parsed->payload};
  if (!(m.header.flags & kFlagFromBoard)) violation(describe(m) + ": FROM_BOARD flag not set");
  if (m.header.flags & ~kFlagFromBoard) violation(describe(m) + ": reserved header flag bits set");
  if (board_seq_ && m.header.seq != *board_seq_) {
    violation(describe(m) + ": board seq " + std::to_string(m.header.seq) + ", expected " + std::to_string(*board_seq_) +
              " (+1 per frame since board start)");
  }
  board_seq_ = m.header.seq + 1;
  if (!payload_decodes(m)) {
    violation(describe(m) + ": not a board -> host message, or its payload does not decode");
    return;
  }
  if (m.is(MsgType::kLog)) {
    logs_.push_back(decode_as<proto::Log>(m));
    return;
  }
  check_answer(m);
  inbox_.push_back(std::move(m));
}

void Peer::drop_in_flight_before(std::uint64_t order) {
  while (!in_flight_.empty() && in_flight_.front().order < order) in_flight_.pop_front();
}

void Peer::answered_control(const Msg& m, const char* what, const std::function<bool(const Sent&)>& matches) {
  if (pending_.empty() || !matches(pending_.front())) {
    std::string expected = pending_.empty() ? "nothing" : std::string(type_name(pending_.front().type)) +
                                                              " seq " + std::to_string(pending_.front().seq);
    violation(describe(m) + ": " + what + " out of order or unasked for (the oldest unanswered message is " +
              expected + ")");
    return;
  }
  pending_.pop_front();
}

void Peer::check_answer(const Msg& m) {
  switch (m.type()) {
    case MsgType::kBoardInfo: {
      const auto info = decode_as<proto::BoardInfo>(m);
      if (frames_read_ == 1 && pending_.empty()) {
        announcement_ = info;
        board_info_ = info;
        return;
      }
      if (pending_.empty() || pending_.front().type != static_cast<std::uint8_t>(MsgType::kHello)) {
        answered_control(m, "BOARD_INFO", [](const Sent&) { return false; });
        return;
      }
      drop_in_flight_before(pending_.front().order);
      pending_.pop_front();
      board_info_ = info;
      params_.reset();
      return;
    }
    case MsgType::kAck: {
      const auto ack = decode_as<proto::Ack>(m);
      if (pending_.empty() || pending_.front().type != static_cast<std::uint8_t>(ack.acked_type) ||
          pending_.front().seq != ack.acked_seq) {
        answered_control(m, "ACK", [](const Sent&) { return false; });
        return;
      }
      const Sent s = pending_.front();
      pending_.pop_front();
      const bool pairs_before = !in_flight_.empty() && in_flight_.front().order < s.order;
      if (ack.acked_type == MsgType::kConfigure) {
        if (ack.status == proto::AckStatus::kOk && pairs_before) {
          violation(describe(m) + ": CONFIGURE applied while a FRAME_PAIR sent before it was unanswered");
        }
        if (ack.status == proto::AckStatus::kRejected && !pairs_before) {
          violation(describe(m) + ": CONFIGURE rejected with no FRAME_PAIR in flight");
        }
        if (ack.status == proto::AckStatus::kOk) params_ = s.params;
      } else if (ack.acked_type == MsgType::kReset) {
        if (ack.status != proto::AckStatus::kOk) violation(describe(m) + ": RESET is always acknowledged ok");
        drop_in_flight_before(s.order);
        params_.reset();
      } else {
        violation(describe(m) + ": ACK of a message that is not CONFIGURE or RESET");
      }
      return;
    }
    case MsgType::kPong: {
      const auto pong = decode_as<proto::Pong>(m);
      answered_control(m, "PONG", [&](const Sent& s) {
        return s.type == static_cast<std::uint8_t>(MsgType::kPing) && s.nonce == pong.nonce;
      });
      return;
    }
    case MsgType::kLinkStats:
      answered_control(m, "LINK_STATS", [](const Sent& s) {
        return s.type == static_cast<std::uint8_t>(MsgType::kLinkStatsRequest);
      });
      return;
    case MsgType::kError: {
      const auto e = decode_as<proto::Error>(m);
      if (!pending_.empty()) {
        const Sent& s = pending_.front();
        const bool refs_front = s.expect == Expect::kBadFrame
                                    ? e.code == proto::ErrorCode::kBadFrame && e.ref_type == 0 && e.ref_seq == 0
                                    : e.ref_type == s.type && e.ref_seq == s.seq;
        if (refs_front) {
          if (s.type == static_cast<std::uint8_t>(MsgType::kHello) && s.expect == Expect::kAnswer) {
            drop_in_flight_before(s.order);  // a mismatched HELLO ends the session too
            params_.reset();
          }
          pending_.pop_front();
          return;
        }
      }
      if (e.ref_type == static_cast<std::uint8_t>(MsgType::kFramePair)) {
        if (in_flight_.empty() || in_flight_.front().seq != e.ref_seq) {
          violation(describe(m) + ": ERROR for a FRAME_PAIR that is not the oldest in flight");
          return;
        }
        in_flight_.pop_front();
        return;
      }
      answered_control(m, "ERROR", [](const Sent&) { return false; });
      return;
    }
    case MsgType::kResult: {
      auto r = std::make_unique<proto::Result>(decode_as<proto::Result>(m));
      if (in_flight_.empty() || in_flight_.front().frame_seq != r->frame_seq) {
        violation(describe(m) + (in_flight_.empty() ? ": RESULT with no FRAME_PAIR in flight"
                                                     : ": RESULT does not answer the oldest FRAME_PAIR in flight (frame_seq " +
                                                           std::to_string(in_flight_.front().frame_seq) + ")"));
        return;
      }
      in_flight_.pop_front();
      check_result(*r);
      last_result_ = *r;
      return;
    }
    case MsgType::kPing: {
      // Either side may PING; the host answers.
      const auto ping = decode_as<proto::Ping>(m);
      proto::Pong pong;
      pong.nonce = ping.nonce;
      pong.ping_sender_time = ping.sender_time;
      send(pong);
      return;
    }
    default: violation(describe(m) + ": not a board -> host type"); return;
  }
}

// PROTOCOL.md section 4.6.1.
void Peer::check_result(const proto::Result& r) {
  std::vector<std::string> bad;
  auto require = [&](bool ok, const std::string& what) {
    if (!ok) bad.push_back(what);
  };
  const auto f = [](float v) { return std::isfinite(v); };
  if (board_info_) require(r.clock_unit == board_info_->clock_unit, "clock_unit differs from BOARD_INFO's");
  require(r.board_rx_time <= r.board_done_time, "board_rx_time > board_done_time");
  std::uint64_t stages = 0;
  bool saturated = false;
  for (std::uint32_t t : r.stage_time) {
    stages += t;
    saturated = saturated || t == 0xFFFFFFFFu;
  }
  require(saturated || stages <= r.board_done_time - r.board_rx_time, "stage_time sum exceeds done - rx");
  if (last_result_) {
    require(r.board_rx_time >= last_result_->board_rx_time, "board_rx_time went backwards");
    require(r.board_done_time >= last_result_->board_done_time, "board_done_time went backwards");
  }
  if (board_info_) {
    require(r.stack_high_water_bytes <= std::uint64_t{board_info_->ram_bytes} + board_info_->ccm_bytes ||
                (board_info_->ram_bytes == 0 && board_info_->ccm_bytes == 0),
            "stack_high_water_bytes beyond the board's RAM");
  }
  require(r.stereo_evaluated <= proto::kImagePixels, "stereo_evaluated > 128 x 96");
  require(r.stereo_matched <= r.stereo_evaluated, "stereo_matched > stereo_evaluated");
  if (params_) require(r.gate_count <= params_->n_max_gates, "gate_count > n_max_gates");
  constexpr float kPi = 3.14159274f;  // pi rounded up to float
  const float fov_x = 57.4f * 3.14159265f / 180.0f;
  const float fov_y = 44.5f * 3.14159265f / 180.0f;
  auto check_gate = [&](const proto::Gate& g, const std::string& who) {
    require(f(g.cx) && f(g.cy) && f(g.half_width) && f(g.half_height) && f(g.theta) && f(g.fitness) &&
                f(g.bearing_rad) && f(g.elevation_rad) && f(g.width_rad) && f(g.height_rad),
            who + ": a field is not finite");
    if (params_) require(g.fitness > params_->min_fitness, who + ": fitness not above min_fitness");
    require(g.fitness <= 1.0f, who + ": fitness > 1");
    require(g.sides >= 2 && g.sides <= 4, who + ": sides not 2..4");
    require(g.half_width >= 0 && g.half_height >= 0, who + ": negative half extent");
    require(std::fabs(g.theta) <= kPi, who + ": |theta| > pi");
    require(std::fabs(g.bearing_rad - (g.cx - 64.0f) / 128.0f * fov_x) <= 1e-4f, who + ": bearing_rad");
    require(std::fabs(g.elevation_rad + (g.cy - 48.0f) / 96.0f * fov_y) <= 1e-4f, who + ": elevation_rad");
    require(std::fabs(g.width_rad - 2.0f * g.half_width / 128.0f * fov_x) <= 1e-4f, who + ": width_rad");
    require(std::fabs(g.height_rad - 2.0f * g.half_height / 96.0f * fov_y) <= 1e-4f, who + ": height_rad");
  };
  for (std::size_t i = 0; i < r.gate_count; ++i) check_gate(r.gates[i], "gate " + std::to_string(i));
  require(r.door_valid <= 1, "door_valid not 0/1");
  if (r.door_valid == 0) require(gate_is_zero(r.door), "door not all zero with door_valid = 0");
  if (r.door_valid == 1) {
    bool listed = false;
    for (std::size_t i = 0; i < r.gate_count; ++i) listed = listed || same_gate(r.gates[i], r.door);
    require(listed, "the door is not one of the gates");
    if (params_) {
      require(r.door.sides == params_->door_sides, "door sides != door_sides");
      require(r.door.half_height >= params_->door_aspect_min * r.door.half_width, "door wider than door_aspect_min allows");
    }
  }
  const auto& d = r.droplet;
  require(d.low_texture <= 1, "droplet.low_texture not 0/1");
  require(d.turn_direction == 1 || d.turn_direction == -1, "droplet.turn_direction not +-1");
  require(f(d.turn_rate_rps), "droplet.turn_rate_rps not finite");
  if (d.phase == proto::DropletPhase::kStraight) require(d.turn_rate_rps == 0.0f, "droplet.turn_rate_rps not 0 in phase straight");
  if (params_) {
    require(std::fabs(d.turn_rate_rps) <= params_->max_turn_rate_rps, "|droplet.turn_rate_rps| > max_turn_rate_rps");
  }
  require(d.low_texture == 0 || d.phase == proto::DropletPhase::kAvoiding, "low_texture without avoiding");
  require(std::uint32_t{d.matches_left} + d.matches_right <= r.stereo_matched, "droplet matches > stereo_matched");
  require(d.points_inside <= std::uint32_t{d.matches_left} + d.matches_right, "points_inside > matches");
  require(f(r.control.turn_rate_rps) && f(r.control.heading_setpoint_rad), "control output not finite");
  if (params_) require(std::fabs(r.control.turn_rate_rps) <= params_->max_turn_rate_rps, "|control.turn_rate_rps| > max_turn_rate_rps");
  for (const auto& b : bad) violation("RESULT frame_seq " + std::to_string(r.frame_seq) + ": " + b + " (section 4.6.1)");
}

std::vector<Msg> Peer::take() {
  std::vector<Msg> out(inbox_.begin(), inbox_.end());
  inbox_.clear();
  return out;
}

std::vector<Msg> Peer::until(const std::function<bool(const Msg&)>& pred, const std::string& what) {
  for (;;) {
    for (std::size_t i = 0; i < inbox_.size(); ++i) {
      if (!pred(inbox_[i])) continue;
      std::vector<Msg> out(inbox_.begin(), inbox_.begin() + static_cast<std::ptrdiff_t>(i + 1));
      inbox_.erase(inbox_.begin(), inbox_.begin() + static_cast<std::ptrdiff_t>(i + 1));
      return out;
    }
    if (!pump(backend_.answer_timeout())) {
      std::string got;
      for (const auto& m : inbox_) got += "\n  received: " + describe(m);
      violation("no " + what + " within " + std::to_string(backend_.answer_timeout().count()) + " ms" + got);
      return take();
    }
  }
}

std::vector<Msg> Peer::barrier() {
  proto::Ping ping;
  ping.nonce = ++nonce_;
  ping.sender_time = 42;
  send(ping);
  const std::uint32_t nonce = ping.nonce;
  auto got = until([nonce](const Msg& m) { return m.is(MsgType::kPong) && decode_as<proto::Pong>(m).nonce == nonce; },
                   "PONG of the barrier PING");
  if (!got.empty() && got.back().is(MsgType::kPong)) got.pop_back();
  return got;
}

std::vector<Msg> Peer::settle() {
  while (!in_flight_.empty()) {
    if (!pump(backend_.answer_timeout())) {
      violation(std::to_string(in_flight_.size()) + " FRAME_PAIR(s) unanswered after " +
                std::to_string(backend_.answer_timeout().count()) + " ms");
      in_flight_.clear();
    }
  }
  std::vector<Msg> all = take();
  const auto rest = barrier();
  all.insert(all.end(), rest.begin(), rest.end());
  return all;
}

proto::BoardInfo Peer::hello(std::uint32_t schema_hash) {
  proto::Hello hello;
  hello.schema_hash = schema_hash != 0 ? schema_hash : proto::kSchemaHash;
  hello.host_time_ns = 1;
  const SentInfo s = send(hello);
  const auto got = until(
      [&](const Msg& m) {
        return m.is(MsgType::kBoardInfo) || (m.is(MsgType::kError) && decode_as<proto::Error>(m).ref_seq == s.seq);
      },
      "answer to HELLO");
  if (got.empty() || !got.back().is(MsgType::kBoardInfo)) return proto::BoardInfo{};
  return decode_as<proto::BoardInfo>(got.back());
}

void Peer::configure(const proto::AlgorithmParams& params) {
  proto::Configure c;
  c.params = params;
  const SentInfo s = send(c);
  const auto got = until(
      [&](const Msg& m) {
        return (m.is(MsgType::kAck) && decode_as<proto::Ack>(m).acked_seq == s.seq) ||
               (m.is(MsgType::kError) && decode_as<proto::Error>(m).ref_seq == s.seq);
      },
      "answer to CONFIGURE");
  if (got.empty() || !got.back().is(MsgType::kAck) || decode_as<proto::Ack>(got.back()).status != proto::AckStatus::kOk) {
    violation("CONFIGURE was not acknowledged ok: " + (got.empty() ? std::string("nothing") : describe(got.back())));
  }
}

proto::LinkStats Peer::link_stats() {
  send(proto::LinkStatsRequest{});
  const auto got = until([](const Msg& m) { return m.is(MsgType::kLinkStats); }, "LINK_STATS");
  if (got.empty() || !got.back().is(MsgType::kLinkStats)) return proto::LinkStats{};
  return decode_as<proto::LinkStats>(got.back());
}

void Peer::new_session(const proto::AlgorithmParams& params) {
  // A leading 0x00 ends whatever partial frame an earlier test left (section 1).
  send_bytes(Bytes{0});
  const auto info = hello();
  if (info.schema_hash != proto::kSchemaHash) violation("no BOARD_INFO with the host's schema hash");
  configure(params);
  take();
}

}  // namespace stereohil::conformance
