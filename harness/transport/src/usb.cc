#include "stereohil/transport/usb.h"

#include <libusb.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/post.hpp>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <thread>

#include "stereohil/transport/transports.h"

namespace stereohil::transport {
namespace asio = boost::asio;
namespace usb = drivers::usb;

// ---- errors ----------------------------------------------------------------------------------

namespace {

class UsbCategory final : public boost::system::error_category {
 public:
  const char* name() const noexcept override { return "stereohil.usb"; }
  std::string message(int ev) const override {
    switch (static_cast<UsbErrc>(ev)) {
      case UsbErrc::kStall: return "usb: the board's endpoint kept stalling after clear-halt retries";
      case UsbErrc::kTimeout: return "usb: bulk OUT transfer timed out (the board stopped taking data)";
      case UsbErrc::kShortWrite: return "usb: short write (the board took fewer bytes than were sent)";
      case UsbErrc::kBabble: return "usb: babble (the board sent more than the transfer asked for)";
      case UsbErrc::kRemoved: return "usb: the board was removed";
      case UsbErrc::kTransfer: return "usb: transfer error";
    }
    return "usb: unknown error";
  }
};

}  // namespace

const boost::system::error_category& usb_category() {
  static const UsbCategory category;
  return category;
}

boost::system::error_code make_error_code(UsbErrc e) { return {static_cast<int>(e), usb_category()}; }

namespace {

// ---- enumeration -------------------------------------------------------------------------------

// One libusb context for the whole process, made at first use and never exited.
//
// A context per open (as this file had) races libusb 1.0.26 itself when a board goes away: a new
// context is on libusb's list of live contexts from the start of libusb_init, but only takes
// hot-plug messages once its first scan is done. A device that leaves inside that window is
// unlinked from the new context's device list with no DEVICE_LEFT message to drop the list's
// reference (core.c usbi_disconnect_device -> hotplug.c usbi_hotplug_notification returns early
// while !hotplug_ready), so the libusb_device is leaked. The reconnect path opened a context at
// exactly that moment (the write that found the board gone), and LeakSanitizer caught it about once
// in 80 runs of the unplug tests under load (ASAN_OPTIONS=fast_unwind_on_malloc=0 names
// libusb_init in UsbArrivalWatch's constructor as the allocation's caller). With one context the
// window is the process's first USB call only. libusb_get_device_list on it first drains pending
// udev events (linux_udev_hotplug_poll), so a board plugged in since is listed without a rescan.
//
// Arrivals are counted here, by one hot-plug callback registered with the context and never
// deregistered: callbacks run on whichever thread handles the context's events, so a callback
// owned by a watch could still be running when the watch is destroyed.
struct UsbContext {
  libusb_context* ctx = nullptr;
  bool hotplug = false;

  UsbContext() {
    const int r = libusb_init(&ctx);
    if (r != 0) throw TransportError(std::string("usb: libusb_init: ") + libusb_strerror(r));
    if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) == 0) return;
    hotplug = libusb_hotplug_register_callback(ctx, LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED, LIBUSB_HOTPLUG_NO_FLAGS,
                                               LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
                                               LIBUSB_HOTPLUG_MATCH_ANY, &UsbContext::on_arrival, this,
                                               nullptr) == LIBUSB_SUCCESS;
  }
  UsbContext(const UsbContext&) = delete;
  UsbContext& operator=(const UsbContext&) = delete;

  // Arrivals so far of devices with this VID/PID.
  std::uint64_t arrivals(std::uint16_t vid, std::uint16_t pid) {
    std::lock_guard lock(m_);
    const auto it = arrivals_.find(key(vid, pid));
    return it == arrivals_.end() ? 0 : it->second;
  }

 private:
  static std::uint32_t key(std::uint16_t vid, std::uint16_t pid) { return std::uint32_t{vid} << 16 | pid; }

  static int LIBUSB_CALL on_arrival(libusb_context*, libusb_device* dev, libusb_hotplug_event, void* self) {
    auto& c = *static_cast<UsbContext*>(self);
    libusb_device_descriptor desc{};
    if (libusb_get_device_descriptor(dev, &desc) == 0) {
      std::lock_guard lock(c.m_);
      ++c.arrivals_[key(desc.idVendor, desc.idProduct)];
    }
    return 0;  // stay registered
  }

  std::mutex m_;
  std::map<std::uint32_t, std::uint64_t> arrivals_;
};

// Throws TransportError when libusb cannot start (and tries again at the next call).
UsbContext& usb_context() {
  // Never destroyed: stream and watch threads may still handle its events while statics go.
  static UsbContext* const instance = new UsbContext();
  return *instance;
}

struct DeviceList {
  libusb_device** list = nullptr;
  ssize_t count = 0;
  explicit DeviceList(libusb_context* ctx) {
    count = libusb_get_device_list(ctx, &list);
    if (count < 0) throw TransportError(std::string("usb: cannot list devices: ") + libusb_strerror(static_cast<int>(count)));
  }
  ~DeviceList() {
    if (list != nullptr) libusb_free_device_list(list, 1);
  }
  DeviceList(const DeviceList&) = delete;
  DeviceList& operator=(const DeviceList&) = delete;
};

bool has_board_interface(libusb_device* dev) {
  libusb_config_descriptor* config = nullptr;
  if (libusb_get_active_config_descriptor(dev, &config) != 0 &&
      libusb_get_config_descriptor(dev, 0, &config) != 0) {
    return false;
  }
  bool found = false;
  for (int i = 0; i < config->bNumInterfaces && !found; ++i) {
    const libusb_interface& itf = config->interface[i];
    for (int a = 0; a < itf.num_altsetting; ++a) {
      const libusb_interface_descriptor& d = itf.altsetting[a];
      if (d.bInterfaceNumber == usb::kInterfaceNumber && d.bInterfaceClass == usb::kInterfaceClass &&
          d.bInterfaceSubClass == usb::kInterfaceSubclass && d.bInterfaceProtocol == usb::kInterfaceProtocol) {
        found = true;
      }
    }
  }
  libusb_free_config_descriptor(config);
  return found;
}

bool matches(libusb_device* dev, const UsbMatch& match, libusb_device_descriptor* desc) {
  if (libusb_get_device_descriptor(dev, desc) != 0) return false;
  return desc->idVendor == match.vid && desc->idProduct == match.pid && has_board_interface(dev);
}

std::string speed_name(int speed) {
  switch (speed) {
    case LIBUSB_SPEED_LOW: return "low";
    case LIBUSB_SPEED_FULL: return "full";
    case LIBUSB_SPEED_HIGH: return "high";
    case LIBUSB_SPEED_SUPER: return "super";
    default: return "unknown";
  }
}

std::string port_path(libusb_device* dev) {
  std::uint8_t ports[8];
  const int n = libusb_get_port_numbers(dev, ports, sizeof ports);
  std::string s = std::to_string(libusb_get_bus_number(dev));
  for (int i = 0; i < n; ++i) s += (i == 0 ? "-" : ".") + std::to_string(ports[i]);
  return s;
}

std::string string_descriptor(libusb_device_handle* h, std::uint8_t index) {
  if (index == 0) return {};
  unsigned char text[256] = {};
  const int n = libusb_get_string_descriptor_ascii(h, index, text, sizeof text);
  return n > 0 ? std::string(reinterpret_cast<const char*>(text), static_cast<std::size_t>(n)) : std::string();
}

std::string hex4(std::uint16_t v) {
  char s[5];
  std::snprintf(s, sizeof s, "%04x", v);
  return s;
}

std::string open_error(int r) {
  if (r == LIBUSB_ERROR_ACCESS) {
    return "permission denied (a udev rule giving your user access to the device is needed; see "
           "firmware_stub/board/README.md)";
  }
  return libusb_strerror(r);
}

UsbBoard describe(libusb_device* dev, const libusb_device_descriptor& desc, libusb_device_handle* h) {
  UsbBoard b;
  b.vid = desc.idVendor;
  b.pid = desc.idProduct;
  b.bus = libusb_get_bus_number(dev);
  b.address = libusb_get_device_address(dev);
  b.port = port_path(dev);
  b.speed = speed_name(libusb_get_device_speed(dev));
  if (h != nullptr) {
    b.serial = string_descriptor(h, desc.iSerialNumber);
    b.manufacturer = string_descriptor(h, desc.iManufacturer);
    b.product = string_descriptor(h, desc.iProduct);
    if (b.serial.empty()) b.error = "the serial-number string did not read";
  }
  return b;
}

// ---- the stream ------------------------------------------------------------------------------

using Handler = ByteStream::Handler;

struct UsbState : std::enable_shared_from_this<UsbState> {
  asio::any_io_executor executor;
  UsbOptions options;
  libusb_context* ctx = nullptr;  // the process's (usb_context), not this stream's own
  libusb_device_handle* handle = nullptr;
  std::thread events;
  std::atomic<bool> stop_events{false};

  std::mutex m;
  std::condition_variable cv;
  int in_flight = 0;  // transfers submitted whose callback has not run
  bool closing = false;
  // Reads: bytes received and not yet read, and the error that ended reading (sticky).
  std::vector<std::uint8_t> rx;
  std::size_t rx_offset = 0;
  boost::system::error_code rx_error;
  std::vector<libusb_transfer*> in_transfers;
  std::vector<std::vector<std::uint8_t>> in_buffers;
  // Writes: one at a time.
  libusb_transfer* out_transfer = nullptr;
  const std::uint8_t* write_data = nullptr;
  std::size_t write_size = 0, write_done = 0;
  int write_stalls = 0;
  // Executor-only: the pending read and write.
  Handler read_handler, write_handler;
  asio::mutable_buffer read_buffer;

  ~UsbState() {
    for (auto* t : in_transfers) libusb_free_transfer(t);
    if (out_transfer != nullptr) libusb_free_transfer(out_transfer);
    if (handle != nullptr) {
      libusb_release_interface(handle, usb::kInterfaceNumber);
      libusb_close(handle);
    }
  }

  static boost::system::error_code error_of(int status) {
    switch (status) {
      case LIBUSB_TRANSFER_TIMED_OUT: return make_error_code(UsbErrc::kTimeout);
      case LIBUSB_TRANSFER_STALL: return make_error_code(UsbErrc::kStall);
      case LIBUSB_TRANSFER_NO_DEVICE: return make_error_code(UsbErrc::kRemoved);
      case LIBUSB_TRANSFER_OVERFLOW: return make_error_code(UsbErrc::kBabble);
      case LIBUSB_TRANSFER_CANCELLED: return asio::error::operation_aborted;
      default: return make_error_code(UsbErrc::kTransfer);
    }
  }
  static boost::system::error_code error_of_submit(int r) {
    return r == LIBUSB_ERROR_NO_DEVICE ? make_error_code(UsbErrc::kRemoved) : make_error_code(UsbErrc::kTransfer);
  }

  // Event thread -> executor.
  void post(void (UsbState::*what)()) {
    asio::post(executor, [weak = weak_from_this(), what] {
      if (auto self = weak.lock()) ((*self).*what)();
    });
  }

  void run_events() {
    while (!stop_events.load()) {
      timeval tv{0, 200000};
      libusb_handle_events_timeout_completed(ctx, &tv, nullptr);
    }
  }

  // Caller holds m.
  bool submit(libusb_transfer* t) {
    const int r = libusb_submit_transfer(t);
    if (r == 0) {
      ++in_flight;
      return true;
    }
    if (t->endpoint == usb::kEndpointIn) {
      if (!rx_error) rx_error = error_of_submit(r);
    }
    return false;
  }

  void done_one() {
    --in_flight;
    cv.notify_all();
  }

  // ---- reading ----
  static void LIBUSB_CALL in_callback(libusb_transfer* t) { static_cast<UsbState*>(t->user_data)->on_in(t); }

  void on_in(libusb_transfer* t) {
    bool stalled = false;
    {
      std::lock_guard lock(m);
      done_one();
      rx.insert(rx.end(), t->buffer, t->buffer + t->actual_length);
      if (t->status == LIBUSB_TRANSFER_COMPLETED) {
        // A short transfer is the normal end of a burst: the board had no more to say.
        if (!closing && !rx_error) submit(t);
      } else if (t->status == LIBUSB_TRANSFER_STALL && !closing && !rx_error) {
        stalled = true;
      } else if (!closing && !rx_error) {
        rx_error = error_of(t->status);
      }
    }
    if (stalled) {
      // CLEAR_HALT is a synchronous ioctl (no event handling), so it may run here; not under m,
      // which the executor's reads take.
      const bool cleared = ++read_stalls <= options.stall_retries && libusb_clear_halt(handle, usb::kEndpointIn) == 0;
      std::lock_guard lock(m);
      if (cleared && !closing) {
        submit(t);
      } else if (!rx_error) {
        rx_error = make_error_code(UsbErrc::kStall);
      }
    }
    post(&UsbState::deliver_read);
  }
  std::atomic<int> read_stalls{0};

  void deliver_read() {
    if (!read_handler) return;
    std::size_t n = 0;
    boost::system::error_code ec;
    {
      std::lock_guard lock(m);
      const std::size_t avail = rx.size() - rx_offset;
      if (avail > 0) {
        n = std::min(avail, read_buffer.size());
        std::memcpy(read_buffer.data(), rx.data() + rx_offset, n);
        rx_offset += n;
        if (rx_offset == rx.size()) {
          rx.clear();
          rx_offset = 0;
        }
        read_stalls.store(0);  // data flows again: the stall was dealt with
      } else if (rx_error) {
        ec = rx_error;
      } else {
        return;  // nothing yet
      }
    }
    Handler h = std::move(read_handler);
    read_handler = nullptr;
    h(ec, n);
  }

  // ---- writing ----
  static void LIBUSB_CALL out_callback(libusb_transfer* t) { static_cast<UsbState*>(t->user_data)->on_out(t); }

  boost::system::error_code write_error;

  unsigned write_timeout_ms(std::size_t bytes) const {
    const double link_ms = static_cast<double>(bytes) / kUsbFullSpeedBytesPerSecond * 1000.0;
    return static_cast<unsigned>(options.write_timeout.count() + static_cast<long long>(link_ms * 2.0));
  }

  // Caller holds m.
  bool submit_write_remainder() {
    libusb_fill_bulk_transfer(out_transfer, handle, usb::kEndpointOut,
                              const_cast<unsigned char*>(write_data + write_done),
                              static_cast<int>(write_size - write_done), &UsbState::out_callback, this,
                              write_timeout_ms(write_size - write_done));
    const int r = libusb_submit_transfer(out_transfer);
    if (r != 0) {
      write_error = error_of_submit(r);
      return false;
    }
    ++in_flight;
    return true;
  }

  void on_out(libusb_transfer* t) {
    bool stalled = false;
    {
      std::lock_guard lock(m);
      done_one();
      write_done += static_cast<std::size_t>(t->actual_length);
      if (t->status == LIBUSB_TRANSFER_COMPLETED) {
        if (write_done < write_size) write_error = make_error_code(UsbErrc::kShortWrite);
      } else if (t->status == LIBUSB_TRANSFER_STALL && !closing) {
        stalled = true;
      } else {
        write_error = error_of(t->status);
      }
    }
    if (stalled) {
      const bool cleared = ++write_stalls <= options.stall_retries && libusb_clear_halt(handle, usb::kEndpointOut) == 0;
      std::lock_guard lock(m);
      if (!cleared) {
        write_error = make_error_code(UsbErrc::kStall);
      } else if (!closing && submit_write_remainder()) {
        return;  // the rest goes again
      }
    }
    post(&UsbState::deliver_write);
  }

  void deliver_write() {
    if (!write_handler) return;
    boost::system::error_code ec;
    std::size_t n;
    {
      std::lock_guard lock(m);
      ec = write_error;
      n = write_done;
      write_error.clear();
    }
    Handler h = std::move(write_handler);
    write_handler = nullptr;
    h(ec, n);
  }

  // ---- shutdown ----
  void cancel_all() {
    std::unique_lock lock(m);
    closing = true;
    for (auto* t : in_transfers) libusb_cancel_transfer(t);
    if (out_transfer != nullptr) libusb_cancel_transfer(out_transfer);
  }

  void shutdown() {
    cancel_all();
    {
      std::unique_lock lock(m);
      // Cancelled transfers come back within a frame or two; a device that vanished, at once.
      cv.wait_for(lock, std::chrono::seconds(5), [&] { return in_flight == 0; });
    }
    stop_events = true;
    libusb_interrupt_event_handler(ctx);
    if (events.joinable()) events.join();
  }
};

class UsbStream final : public ByteStream {
 public:
  UsbStream(std::shared_ptr<UsbState> state, LinkInfo link, nlohmann::json settings)
      : state_(std::move(state)), link_(std::move(link)), settings_(std::move(settings)) {}
  ~UsbStream() override { state_->shutdown(); }

  asio::any_io_executor get_executor() override { return state_->executor; }

  void async_read_some(asio::mutable_buffer buffer, Handler handler) override {
    UsbState& s = *state_;
    if (s.read_handler) {
      asio::post(s.executor, [h = std::move(handler)] { h(asio::error::in_progress, 0); });
      return;
    }
    {
      std::lock_guard lock(s.m);
      if (s.closing) {
        asio::post(s.executor, [h = std::move(handler)] { h(asio::error::operation_aborted, 0); });
        return;
      }
    }
    s.read_handler = std::move(handler);
    s.read_buffer = buffer;
    s.post(&UsbState::deliver_read);
  }

  void async_write(asio::const_buffer buffer, Handler handler) override {
    UsbState& s = *state_;
    if (s.write_handler) {
      asio::post(s.executor, [h = std::move(handler)] { h(asio::error::in_progress, 0); });
      return;
    }
    s.write_handler = std::move(handler);
    std::lock_guard lock(s.m);
    s.write_data = static_cast<const std::uint8_t*>(buffer.data());
    s.write_size = buffer.size();
    s.write_done = 0;
    s.write_stalls = 0;
    s.write_error.clear();
    if (s.closing) {
      s.write_error = asio::error::operation_aborted;
    } else if (s.write_size == 0 || s.submit_write_remainder()) {
      if (s.write_size > 0) return;
    }
    s.post(&UsbState::deliver_write);
  }

  void close() override {
    state_->cancel_all();
    // Handlers still pending complete with operation_aborted, as Asio's own streams do.
    UsbState& s = *state_;
    if (s.read_handler) {
      asio::post(s.executor, [h = std::move(s.read_handler)] { h(asio::error::operation_aborted, 0); });
      s.read_handler = nullptr;
    }
  }

  LinkInfo link() const override { return link_; }
  nlohmann::json settings() const override { return settings_; }

 private:
  std::shared_ptr<UsbState> state_;
  LinkInfo link_;
  nlohmann::json settings_;
};

}  // namespace

// ---- arrivals ---------------------------------------------------------------------------------

struct UsbArrivalWatch::Impl {
  UsbContext& usb = usb_context();
  UsbMatch match;
  std::uint64_t seen = 0;  // arrivals of `match` counted when last asked
  std::atomic<bool> stop{false};
  std::thread events;
};

UsbArrivalWatch::UsbArrivalWatch(const UsbMatch& match) : impl_(std::make_unique<Impl>()) {
  impl_->match = match;
  if (!impl_->usb.hotplug) return;  // no hot-plug: the caller polls
  impl_->seen = impl_->usb.arrivals(match.vid, match.pid);
  // Hot-plug callbacks run only where the context's events are handled; no stream may be open
  // while a board is awaited, so the watch handles them itself.
  Impl* impl = impl_.get();
  impl_->events = std::thread([impl] {
    while (!impl->stop.load()) {
      timeval tv{0, 100000};
      libusb_handle_events_timeout_completed(impl->usb.ctx, &tv, nullptr);
    }
  });
}

UsbArrivalWatch::~UsbArrivalWatch() {
  if (!impl_->events.joinable()) return;
  impl_->stop = true;
  libusb_interrupt_event_handler(impl_->usb.ctx);
  impl_->events.join();
}

bool UsbArrivalWatch::hotplug() const { return impl_->usb.hotplug; }

bool UsbArrivalWatch::take_arrival() {
  const std::uint64_t now = impl_->usb.arrivals(impl_->match.vid, impl_->match.pid);
  const bool arrived = now != impl_->seen;
  impl_->seen = now;
  return arrived;
}

std::vector<UsbBoard> list_usb_boards(const UsbMatch& match) {
  DeviceList devices(usb_context().ctx);
  std::vector<UsbBoard> boards;
  for (ssize_t i = 0; i < devices.count; ++i) {
    libusb_device* dev = devices.list[i];
    libusb_device_descriptor desc{};
    if (!matches(dev, match, &desc)) continue;
    libusb_device_handle* h = nullptr;
    const int r = libusb_open(dev, &h);
    UsbBoard b = describe(dev, desc, r == 0 ? h : nullptr);
    if (r != 0) b.error = "cannot open: " + open_error(r);
    if (h != nullptr) libusb_close(h);
    boards.push_back(std::move(b));
  }
  std::sort(boards.begin(), boards.end(),
            [](const UsbBoard& a, const UsbBoard& b) { return std::tie(a.bus, a.address) < std::tie(b.bus, b.address); });
  return boards;
}

std::unique_ptr<ByteStream> open_usb(asio::io_context& io, const std::string& serial, const UsbOptions& options) {
  const std::string what = "usb " + hex4(options.match.vid) + ":" + hex4(options.match.pid);
  auto state = std::make_shared<UsbState>();
  state->executor = io.get_executor();
  state->options = options;
  state->ctx = usb_context().ctx;

  // Find the board: by serial, or the only one.
  libusb_device* chosen = nullptr;
  libusb_device_descriptor chosen_desc{};
  std::vector<std::string> seen;
  {
    DeviceList devices(state->ctx);
    for (ssize_t i = 0; i < devices.count; ++i) {
      libusb_device* dev = devices.list[i];
      libusb_device_descriptor desc{};
      if (!matches(dev, options.match, &desc)) continue;
      libusb_device_handle* h = nullptr;
      const int r = libusb_open(dev, &h);
      if (r != 0) {
        seen.push_back("bus " + std::to_string(libusb_get_bus_number(dev)) + " address " +
                       std::to_string(libusb_get_device_address(dev)) + " (" + open_error(r) + ")");
        continue;
      }
      const std::string s = string_descriptor(h, desc.iSerialNumber);
      seen.push_back(s.empty() ? "bus " + std::to_string(libusb_get_bus_number(dev)) + " address " +
                                     std::to_string(libusb_get_device_address(dev)) + " (no serial)"
                               : s);
      const bool wanted = serial.empty() || s == serial;
      if (wanted && chosen == nullptr) {
        chosen = libusb_ref_device(dev);
        chosen_desc = desc;
        state->handle = h;
      } else {
        libusb_close(h);
      }
    }
  }
  auto list = [&] {
    std::string s;
    for (const auto& x : seen) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  if (chosen == nullptr) {
    if (seen.empty()) {
      throw TransportError(what + ": no stereohil board attached (no device with interface ff/53/01)");
    }
    if (!serial.empty()) throw TransportError(what + ": no board with serial " + serial + " (attached: " + list() + ")");
    throw TransportError(what + ": cannot open the board: " + list());
  }
  if (serial.empty() && seen.size() > 1) {
    libusb_unref_device(chosen);
    throw TransportError(what + ": " + std::to_string(seen.size()) + " boards attached (" + list() +
                         "): name one with --board usb:SERIAL");
  }
  const int bus = libusb_get_bus_number(chosen);
  const int address = libusb_get_device_address(chosen);
  const int speed = libusb_get_device_speed(chosen);
  const std::string port = port_path(chosen);
  libusb_unref_device(chosen);
  const std::string board_serial = string_descriptor(state->handle, chosen_desc.iSerialNumber);
  const std::string where = what + " serial " + board_serial + " (bus " + std::to_string(bus) + " address " +
                            std::to_string(address) + ")";
  if (speed == LIBUSB_SPEED_LOW) throw TransportError(where + ": attached at low speed, which has no bulk transfers");

  (void)libusb_set_auto_detach_kernel_driver(state->handle, 1);
  const int cr = libusb_claim_interface(state->handle, usb::kInterfaceNumber);
  if (cr != 0) {
    throw TransportError(where + ": cannot claim interface 0: " +
                         (cr == LIBUSB_ERROR_BUSY ? std::string("busy (another program has the board open)")
                                                  : std::string(libusb_strerror(cr))));
  }
  // Whatever a previous session left: stalls cleared, both data toggles at DATA0 on both sides.
  (void)libusb_clear_halt(state->handle, usb::kEndpointIn);
  (void)libusb_clear_halt(state->handle, usb::kEndpointOut);

  const std::size_t chunk = std::max<std::size_t>(usb::kMaxPacket, (options.read_transfer_bytes + usb::kMaxPacket - 1) /
                                                                         usb::kMaxPacket * usb::kMaxPacket);
  const int reads = std::max(1, options.reads_in_flight);
  state->in_buffers.resize(static_cast<std::size_t>(reads));
  for (int i = 0; i < reads; ++i) {
    libusb_transfer* t = libusb_alloc_transfer(0);
    auto& buf = state->in_buffers[static_cast<std::size_t>(i)];
    buf.resize(chunk);
    libusb_fill_bulk_transfer(t, state->handle, usb::kEndpointIn, buf.data(), static_cast<int>(chunk),
                              &UsbState::in_callback, state.get(), 0);
    state->in_transfers.push_back(t);
  }
  state->out_transfer = libusb_alloc_transfer(0);
  state->events = std::thread([s = state.get()] { s->run_events(); });
  {
    std::lock_guard lock(state->m);
    for (auto* t : state->in_transfers) {
      if (!state->submit(t)) break;
    }
  }

  const bool high = speed == LIBUSB_SPEED_HIGH || speed == LIBUSB_SPEED_SUPER;
  LinkInfo link;
  link.kind = "usb";
  // The board's OTG FS core is full speed; a high-speed port still runs it at full speed, which
  // libusb reports as such. Anything faster would be another device, judged at 40 MB/s.
  link.bytes_per_second = high ? 40e6 : kUsbFullSpeedBytesPerSecond;
  link.description = high ? "USB high speed bulk (~40 MB/s)" : "USB full speed bulk (12 Mbit/s, ~1.2 MB/s practical)";
  link.description += ", serial " + board_serial;
  nlohmann::json settings = {{"vid", hex4(options.match.vid)},
                             {"pid", hex4(options.match.pid)},
                             {"serial", board_serial},
                             {"bus", bus},
                             {"address", address},
                             {"port", port},
                             {"speed", speed_name(speed)},
                             {"interface", usb::kInterfaceNumber},
                             {"endpoint_out", usb::kEndpointOut},
                             {"endpoint_in", usb::kEndpointIn},
                             {"read_transfer_bytes", chunk},
                             {"reads_in_flight", reads},
                             {"write_timeout_ms", options.write_timeout.count()}};
  return std::make_unique<UsbStream>(std::move(state), std::move(link), std::move(settings));
}

}  // namespace stereohil::transport
