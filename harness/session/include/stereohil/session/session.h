// The session engine: handshake, configure, credit-limited and paced frame streaming, result
// matching, timing per SPEC §5. Every board (stub, serial, TCP, later USB and QEMU) runs through
// this one engine; only the ByteStream differs.
//
// Threading: everything runs on the io_context's single thread (the implicit strand). Handlers
// come in do_x / on_x pairs: do_x starts an operation, on_x is its completion. Storage goes to the
// store's writer thread, so disk latency never delays a read or a write on the link.
#pragma once
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "stereohil/protocol/decoder.h"
#include "stereohil/protocol/frame.h"
#include "stereohil/protocol/messages.h"
#include "stereohil/session/source.h"
#include "stereohil/store/store.h"
#include "stereohil/transport/byte_stream.h"

namespace stereohil::session {

enum class RateMode { kFixed, kMax, kLockstep };

struct SessionOptions {
  RateMode rate_mode = RateMode::kFixed;
  double rate_hz = 26.0;            // kFixed only
  std::size_t frames = 0;           // 0 = one pass over the source; more loops over it
  proto::AlgorithmParams params;
  std::chrono::milliseconds handshake_timeout{5000};
  std::chrono::milliseconds hello_retry{500};
  std::chrono::milliseconds result_timeout{2000};   // raised automatically for slow links
  bool progress = false;            // progress line on stderr
  // Compute budget per frame in the board's own unit; 0 = derive from the clock unit.
  double instructions_cpi = 1.4;    // cycles per instruction used to judge instruction counts
};

struct LinkBudget {
  std::size_t wire_bytes_per_pair = 0;   // a FRAME_PAIR frame as sent (header, CRC, COBS)
  std::optional<double> link_bytes_per_second;
  std::optional<double> max_pairs_per_second;
  double requested_hz = 0;               // 0 for max / lockstep
  double effective_hz = 0;               // what the run will use (0 for max / lockstep)
  bool limited = false;                  // the link cannot carry the requested rate
  std::string message;                   // one plain sentence for the user
};

struct Percentiles {
  double p50 = 0, p95 = 0, p99 = 0, max = 0;
  std::size_t count = 0;
};

struct SessionOutcome {
  std::string status = "failed";          // completed | aborted | failed
  std::string reason;                     // why, when not completed
  nlohmann::json board_info;              // identity as reported
  LinkBudget link_budget;
  std::size_t frames_sent = 0;
  std::size_t results_received = 0;
  std::size_t frames_lost = 0;
  std::size_t deadline_misses = 0;
  std::size_t doors_detected = 0;
  std::size_t errors_from_board = 0;
  double deadline_ms = 0;
  Percentiles latency_ms;                 // host domain: result arrival - send start
  Percentiles link_ms;                    // host domain: send end - send start
  Percentiles pacing_error_ms;            // host domain: |actual - scheduled| send start
  std::string board_time_unit;            // ns | instructions | cycles
  Percentiles board_compute;              // board domain: sum of stage times
  Percentiles board_total;                // board domain: done - receive
  Percentiles stage[proto::kStageCount];  // board domain, per stage
  double budget_per_frame = 0;            // in board_time_unit
  std::size_t budget_overruns = 0;        // frames whose compute exceeded the budget
  std::optional<std::uint32_t> stack_high_water_bytes;
  proto::LinkStats host_link;
  std::optional<proto::LinkStats> board_link;
  double elapsed_s = 0;
  double achieved_hz = 0;
  std::size_t board_resets = 0;           // closed loop: RESET + CONFIGURE between attempts
  nlohmann::json evaluation;              // the source's verdict (accuracy, mission), or null
};

std::string clock_unit_name(proto::ClockUnit unit);
nlohmann::json board_info_to_json(const proto::BoardInfo& info);
nlohmann::json link_stats_to_json(const proto::LinkStats& stats);
Percentiles percentiles(std::vector<double> values);  // nearest rank

// The per-frame compute budget (SPEC §2) expressed in the board's clock unit.
double compute_budget(proto::ClockUnit unit, double instructions_cpi);

LinkBudget plan_link(const transport::LinkInfo& link, const SessionOptions& options);

class Session {
 public:
  Session(boost::asio::io_context& io, transport::ByteStream& stream, FrameSource& source,
          store::Store& store, std::int64_t run_id, SessionOptions options);

  // Runs the session to its end on the calling thread (io.run()).
  SessionOutcome run();
  // Stops the session as aborted (safe from a handler on the io thread, e.g. a signal_set).
  void abort(const std::string& reason);

  // Called with every event the session records (board logs, errors, protocol faults).
  std::function<void(const store::EventRow&)> on_event;
  // Called once the board identity is known (before configure): identity, board clock unit and
  // the compute budget per frame in that unit.
  std::function<void(const nlohmann::json&, const std::string&, double)> on_board_info;
  // Called once when the session ends, so the owner can cancel its own waits (signal sets).
  std::function<void()> on_end;

 private:
  struct InFlight {
    std::size_t index = 0;          // position in the run
    std::uint32_t header_seq = 0;
    std::int64_t scheduled_ns = 0;  // 0 when unpaced
    std::int64_t send_start_ns = 0;
    std::int64_t send_end_ns = 0;   // 0 until the write completes
  };
  struct Outgoing {
    std::vector<std::uint8_t> bytes;
    std::optional<std::uint32_t> frame_seq;  // set for FRAME_PAIR
  };

  void do_read();
  void on_read(const boost::system::error_code& ec, std::size_t n);
  void on_message(const proto::Frame& frame, std::int64_t arrival_ns);
  void on_board_info_msg(const proto::BoardInfo& info);
  void on_ack(const proto::Ack& ack);
  void on_result(const proto::Result& result, std::int64_t arrival_ns);
  void on_error_msg(const proto::Error& error);

  void do_hello();
  void do_configure();
  void do_board_reset();
  void do_pump();
  void do_send_frame(std::size_t index, std::int64_t scheduled_ns);
  void do_write();
  void on_write(const boost::system::error_code& ec, std::size_t n);
  void do_check_timeouts();
  void do_finish();
  void do_progress();

  template <typename M>
  void queue(const M& message, std::optional<std::uint32_t> frame_seq = std::nullopt);

  void lose(std::uint32_t frame_seq, const std::string& why);
  void record_frame(const InFlight& f, const proto::Result* result, std::int64_t arrival_ns);
  void event(const std::string& kind, const std::string& level, const std::string& text);
  void fail(const std::string& reason);
  void end(const std::string& status, const std::string& reason);
  bool all_accounted() const;
  std::size_t credits_available() const;

  boost::asio::io_context& io_;
  transport::ByteStream& stream_;
  FrameSource& source_;
  store::Store& store_;
  std::int64_t run_id_;
  SessionOptions options_;

  enum class Phase { kHandshake, kConfigure, kStreaming, kResetting, kDraining, kStats, kDone };
  Phase phase_ = Phase::kHandshake;
  SessionOutcome outcome_;

  std::vector<std::uint8_t> rx_buffer_;
  std::vector<std::uint8_t> read_chunk_;
  std::unique_ptr<proto::Result> rx_result_;
  std::vector<std::vector<std::uint8_t>> spare_buffers_;
  proto::StreamDecoder decoder_;
  bool reading_ = false;

  std::deque<Outgoing> write_queue_;
  bool writing_ = false;
  std::uint32_t tx_seq_ = 0;

  boost::asio::steady_timer handshake_timer_;
  boost::asio::steady_timer hello_timer_;
  boost::asio::steady_timer pace_timer_;
  boost::asio::steady_timer timeout_timer_;
  boost::asio::steady_timer progress_timer_;
  bool pace_armed_ = false;

  proto::BoardInfo board_{};
  std::uint32_t configure_seq_ = 0;
  std::uint32_t reset_seq_ = 0;
  std::size_t reset_done_for_ = static_cast<std::size_t>(-1);  // frame index already reset for
  std::size_t credits_ = 0;
  std::size_t total_frames_ = 0;
  std::size_t next_index_ = 0;
  std::int64_t t0_ns_ = 0;
  std::int64_t first_send_ns_ = 0, last_send_ns_ = 0;
  std::int64_t period_ns_ = 0;
  std::map<std::uint32_t, InFlight> in_flight_;  // by frame_seq (= run index)
  std::vector<double> latency_, link_, pacing_, compute_, total_, stages_[proto::kStageCount];
  std::size_t accounted_ = 0;
};

}  // namespace stereohil::session
