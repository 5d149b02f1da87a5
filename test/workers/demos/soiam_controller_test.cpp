// The SOIAM controller: recall and the teacher of online learning, and a short honest version
// of chapter 3's result — SOIAM learned from scripted demonstrations hovers in the square.
#include "workers/demos/soiam_controller.hpp"

#include <cstdio>
#include <memory>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "sim/quadcopter/baseline_controllers.hpp"
#include "sim/quadcopter/flight_runner.hpp"
#include "test/workers/demos/demo_rig.hpp"

namespace quadcrl::workers {
namespace {

using testing::drone_hover;
using testing::record;

policy::soiam::DataPool learned_pool(double seconds) {
  policy::soiam::DataPool pool({});
  for (const DemoEpisode& e : record(seconds)) pool.learn_demonstration(e.samples, e.plane);
  return pool;
}

TEST(SoiamController, RecallsAndHoldsTheHeadingAndNeedsTheDroneInterface) {
  policy::soiam::DataPool empty({});
  LocalSoiamMemory memory(empty);
  SoiamController controller(memory);
  controller.reset(1);
  std::vector<double> obs(11, 0.0), action(4);
  obs[10] = 0.2;  // heading error
  controller.act(obs, action);
  EXPECT_EQ(controller.stats().recall_misses, 1);  // nothing learned: zero command
  EXPECT_EQ(action[0], 0.0);
  EXPECT_LT(action[2], 0.0);  // turns back
  std::vector<double> short_obs(8);
  EXPECT_THROW(controller.act(short_obs, action), std::invalid_argument);
  EXPECT_THROW(SoiamController(memory, nullptr, {0.1, 0.2, 20}), std::invalid_argument);
}

TEST(SoiamController, TheTeacherTakesOverFarFromTheTargetAndIsLearned) {
  policy::soiam::DataPool pool = learned_pool(30);
  const auto inputs = [&] { return pool.memories()[0].second.network().inputs_seen(); };
  const std::int64_t before = inputs();
  LocalSoiamMemory memory(pool);
  SoiamController controller(memory, std::make_unique<sim::ScriptedPilot>(0.05, sim::PilotPlane::kBoth));
  sim::TaskConfig c = drone_hover(20);
  c.start_x_m = 1.0;  // starts beyond the 0.25-m takeover radius
  sim::QuadTask task(c);
  const sim::Flight f = sim::fly(task, controller, 2);
  EXPECT_GE(controller.stats().takeovers, 1);
  EXPECT_GT(controller.stats().teacher_steps, 20);
  EXPECT_LT(controller.stats().teacher_steps, controller.stats().steps);  // it handed back
  EXPECT_GE(inputs() - before, controller.stats().teacher_steps - 2);     // and what it flew was learned
  EXPECT_FALSE(f.metrics.left_area_at_s);
}

// Chapter 3 in small: 5 minutes of scripted demonstrations, then a 60-s hover by recall.
TEST(SoiamLearning, ScriptedDemonstrationsFlyTheHoverInsideTheSquareBetterThanOnboard) {
  policy::soiam::DataPool pool = learned_pool(300);
  LocalSoiamMemory memory(pool);
  SoiamController soiam(memory);
  sim::QuadTask drone_task(drone_hover(60));
  const sim::Flight by_recall = sim::fly(drone_task, soiam, 7);
  sim::TaskConfig accel = drone_hover(60);
  accel.command = sim::CommandInterface::kAcceleration;
  sim::QuadTask accel_task(accel);
  sim::OnboardHover onboard(0.05);
  const sim::Flight by_onboard = sim::fly(accel_task, onboard, 7);
  std::printf("60-s hover, absement x / y (m·s): soiam %.2f / %.2f, onboard %.2f / %.2f\n", by_recall.metrics.absement_x,
              by_recall.metrics.absement_y, by_onboard.metrics.absement_x, by_onboard.metrics.absement_y);
  EXPECT_FALSE(by_recall.metrics.left_area_at_s);
  EXPECT_EQ(soiam.stats().recall_misses, 0);
  EXPECT_LT(by_recall.metrics.absement_x, 0.5 * by_onboard.metrics.absement_x);
  EXPECT_LT(by_recall.metrics.absement_y, 0.5 * by_onboard.metrics.absement_y);
  EXPECT_LT(by_recall.metrics.absement_x + by_recall.metrics.absement_y, 12.0);  // 60 s within ~0.1 m on average
}

}  // namespace
}  // namespace quadcrl::workers
