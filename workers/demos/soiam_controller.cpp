#include "workers/demos/soiam_controller.hpp"

#include "sim/quadcopter/quad_task.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace quadcrl::workers {

namespace {

using policy::soiam::kWindow;
using policy::soiam::Sample;

constexpr int kX = 0, kY = 1;  // the hover observation (sim/quadcopter/quad_task.hpp)
constexpr double kHeadingGain = 1.0;
constexpr float kTargetJump_m = 0.25;  // 5 m/s at 20 Hz: no flight, a moved target

bool jumped(const Sample& before, const Sample& now) {
  return std::max({std::abs(now.ex - before.ex), std::abs(now.ey - before.ey), std::abs(now.ez - before.ez)}) > kTargetJump_m;
}

}  // namespace

SoiamController::SoiamController(SoiamMemory& memory, std::unique_ptr<sim::Controller> teacher, const OnlineLearning& online)
    : memory_(memory), teacher_(std::move(teacher)), online_(online) {
  if (!(online.release_m > 0 && online.release_m <= online.takeover_m) || online.batch < 1 || online.batch > 10000)
    throw std::invalid_argument("online learning: need 0 < release ≤ takeover and a batch in [1, 10000]");
  lesson_.reserve(static_cast<std::size_t>(online.batch) + kWindow);
}

void SoiamController::finish_flight() {
  teacher_in_control_ = false;
  if (!lesson_.empty()) flush_lesson();
}

void SoiamController::reset(std::uint64_t seed) {
  finish_flight();
  if (teacher_) teacher_->reset(seed);
  window_ = {};
  seen_ = 0;
  teacher_in_control_ = false;
  lesson_.clear();
  stats_ = {};
}

void SoiamController::act(std::span<const double> o, std::span<double> action) {
  if (o.size() != static_cast<std::size_t>(sim::kDroneObservationSize) || action.size() != 4)
    throw std::invalid_argument("soiam controller: needs the drone command interface (11 observations, 4 actions)");
  Sample now{static_cast<float>(o[kX]), static_cast<float>(o[kY]), static_cast<float>(o[sim::kDroneAltitude]), 0, 0, 0};
  // Before ω samples exist the window repeats the first one (a quadcopter at rest).
  if (seen_ > 0 && jumped(window_.back(), now)) {
    finish_flight();  // a lesson does not span two targets
    seen_ = 0;
  }
  // The running mean of the commands flown so far (a pool with a command key needs it).
  if (seen_ > 0) policy::soiam::fill_command_means({&now, 1}, &window_.back());
  if (seen_ == 0) window_.fill(now);
  std::shift_left(window_.begin(), window_.end(), 1);
  window_.back() = now;
  ++seen_;
  ++stats_.steps;

  if (teacher_) teacher_->act(o, teacher_action_);  // it watches all the time, reacting with its delay
  if (teacher_ && teacher_flies(now)) {
    std::copy(teacher_action_.begin(), teacher_action_.end(), action.begin());
    ++stats_.teacher_steps;
  } else {
    recall_command(o, action);
  }
  Sample& flown = window_.back();
  flown.roll = static_cast<float>(action[0]);
  flown.pitch = static_cast<float>(action[1]);
  flown.vertical = static_cast<float>(action[3]);
  if (teacher_in_control_) {
    // A lesson starts with the ω − 1 samples before the takeover, so its first window is whole.
    if (lesson_.empty()) lesson_.assign(window_.begin(), window_.end() - 1);
    lesson_.push_back(flown);
    if (static_cast<int>(lesson_.size()) >= online_.batch + kWindow - 1) flush_lesson();
  } else if (!lesson_.empty()) {
    flush_lesson();
  }
}

void SoiamController::recall_command(std::span<const double> o, std::span<double> action) {
  policy::soiam::Recalled r;
  action[2] = std::clamp(-kHeadingGain * o[sim::kDroneHeading], -1.0, 1.0);
  if (!memory_.recall(window_, r)) {
    ++stats_.recall_misses;
    action[0] = action[1] = action[3] = 0.0;
    return;
  }
  action[0] = std::clamp<double>(r.roll, -1.0, 1.0);
  action[1] = std::clamp<double>(r.pitch, -1.0, 1.0);
  action[3] = std::clamp<double>(r.vertical, -1.0, 1.0);
}

bool SoiamController::teacher_flies(const Sample& now) {
  const double error = std::max<double>(std::hypot(now.ex, now.ey), std::abs(now.ez));
  if (!teacher_in_control_ && error > online_.takeover_m) {
    teacher_in_control_ = true;
    ++stats_.takeovers;
  } else if (teacher_in_control_ && error < online_.release_m) {
    teacher_in_control_ = false;
  }
  return teacher_in_control_;
}

void SoiamController::flush_lesson() {
  if (static_cast<int>(lesson_.size()) >= kWindow) memory_.learn(lesson_, policy::soiam::Planes::kBoth);
  // Keep the last ω − 1 samples, so the next lesson's windows continue this one's.
  if (teacher_in_control_)
    lesson_.erase(lesson_.begin(), lesson_.end() - (kWindow - 1));
  else
    lesson_.clear();
}

}  // namespace quadcrl::workers
