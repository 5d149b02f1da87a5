// The demonstration recorder: the two planes in separate episodes from random starts.
#include "workers/demos/demo_recorder.hpp"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "test/workers/demos/demo_rig.hpp"

namespace quadcrl::workers {
namespace {

using testing::drone_hover;
using testing::Pilots;
using testing::Planes;
using testing::record;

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

}  // namespace
}  // namespace quadcrl::workers
