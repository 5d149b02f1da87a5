#include "sim/pilots/joystick.hpp"

#include <fcntl.h>
#include <linux/joystick.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <system_error>
#include <vector>

#include <gtest/gtest.h>

namespace quadcrl::sim {
namespace {

using Bytes = std::vector<unsigned char>;

// A recorded stream is the kernel's js_event records back to back.
void add_event(Bytes& stream, std::uint8_t type, std::uint8_t number, std::int16_t value) {
  js_event e{};
  e.time = static_cast<std::uint32_t>(stream.size());  // any increasing milliseconds
  e.type = type;
  e.number = number;
  e.value = value;
  const auto* bytes = reinterpret_cast<const unsigned char*>(&e);
  stream.insert(stream.end(), bytes, bytes + sizeof e);
}

void add_axis(Bytes& stream, std::uint8_t axis, std::int16_t value) { add_event(stream, JS_EVENT_AXIS, axis, value); }
void add_button(Bytes& stream, std::uint8_t button, bool pressed) { add_event(stream, JS_EVENT_BUTTON, button, pressed); }

// What the kernel sends on open: every axis and button of an XBOX pad at rest.
Bytes init_burst() {
  Bytes stream;
  for (std::uint8_t a = 0; a < 6; ++a) add_event(stream, JS_EVENT_AXIS | JS_EVENT_INIT, a, 0);
  for (std::uint8_t b = 0; b < 4; ++b) add_event(stream, JS_EVENT_BUTTON | JS_EVENT_INIT, b, 0);
  return stream;
}

// The dead-zone mapping written out, independent of calibrate_dead_zone.
double by_hand(std::int16_t raw, double d) {
  const double v = raw / 32767.0;
  return std::abs(v) <= d ? 0.0 : (v > 0 ? 1.0 : -1.0) * (std::abs(v) - d) / (1.0 - d);
}

// A replay pipe: the Joystick owns the read end, the test writes recorded bursts.
class JoystickReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0) << std::strerror(errno);
    joystick_ = std::make_unique<Joystick>(fds[0]);
    write_fd_ = fds[1];
  }
  void TearDown() override { close_writer(); }

  void write_bytes(const Bytes& bytes) {
    ASSERT_EQ(::write(write_fd_, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  }
  void close_writer() {
    if (write_fd_ >= 0) ::close(write_fd_);
    write_fd_ = -1;
  }

  std::unique_ptr<Joystick> joystick_;
  int write_fd_ = -1;
};

TEST(CalibrateDeadZone, ZeroInsideLinearOutsideFullAtTheEnds) {
  EXPECT_EQ(calibrate_dead_zone(0.0, 0.15), 0.0);
  EXPECT_EQ(calibrate_dead_zone(0.15, 0.15), 0.0);
  EXPECT_EQ(calibrate_dead_zone(-0.1, 0.15), 0.0);
  EXPECT_DOUBLE_EQ(calibrate_dead_zone(0.575, 0.15), 0.5);
  EXPECT_DOUBLE_EQ(calibrate_dead_zone(-0.575, 0.15), -0.5);
  EXPECT_EQ(calibrate_dead_zone(1.0, 0.15), 1.0);
  EXPECT_EQ(calibrate_dead_zone(-1.0, 0.15), -1.0);
  EXPECT_EQ(calibrate_dead_zone(0.3, 0.0), 0.3);
  EXPECT_NEAR(calibrate_dead_zone(0.15 + 1e-12, 0.15), 0.0, 1e-11);  // continuous at the edge
}

TEST(CalibrateDeadZone, RejectsOutOfRangeInput) {
  EXPECT_THROW(calibrate_dead_zone(1.01, 0.15), std::invalid_argument);
  EXPECT_THROW(calibrate_dead_zone(std::nan(""), 0.15), std::invalid_argument);
  EXPECT_THROW(calibrate_dead_zone(0.5, 1.0), std::invalid_argument);
  EXPECT_THROW(calibrate_dead_zone(0.5, -0.1), std::invalid_argument);
}

TEST(JoystickMapping, ValidateNamesTheBadField) {
  JoystickMapping{}.validate();
  const auto message = [](JoystickMapping m) {
    try {
      m.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("valid");
  };
  EXPECT_NE(message({.roll_axis = 32}).find("roll_axis"), std::string::npos);
  EXPECT_NE(message({.roll_axis = 0}).find("distinct"), std::string::npos);  // yaw is on 0 too
  EXPECT_NE(message({.dead_zone = 1.0}).find("dead_zone"), std::string::npos);
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  EXPECT_THROW(Joystick(fds[0], {.dead_zone = -0.5}), std::invalid_argument);  // and closes fds[0]
  ::close(fds[1]);
}

TEST_F(JoystickReplay, InitBurstCentresEverything) {
  EXPECT_TRUE(joystick_->poll());  // nothing written yet: EAGAIN, not a block
  EXPECT_EQ(joystick_->events_read(), 0);
  write_bytes(init_burst());
  EXPECT_TRUE(joystick_->poll());
  EXPECT_EQ(joystick_->events_read(), 10);
  const DroneCommand c = joystick_->command();
  EXPECT_EQ(c.roll, 0.0);
  EXPECT_EQ(c.pitch, 0.0);
  EXPECT_EQ(c.yaw_rate, 0.0);
  EXPECT_EQ(c.vertical_speed, 0.0);
  for (int b = 0; b < 4; ++b) EXPECT_FALSE(joystick_->button(b));
}

TEST_F(JoystickReplay, SticksMapThroughTheDeadZone) {
  write_bytes(init_burst());
  ASSERT_TRUE(joystick_->poll());

  Bytes resting;  // a stick that does not centre exactly: inside the 0.15 dead zone
  add_axis(resting, 3, 4000);
  add_axis(resting, 4, -4900);
  add_axis(resting, 0, 300);
  add_axis(resting, 1, -4915);
  write_bytes(resting);
  ASSERT_TRUE(joystick_->poll());
  DroneCommand c = joystick_->command();
  EXPECT_EQ(c.roll, 0.0);
  EXPECT_EQ(c.pitch, 0.0);
  EXPECT_EQ(c.yaw_rate, 0.0);
  EXPECT_EQ(c.vertical_speed, 0.0);

  Bytes full;  // full deflection both ways, including the asymmetric -32768
  add_axis(full, 3, 32767);
  add_axis(full, 4, -32768);
  add_axis(full, 0, -32767);
  add_axis(full, 1, -32768);  // left stick fully up: climb
  write_bytes(full);
  ASSERT_TRUE(joystick_->poll());
  c = joystick_->command();
  EXPECT_EQ(c.roll, 1.0);
  EXPECT_EQ(c.pitch, -1.0);
  EXPECT_EQ(c.yaw_rate, -1.0);
  EXPECT_EQ(c.vertical_speed, 1.0);

  Bytes halfway;
  add_axis(halfway, 3, -16384);
  add_axis(halfway, 4, 9000);
  add_axis(halfway, 0, 20000);
  add_axis(halfway, 1, 12000);  // stick down: descend
  write_bytes(halfway);
  ASSERT_TRUE(joystick_->poll());
  c = joystick_->command();
  EXPECT_DOUBLE_EQ(c.roll, by_hand(-16384, 0.15));
  EXPECT_DOUBLE_EQ(c.pitch, by_hand(9000, 0.15));
  EXPECT_DOUBLE_EQ(c.yaw_rate, by_hand(20000, 0.15));
  EXPECT_DOUBLE_EQ(c.vertical_speed, -by_hand(12000, 0.15));
  EXPECT_LT(c.vertical_speed, 0.0);
  EXPECT_DOUBLE_EQ(c.roll, calibrate_dead_zone(-16384 / 32767.0, 0.15));
  EXPECT_EQ(joystick_->events_read(), 22);
}

TEST_F(JoystickReplay, ButtonsHoldUntilReleasedAndHighNumbersAreIgnored) {
  write_bytes(init_burst());
  Bytes press;
  add_button(press, 0, true);
  add_button(press, 40, true);  // beyond the 32 kept
  add_axis(press, 40, 32767);
  write_bytes(press);
  ASSERT_TRUE(joystick_->poll());
  EXPECT_TRUE(joystick_->button(0));
  EXPECT_FALSE(joystick_->button(1));
  EXPECT_FALSE(joystick_->button(40));
  EXPECT_FALSE(joystick_->button(-1));
  EXPECT_EQ(joystick_->events_read(), 13);

  Bytes release;
  add_button(release, 0, false);
  write_bytes(release);
  ASSERT_TRUE(joystick_->poll());
  EXPECT_FALSE(joystick_->button(0));
}

TEST_F(JoystickReplay, AnEventSplitAcrossWritesWaitsForItsTail) {
  write_bytes(init_burst());
  Bytes motion;
  add_axis(motion, 3, 32767);
  write_bytes(Bytes(motion.begin(), motion.begin() + 5));
  ASSERT_TRUE(joystick_->poll());
  EXPECT_EQ(joystick_->events_read(), 10);
  EXPECT_EQ(joystick_->command().roll, 0.0);
  write_bytes(Bytes(motion.begin() + 5, motion.end()));
  ASSERT_TRUE(joystick_->poll());
  EXPECT_EQ(joystick_->events_read(), 11);
  EXPECT_EQ(joystick_->command().roll, 1.0);
}

TEST_F(JoystickReplay, EndOfStreamMeansTheDeviceIsGoneButKeepsTheState) {
  Bytes stream = init_burst();
  add_axis(stream, 4, 32767);
  write_bytes(stream);
  close_writer();
  EXPECT_FALSE(joystick_->poll());
  EXPECT_EQ(joystick_->events_read(), 11);
  EXPECT_EQ(joystick_->command().pitch, 1.0);
  EXPECT_FALSE(joystick_->poll());
}

TEST_F(JoystickReplay, StreamEndingInsideAnEventThrows) {
  write_bytes(Bytes(3, 0));
  close_writer();
  EXPECT_THROW(joystick_->poll(), std::runtime_error);
}

TEST_F(JoystickReplay, UnknownEventTypeThrows) {
  Bytes garbled;
  add_event(garbled, 0x04, 0, 0);
  write_bytes(garbled);
  EXPECT_THROW(joystick_->poll(), std::runtime_error);
}

TEST(Joystick, OpenReplaysARecordedFileAndTheStateMoves) {
  const auto path = std::filesystem::temp_directory_path() / ("quadcrl_js_" + std::to_string(::getpid()) + ".bin");
  Bytes stream = init_burst();
  add_axis(stream, 0, 32767);
  add_button(stream, 2, true);
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(stream.data()), static_cast<std::streamsize>(stream.size()));

  Joystick replay = Joystick::open(path.string(), {.invert_vertical = false});
  EXPECT_FALSE(replay.poll());  // a regular file ends after the recording
  EXPECT_EQ(replay.command().yaw_rate, 1.0);
  Joystick moved = Joystick::open(path.string());
  moved = std::move(replay);
  EXPECT_TRUE(moved.button(2));
  EXPECT_FALSE(moved.mapping().invert_vertical);
  std::filesystem::remove(path);
}

TEST(Joystick, OpeningAMissingDeviceNamesIt) {
  const std::string device = "/dev/input/js_quadcrl_missing";
  try {
    Joystick::open(device);
    FAIL() << "open succeeded";
  } catch (const std::system_error& e) {
    EXPECT_EQ(e.code().value(), ENOENT);
    EXPECT_NE(std::string(e.what()).find(device), std::string::npos) << e.what();
  }
}

TEST(Joystick, FindDeviceReturnsAJoystickOrExplains) {
  try {
    const std::string device = find_joystick_device();
    EXPECT_EQ(device.rfind("/dev/input/js", 0), 0u) << device;
    EXPECT_TRUE(std::filesystem::exists(device));
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "no joystick found under /dev/input/js*; connect a game pad or use --pilot scripted");
  }
}

}  // namespace
}  // namespace quadcrl::sim
