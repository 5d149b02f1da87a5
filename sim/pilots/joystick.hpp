// A game pad read through the Linux joystick API (<linux/joystick.h>), for a human pilot who
// flies with DroneCommand as in thesis chapter 3 (an XBOX pad flying an AR.Drone).
//
// The pad's sticks do not rest exactly at zero, so each axis has a dead zone that the
// calibration below maps linearly away: the command is 0 inside it and still reaches ±1 at
// full deflection.
//
// A Joystick reads from any file descriptor that carries js_event records: a real
// /dev/input/jsN, or a pipe or file holding a recorded stream (replay). It owns that
// descriptor. Not thread-safe: one thread polls and reads the state; allocation-free after
// construction.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "sim/controller.hpp"
#include "sim/quadcopter/flight_controller.hpp"

namespace quadcrl::sim {

// The joystick API reports at most this many axes and buttons that we keep; events for
// higher numbers are counted and otherwise ignored.
inline constexpr int kJoystickMaxAxes = 32;
inline constexpr int kJoystickMaxButtons = 32;

// Which pad axis drives which DroneCommand channel. The defaults are the XBOX layout: left
// stick x → yaw rate, left stick y → vertical speed (pushed up gives a negative raw value,
// hence inverted), right stick x → roll, right stick y → pitch (pushed forward gives a
// negative raw value, which is already the AR.Drone's "pitch < 0 flies forward").
struct JoystickMapping {
  int roll_axis = 3;
  int pitch_axis = 4;
  int yaw_axis = 0;
  int vertical_axis = 1;
  bool invert_pitch = false;
  bool invert_vertical = true;
  double dead_zone = 0.15;  // fraction of full deflection, in [0, 1)

  // Throws std::invalid_argument naming the first bad field: axes must be
  // below kJoystickMaxAxes, the four axes distinct, dead_zone in [0, 1).
  void validate() const;
};

// The dead-zone calibration: 0 when |raw| <= dead_zone, else sign(raw)·(|raw| − d)/(1 − d).
// Throws std::invalid_argument unless raw is in [-1, 1] and dead_zone in [0, 1).
double calibrate_dead_zone(double raw, double dead_zone);

class Joystick {
 public:
  // Takes ownership of `fd` (closed by the destructor, also when this constructor throws)
  // and makes it non-blocking. All axes start centred and all buttons released.
  // Throws std::invalid_argument for fd < 0 or a bad mapping, std::system_error if fcntl fails.
  explicit Joystick(int fd, JoystickMapping m = {});
  // Opens `device` O_RDONLY|O_NONBLOCK (a /dev/input/jsN or a recorded stream).
  // Throws std::system_error whose message names `device`.
  static Joystick open(const std::string& device, JoystickMapping m = {});

  Joystick(Joystick&& other) noexcept;
  Joystick& operator=(Joystick&& other) noexcept;
  Joystick(const Joystick&) = delete;
  Joystick& operator=(const Joystick&) = delete;
  ~Joystick();

  // Reads and applies every event available now, without blocking. An event split across
  // reads (a replay pipe) is kept until its remaining bytes arrive.
  // Returns false when the device is gone (end of stream, or ENODEV after an unplug); the
  // state read so far stays available. Throws std::runtime_error when the stream ends inside
  // an event or carries an event of unknown type (a misaligned or foreign stream), and
  // std::system_error (naming the device) for any other failed read.
  bool poll();

  // The current command: each mapped axis calibrated, then inverted where the mapping says.
  DroneCommand command() const;
  // Whether button `n` is held; false for buttons never reported or out of range.
  bool button(int n) const;
  // Well-formed events applied so far, including the JS_EVENT_INIT burst and ignored numbers.
  std::int64_t events_read() const { return events_read_; }
  const JoystickMapping& mapping() const { return mapping_; }

 private:
  static constexpr std::size_t kEventBytes = 8;  // sizeof(js_event), checked in joystick.cpp

  void apply_buffered();
  void apply_event(const unsigned char* bytes);

  int fd_;
  JoystickMapping mapping_;
  std::string device_;                           // for error messages
  std::array<double, kJoystickMaxAxes> axes_{};  // raw axis values scaled to [-1, 1]
  std::array<bool, kJoystickMaxButtons> buttons_{};
  std::array<unsigned char, 64 * kEventBytes> buffer_{};  // read buffer
  std::size_t buffered_ = 0;                              // bytes in buffer_ not yet applied (< 8 between polls)
  std::int64_t events_read_ = 0;
};

// A human pilot behind the Controller interface: each act() reads the pad and writes its
// command [roll, pitch, yaw rate, vertical speed]. Throws std::runtime_error when the pad
// is unplugged mid-flight.
class JoystickPilot final : public Controller {
 public:
  explicit JoystickPilot(Joystick joystick) : joystick_(std::move(joystick)) {}
  void reset(std::uint64_t) override {}
  void act(std::span<const double> observation, std::span<double> action) override;

 private:
  Joystick joystick_;
};

// The lowest-numbered /dev/input/jsN. Throws std::runtime_error("no joystick found under
// /dev/input/js*; connect a game pad or use --pilot scripted") when there is none.
std::string find_joystick_device();

}  // namespace quadcrl::sim
