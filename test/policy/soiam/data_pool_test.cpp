// The data pool's manager: coarse or fine set by the position error, the fine set's command
// range, and a pool saved and loaded through the memory file.
#include "policy/soiam/data_pool.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "test/allocation_counter.hpp"

namespace quadcrl::policy::soiam {
namespace {

Window window_at(float ex, float ez, float command) {
  Window w;
  for (int t = 0; t < kWindow; ++t) w[t] = {ex, 0.5f * ex, ez, command, -command, 0.5f * command};
  return w;
}

TEST(DataPool, RecallsTheNewestCommandOfTheNearestWindow) {
  DataPool pool({});
  Recalled r;
  EXPECT_FALSE(pool.recall(window_at(1, 1, 0), r));  // nothing learned yet
  Window w = window_at(1.0f, 0.8f, 0.6f);
  w[kWindow - 1].roll = 0.9f;  // the newest command differs from the older ones
  pool.learn(w);
  ASSERT_TRUE(pool.recall(w, r));
  EXPECT_FLOAT_EQ(r.roll, 0.9f);
  EXPECT_FLOAT_EQ(r.pitch, -0.6f);
  EXPECT_FLOAT_EQ(r.vertical, 0.3f);
  EXPECT_FALSE(r.fine_xy);
}

TEST(DataPool, ManagerPicksTheFineSetNearTheTarget) {
  DataPool pool({});
  pool.learn(window_at(1.0f, 1.0f, 0.8f));                    // coarse
  EXPECT_FALSE(pool.learn(window_at(0.1f, 0.1f, 0.5f), Set::kFine));  // 0.5 > 0.34: refused
  Recalled r;
  ASSERT_TRUE(pool.recall(window_at(0.1f, 0.1f, 0), r));
  EXPECT_FALSE(r.fine_xy);  // the fine set is empty: coarse answers
  EXPECT_FLOAT_EQ(r.roll, 0.8f);
  EXPECT_TRUE(pool.learn(window_at(0.1f, 0.1f, 0.2f), Set::kFine));
  ASSERT_TRUE(pool.recall(window_at(0.1f, 0.1f, 0), r));
  EXPECT_TRUE(r.fine_xy);
  EXPECT_TRUE(r.fine_z);
  EXPECT_FLOAT_EQ(r.roll, 0.2f);
  ASSERT_TRUE(pool.recall(window_at(0.5f, 0.1f, 0), r));  // 0.56 m horizontally: coarse
  EXPECT_FALSE(r.fine_xy);
  EXPECT_TRUE(r.fine_z);
}

TEST(DataPool, SurvivesTheMemoryFileAndRefusesAForeignOne) {
  DataPool pool({});
  for (int k = 0; k < 50; ++k) pool.learn(window_at(0.04f * k - 1, 0.02f * k, 0.01f * k));
  const DataPool back({}, parse_memories(serialize_memories(pool.memories())));
  EXPECT_EQ(serialize_memories(back.memories()), serialize_memories(pool.memories()));
  NamedMemories foreign;
  foreign.emplace_back("x", AssociativeMemory({6, 6, 0.5, 0.2}, {}));
  EXPECT_THROW(DataPool({}, std::move(foreign)), std::invalid_argument);
}

TEST(DataPool, TellsMovingTowardsFromMovingAwayAtTheSamePosition) {
  DataPool pool({});
  Window towards, away;  // both end 0.5 m north of the target
  for (int t = 0; t < kWindow; ++t) {
    towards[t] = {0.5f + 0.02f * (kWindow - 1 - t), 0, 0, 0, -0.1f, 0};  // closing in: brake gently
    away[t] = {0.5f - 0.02f * (kWindow - 1 - t), 0, 0, 0, 0.6f, 0};     // drifting off: pitch up hard
  }
  pool.learn(towards);
  pool.learn(away);
  Recalled r;
  ASSERT_TRUE(pool.recall(towards, r));
  EXPECT_FLOAT_EQ(r.pitch, -0.1f);
  ASSERT_TRUE(pool.recall(away, r));
  EXPECT_FLOAT_EQ(r.pitch, 0.6f);
}

TEST(DataPool, ADemonstrationTeachesOnlyItsPlaneAndFillsTheFineSetNearTheTarget) {
  DataPool pool({});
  std::vector<Sample> xy;  // 1.05 m north closing in to 0.15 m, commands shrinking with the error
  for (int k = 0; k < 10; ++k) {
    const float e = 1.05f - 0.1f * k;
    xy.push_back({e, 0, 0, 0, 0.5f * e, 0});
  }
  const DemonstrationLearned l = pool.learn_demonstration(xy, Planes::kXy);
  EXPECT_EQ(l.windows, 8);
  EXPECT_EQ(l.fine, 2);  // the windows ending at 0.25 and 0.15 m (within 0.3 m, commands ≤ 0.34)
  const auto& m = pool.memories();
  EXPECT_EQ(m[0].first, "x");
  EXPECT_EQ(m[0].second.network().inputs_seen(), 8);
  EXPECT_EQ(m[1].second.network().inputs_seen(), 8);  // y learns the same windows
  EXPECT_EQ(m[2].second.network().inputs_seen(), 0);  // z does not
  EXPECT_EQ(m[3].second.network().inputs_seen(), 2);  // x_fine
  Recalled r;
  ASSERT_TRUE(pool.recall(window_at(0.15f, 0.0f, 0), r));
  EXPECT_EQ(r.vertical, 0.0f);  // nothing learned on z: it answers 0
  EXPECT_THROW(parse_planes("up"), std::invalid_argument);
  EXPECT_EQ(parse_planes(planes_name(Planes::kZ)), Planes::kZ);
}

// Recall runs every control step of a SOIAM flight: from both sets, with several neighbours.
TEST(DataPool, RecallAllocatesNothing) {
  PoolConfig config;
  config.neighbours = 4;
  DataPool pool(config);
  std::vector<Sample> spiral;  // closing in on the target from 2 m, so both sets learn
  for (int k = 0; k < 400; ++k) {
    const float r = 2.0f * (1.0f - k / 400.0f), a = 0.05f * k;
    spiral.push_back({r * std::cos(a), r * std::sin(a), 0.5f * r - 0.2f, 0.1f * std::sin(a), -0.1f * r, 0.05f});
  }
  pool.learn_demonstration(spiral, Planes::kBoth);
  Recalled r;
  ASSERT_TRUE(pool.recall(window_at(1.0f, 0.5f, 0.1f), r));
  int fine = 0;
  EXPECT_EQ(quadcrl::testing::allocations_during([&] {
              for (int k = 0; k < 1000; ++k) {
                pool.recall(window_at(2.0f - 0.002f * k, 1.0f - 0.001f * k, 0.1f), r);
                fine += r.fine_xy;
              }
            }),
            0);
  EXPECT_GT(fine, 0);  // the fine set answered too
}

}  // namespace
}  // namespace quadcrl::policy::soiam
