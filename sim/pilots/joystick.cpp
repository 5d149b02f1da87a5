#include "sim/pilots/joystick.hpp"

#include <fcntl.h>
#include <linux/joystick.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace quadcrl::sim {

namespace {

[[noreturn]] void throw_errno(int error, const std::string& what) {
  throw std::system_error(error, std::generic_category(), what);
}

void require_index(int value, int limit, const char* field) {
  if (value < 0 || value >= limit)
    throw std::invalid_argument(std::string("JoystickMapping.") + field + " must be in [0, " + std::to_string(limit) + ")");
}

// -32768 exists only on the negative side; it is clamped so that both ends reach exactly ±1.
double scale_axis(std::int16_t value) { return std::max(-1.0, value / 32767.0); }

// N for a name "jsN", or nothing.
std::optional<int> joystick_number(const std::string& name) {
  if (name.size() <= 2 || name.compare(0, 2, "js") != 0) return std::nullopt;
  int n = 0;
  const char* end = name.data() + name.size();
  const auto [ptr, ec] = std::from_chars(name.data() + 2, end, n);
  if (ec != std::errc{} || ptr != end) return std::nullopt;
  return n;
}

}  // namespace

void JoystickMapping::validate() const {
  require_index(roll_axis, kJoystickMaxAxes, "roll_axis");
  require_index(pitch_axis, kJoystickMaxAxes, "pitch_axis");
  require_index(yaw_axis, kJoystickMaxAxes, "yaw_axis");
  require_index(vertical_axis, kJoystickMaxAxes, "vertical_axis");
  std::array axes{roll_axis, pitch_axis, yaw_axis, vertical_axis};
  std::sort(axes.begin(), axes.end());
  if (std::adjacent_find(axes.begin(), axes.end()) != axes.end())
    throw std::invalid_argument("JoystickMapping axes (roll, pitch, yaw, vertical) must be distinct");
  if (!(dead_zone >= 0.0 && dead_zone < 1.0)) throw std::invalid_argument("JoystickMapping.dead_zone must be in [0, 1)");
}

double calibrate_dead_zone(double raw, double dead_zone) {
  if (!(raw >= -1.0 && raw <= 1.0)) throw std::invalid_argument("calibrate_dead_zone: raw must be in [-1, 1]");
  if (!(dead_zone >= 0.0 && dead_zone < 1.0)) throw std::invalid_argument("calibrate_dead_zone: dead_zone must be in [0, 1)");
  const double magnitude = std::abs(raw);
  if (magnitude <= dead_zone) return 0.0;
  return std::copysign((magnitude - dead_zone) / (1.0 - dead_zone), raw);
}

Joystick::Joystick(int fd, JoystickMapping m) : fd_(fd), mapping_(m), device_("fd " + std::to_string(fd)) {
  if (fd < 0) throw std::invalid_argument("Joystick: file descriptor must be >= 0");
  try {
    mapping_.validate();
    // A replay pipe handed in blocking would stall poll(); a device from open() already is.
    const int flags = ::fcntl(fd_, F_GETFL);
    if (flags < 0 || ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK) < 0)
      throw_errno(errno, "make joystick " + device_ + " non-blocking");
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

Joystick Joystick::open(const std::string& device, JoystickMapping m) {
  const int fd = ::open(device.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw_errno(errno, "open joystick " + device);
  Joystick joystick(fd, m);
  joystick.device_ = device;
  return joystick;
}

Joystick::Joystick(Joystick&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      mapping_(other.mapping_),
      device_(std::move(other.device_)),
      axes_(other.axes_),
      buttons_(other.buttons_),
      buffer_(other.buffer_),
      buffered_(other.buffered_),
      events_read_(other.events_read_) {}

Joystick& Joystick::operator=(Joystick&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    mapping_ = other.mapping_;
    device_ = std::move(other.device_);
    axes_ = other.axes_;
    buttons_ = other.buttons_;
    buffer_ = other.buffer_;
    buffered_ = other.buffered_;
    events_read_ = other.events_read_;
  }
  return *this;
}

Joystick::~Joystick() {
  if (fd_ >= 0) ::close(fd_);
}

bool Joystick::poll() {
  for (;;) {
    const ssize_t n = ::read(fd_, buffer_.data() + buffered_, buffer_.size() - buffered_);
    if (n > 0) {
      buffered_ += static_cast<std::size_t>(n);
      apply_buffered();
      continue;
    }
    if (n == 0) {
      if (buffered_ != 0)
        throw std::runtime_error("joystick " + device_ + ": stream ended inside an event (" + std::to_string(buffered_) + " of " +
                                 std::to_string(kEventBytes) + " bytes)");
      return false;
    }
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return true;
    if (errno == ENODEV) return false;  // unplugged
    throw_errno(errno, "read joystick " + device_);
  }
}

void Joystick::apply_buffered() {
  std::size_t offset = 0;
  for (; buffered_ - offset >= kEventBytes; offset += kEventBytes) apply_event(buffer_.data() + offset);
  // Keep the partial trailing event at the front for the next read to complete.
  std::memmove(buffer_.data(), buffer_.data() + offset, buffered_ - offset);
  buffered_ -= offset;
}

void Joystick::apply_event(const unsigned char* bytes) {
  static_assert(sizeof(js_event) == kEventBytes);
  js_event e;
  std::memcpy(&e, bytes, sizeof e);
  // JS_EVENT_INIT marks the synthetic burst reporting the state at open; it applies the same.
  const unsigned type = e.type & ~JS_EVENT_INIT;
  if (type == JS_EVENT_AXIS) {
    if (e.number < kJoystickMaxAxes) axes_[e.number] = scale_axis(e.value);
  } else if (type == JS_EVENT_BUTTON) {
    if (e.number < kJoystickMaxButtons) buttons_[e.number] = e.value != 0;
  } else {
    throw std::runtime_error("joystick " + device_ + ": event " + std::to_string(events_read_) + " has unknown type " +
                             std::to_string(e.type) + " (misaligned or not a joystick stream)");
  }
  ++events_read_;
}

DroneCommand Joystick::command() const {
  const auto channel = [this](int axis, bool invert) {
    const double value = calibrate_dead_zone(axes_[axis], mapping_.dead_zone);
    return invert ? -value : value;
  };
  return DroneCommand{.roll = channel(mapping_.roll_axis, false),
                      .pitch = channel(mapping_.pitch_axis, mapping_.invert_pitch),
                      .yaw_rate = channel(mapping_.yaw_axis, false),
                      .vertical_speed = channel(mapping_.vertical_axis, mapping_.invert_vertical)};
}

bool Joystick::button(int n) const { return n >= 0 && n < kJoystickMaxButtons && buttons_[n]; }

std::string find_joystick_device() {
  namespace fs = std::filesystem;
  std::optional<int> lowest;
  std::error_code ec;  // a missing /dev/input simply means no joystick
  for (const auto& entry : fs::directory_iterator("/dev/input", ec)) {
    const std::optional<int> n = joystick_number(entry.path().filename().string());
    if (n && (!lowest || *n < *lowest)) lowest = n;
  }
  if (!lowest) throw std::runtime_error("no joystick found under /dev/input/js*; connect a game pad or use --pilot scripted");
  return "/dev/input/js" + std::to_string(*lowest);
}

void JoystickPilot::act(std::span<const double>, std::span<double> action) {
  if (action.size() != 4) throw std::invalid_argument("joystick pilot: flies the AR.Drone command interface (4 actions)");
  if (!joystick_.poll()) throw std::runtime_error("the joystick was disconnected");
  const DroneCommand c = joystick_.command();
  action[0] = c.roll;
  action[1] = c.pitch;
  action[2] = c.yaw_rate;
  action[3] = c.vertical_speed;
}

}  // namespace quadcrl::sim
