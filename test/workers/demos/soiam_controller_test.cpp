// Demonstrations and flight by recall: the demonstration CSV, the recorder's episodes, the
// SOIAM controller (recall and the teacher of online learning), and a short honest version
// of chapter 3's result — SOIAM learned from scripted demonstrations hovers in the square.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "sim/quadcopter/baseline_controllers.hpp"
#include "sim/quadcopter/flight_runner.hpp"
#include "sim/pilots/scripted_pilot.hpp"
#include "workers/demos/demo_recorder.hpp"
#include "workers/demos/soiam_controller.hpp"

namespace quadcrl::workers {
namespace {

using policy::soiam::Planes;

sim::TaskConfig drone_hover(double seconds) {
  sim::TaskConfig c;
  c.command = sim::CommandInterface::kDrone;
  c.episode_s = seconds;
  c.disturbance.gust_sigma_n = 0.05;
  c.disturbance.actuator_noise = 0.02;
  return c;
}

// Scripted pilots for the recorder, one per plane.
struct Pilots {
  sim::ScriptedPilot xy{0.05, sim::PilotPlane::kXy}, z{0.05, sim::PilotPlane::kZ}, both{0.05, sim::PilotPlane::kBoth};
  PilotFor pilot_for() {
    return [this](Planes p) -> sim::Controller& { return p == Planes::kXy ? xy : p == Planes::kZ ? z : both; };
  }
};

std::vector<DemoEpisode> record(double seconds, std::uint64_t seed = 1) {
  Pilots pilots;
  RecordOptions o;
  o.seconds = seconds;
  o.seed = seed;
  return record_demonstration(drone_hover(o.episode_s), pilots.pilot_for(), o);
}

TEST(DemoRecorder, FliesTheTwoPlanesInSeparateEpisodesFromRandomStarts) {
  const auto episodes = record(60);
  ASSERT_EQ(episodes.size(), 6u);
  double spread = 0;
  for (const DemoEpisode& e : episodes) {
    EXPECT_EQ(e.plane, e.episode % 3 == 2 ? Planes::kZ : Planes::kXy);
    ASSERT_EQ(e.samples.size(), 200u);  // 10 s at 20 Hz
    const auto& first = e.samples.front();
    const auto& last = e.samples.back();
    if (e.plane == Planes::kXy) {
      spread += std::hypot(first.ex, first.ey);
      EXPECT_LT(std::hypot(last.ex, last.ey), 0.3) << "episode " << e.episode;
      for (const auto& s : e.samples) EXPECT_EQ(s.vertical, 0.0f);
    } else {
      EXPECT_GT(std::abs(first.ez), 0.0f);
      EXPECT_LT(std::abs(last.ez), 0.1);
      for (const auto& s : e.samples) EXPECT_EQ(s.roll, 0.0f);
    }
  }
  EXPECT_GT(spread / 4, 0.5);  // starts spread over the 1.5-m disc
  RecordOptions bad;
  bad.start_radius_m = 3;
  Pilots pilots;
  EXPECT_THROW(record_demonstration(drone_hover(10), pilots.pilot_for(), bad), std::invalid_argument);
  EXPECT_THROW(record_demonstration(sim::TaskConfig{}, pilots.pilot_for(), {}), std::invalid_argument);
}

std::filesystem::path temp_file(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / name;
  std::ofstream(p) << text;
  return p;
}

TEST(Demonstration, CsvRoundTripAndErrorsNamingTheLine) {
  const auto episodes = record(20);
  std::string csv = demonstration_csv_header();
  for (const auto& e : episodes) csv += demonstration_csv_rows(e);
  const auto back = load_demonstration(temp_file("demo_ok.csv", csv));
  ASSERT_EQ(back.size(), episodes.size());
  EXPECT_EQ(back[1].plane, episodes[1].plane);
  ASSERT_EQ(back[1].samples.size(), episodes[1].samples.size());
  EXPECT_NEAR(back[1].samples[7].ex, episodes[1].samples[7].ex, 1e-6);
  EXPECT_NEAR(back[1].samples[7].pitch, episodes[1].samples[7].pitch, 1e-6);

  const auto expect_error = [](const std::string& name, const std::string& text, const std::string& part) {
    try {
      load_demonstration(temp_file(name, text));
      ADD_FAILURE() << name << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  const std::string header = demonstration_csv_header();
  expect_error("demo_header.csv", "time,x\n", "not a demonstration");
  expect_error("demo_range.csv", header + "0,xy,0,0,0,0,1.5,0,0,0\n", ":2: roll");
  expect_error("demo_nan.csv", header + "0,xy,0,0,0,0,0,0,0,0\n0,xy,0,nan,0,0,0,0,0,0\n", ":3: ex_m");
  expect_error("demo_plane.csv", header + "0,up,0,0,0,0,0,0,0,0\n", "unknown plane");
  expect_error("demo_mixed.csv", header + "0,xy,0,0,0,0,0,0,0,0\n0,z,0,0,0,0,0,0,0,0\n", "mixes planes");
  expect_error("demo_fields.csv", header + "0,xy,0,0,0\n", "10 fields");
  expect_error("demo_empty.csv", header, "no samples");
}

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
  EXPECT_GE(inputs() - before, controller.stats().teacher_steps - 2);      // and what it flew was learned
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
