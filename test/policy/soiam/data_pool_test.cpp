// The data pool's manager: coarse or fine set by the position error, the fine set's command
// range, and a pool saved and loaded through the memory file.
#include "policy/soiam/data_pool.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "policy/io/binary_io.hpp"
#include "test/allocation_counter.hpp"

namespace quadcrl::policy::soiam {
namespace {

// A version-1 memory file (no pool options) from the same memories' version-2 bytes.
std::string version_1_file(const std::string& v2) {
  constexpr std::size_t kHeader = 12, kOptions = 4 + 1 + 1 + 4 + 1 + 8;
  std::string v1 = v2.substr(0, kHeader) + v2.substr(kHeader + kOptions, v2.size() - kHeader - kOptions - 4);
  v1[8] = 1;
  const std::uint32_t crc = crc32(v1.data(), v1.size());
  v1.append(reinterpret_cast<const char*>(&crc), sizeof crc);
  return v1;
}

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
  pool.learn(window_at(1.0f, 1.0f, 0.8f));                            // coarse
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
  const DataPool back({}, parse_memories(serialize_memories(pool.memories(), pool.options())));
  EXPECT_EQ(serialize_memories(back.memories()), serialize_memories(pool.memories()));
  NamedMemories foreign;
  foreign.emplace_back("x", AssociativeMemory({6, 6, 0.5, 0.2}, {}));
  EXPECT_THROW(DataPool({}, SavedPool{{}, std::move(foreign)}), std::invalid_argument);
}

TEST(DataPool, TellsMovingTowardsFromMovingAwayAtTheSamePosition) {
  DataPool pool({});
  Window towards, away;  // both end 0.5 m north of the target
  for (int t = 0; t < kWindow; ++t) {
    towards[t] = {0.5f + 0.02f * (kWindow - 1 - t), 0, 0, 0, -0.1f, 0};  // closing in: brake gently
    away[t] = {0.5f - 0.02f * (kWindow - 1 - t), 0, 0, 0, 0.6f, 0};      // drifting off: pitch up hard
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

PoolConfig thesis_pool() {
  PoolConfig c;
  c.options = PoolOptions::thesis();
  return c;
}

// A teacher that answers the position it saw `delay` steps ago with command = gain · position,
// flying a slow sine (no noise): the pairs say exactly what its delay does.
std::vector<Sample> delayed_teacher(int delay, float gain) {
  std::vector<Sample> samples;
  for (int t = 0; t < 400; ++t) samples.push_back({0.8f * std::sin(0.05f * t), 0, 0, 0, 0, 0});
  for (int t = 0; t < 400; ++t) samples[t].pitch = gain * samples[std::max(0, t - delay)].ex;
  return samples;
}

TEST(DataPool, UndoingTheTeachersDelayPairsEachCommandWithThePositionItAnswered) {
  constexpr int kDelay = 4;
  constexpr float kGain = 0.5f;
  PoolConfig improved;
  improved.options.neighbours = 1;
  DataPool undone(improved), thesis(thesis_pool());
  undone.set_teacher_delay(kDelay);
  thesis.set_teacher_delay(kDelay);  // the thesis's pool keeps the estimate but pairs as recorded
  const std::vector<Sample> demo = delayed_teacher(kDelay, kGain);
  EXPECT_EQ(undone.learn_demonstration(demo, Planes::kXy).windows, 400 - kDelay - (kWindow - 1));
  EXPECT_EQ(thesis.learn_demonstration(demo, Planes::kXy).windows, 400 - (kWindow - 1));
  double undone_error = 0, thesis_error = 0;
  for (int t = 50; t < 350; ++t) {  // recall along the same sine: the command for the position now
    Window w;
    std::copy(demo.begin() + t - (kWindow - 1), demo.begin() + t + 1, w.begin());
    Recalled a, b;
    ASSERT_TRUE(undone.recall(w, a));
    ASSERT_TRUE(thesis.recall(w, b));
    undone_error += std::abs(a.pitch - kGain * w.back().ex);
    thesis_error += std::abs(b.pitch - kGain * w.back().ex);
  }
  EXPECT_LT(undone_error / 300, 0.01);  // the undelayed law, up to SOINN's node spacing
  EXPECT_GT(thesis_error / 300, 0.03);  // the delayed one: a lag of 4 steps on the sine
  EXPECT_THROW(undone.set_teacher_delay(kMaxTeacherDelaySteps + 1), std::invalid_argument);
}

// The command group (the last command flown, or the running mean of those before): the same
// positions, flown with two different trims, are two keys — a trim in a wind and none
// without — scaled by their own group.
class CommandKeyGroup : public ::testing::TestWithParam<CommandKey> {};

TEST_P(CommandKeyGroup, TellsATrimFromNoneAtTheSamePositions) {
  PoolConfig with;
  with.options = PoolOptions::thesis();
  with.options.command_key = GetParam();
  DataPool pool(with), thesis(thesis_pool());
  EXPECT_EQ(pool.memories()[0].second.shape().key_size, kWindow + 1);
  EXPECT_EQ(thesis.memories()[0].second.shape().key_size, kWindow);
  auto hovering = [](float trim) {
    Window w;
    for (Sample& s : w) s = {0.05f, 0, 0, 0, trim, 0, 0, trim, 0};  // flying the trim for a while
    return w;
  };
  for (DataPool* p : {&pool, &thesis}) {
    p->learn(hovering(0.0f));
    p->learn(hovering(0.3f));
  }
  Recalled r;
  ASSERT_TRUE(pool.recall(hovering(0.3f), r));
  EXPECT_FLOAT_EQ(r.pitch, 0.3f);
  ASSERT_TRUE(pool.recall(hovering(0.0f), r));
  EXPECT_FLOAT_EQ(r.pitch, 0.0f);
  ASSERT_TRUE(thesis.recall(hovering(0.3f), r));
  EXPECT_NE(r.pitch, 0.3f);  // one key for both: SOINN merged them into one node
  // Scaling: a last command one group scale away is as far as a position one position scale away.
  const AssociativeMemory& x = pool.memories()[0].second;
  EXPECT_EQ(x.network().size(), 2);
  const float apart = x.network().weight(1, kWindow) - x.network().weight(0, kWindow);
  EXPECT_NEAR(apart, 0.3 / with.options.command_key_scale, 1e-4);
}
INSTANTIATE_TEST_SUITE_P(DataPool, CommandKeyGroup, ::testing::Values(CommandKey::kLast, CommandKey::kMean));

TEST(DataPool, TheCommandMeansFollowTheCommandsFlownBefore) {
  std::vector<Sample> flight(200, Sample{0, 0, 0, 0.2f, -0.4f, 0.1f});
  fill_command_means(flight);
  EXPECT_EQ(flight[0].mean_pitch, 0.0f);  // from rest: nothing flown before
  EXPECT_NEAR(flight[1].mean_pitch, -0.4f / kCommandMeanSteps, 1e-6);
  EXPECT_NEAR(flight[kCommandMeanSteps].mean_pitch, -0.4f * (1 - std::exp(-1.0f)), 0.01);  // one horizon: 63 %
  EXPECT_NEAR(flight[199].mean_roll, 0.2f, 0.01);
  EXPECT_NEAR(flight[199].mean_vertical, 0.1f, 0.01);
  Sample next{0, 0, 0, 0, 0, 0};
  fill_command_means({&next, 1}, &flight[199]);  // a lesson continues the flight's means
  EXPECT_NEAR(next.mean_pitch, flight[199].mean_pitch + (-0.4f - flight[199].mean_pitch) / kCommandMeanSteps, 1e-6);
}

TEST(DataPool, OptionsSurviveTheMemoryFileAndAVersion1FileLoadsAsTheThesisPool) {
  PoolConfig with;
  with.options.command_key = CommandKey::kLast;
  with.options.command_key_scale = 0.25;
  with.options.recall = RecallMethod::kCluster;
  DataPool pool(with);
  pool.set_teacher_delay(4);
  for (int k = 0; k < 50; ++k) pool.learn(window_at(0.04f * k - 1, 0.02f * k, 0.01f * k));
  const std::string bytes = serialize_memories(pool.memories(), pool.options());
  const DataPool back(thesis_pool(), parse_memories(bytes));  // the file's options, not the config's
  EXPECT_EQ(back.options(), pool.options());
  EXPECT_EQ(serialize_memories(back.memories(), back.options()), bytes);

  DataPool old(thesis_pool());
  for (int k = 0; k < 50; ++k) old.learn(window_at(0.04f * k - 1, 0.02f * k, 0.01f * k));
  const std::string v1 = version_1_file(serialize_memories(old.memories()));
  const DataPool loaded({}, parse_memories(v1));
  EXPECT_EQ(loaded.options(), PoolOptions::thesis());
  EXPECT_EQ(serialize_memories(loaded.memories()), serialize_memories(old.memories()));
  std::string future = bytes;
  future[8] = 3;  // version 3
  EXPECT_THROW(parse_memories(future), std::runtime_error);
}

TEST(DataPool, ClusterRecallIsTheWinWeightedMeanOfTheWinnersCluster) {
  AssociativeMemory m({1, 1, 1.0, 1.0}, {});
  Soinn& net = m.network();  // [key, value] nodes: two clusters, {0, 1, 2} and {3}
  for (const auto& [key, value, wins] : {std::tuple{0.0f, 0.2f, 3.0}, {0.1f, 0.4f, 1.0}, {0.3f, 0.6f, 2.0}, {5.0f, 0.9f, 1.0}}) {
    const float w[2] = {key, value};
    net.add_node(w, wins);
  }
  net.add_edge(0, 1, 0);
  net.add_edge(1, 2, 0);  // node 2 is the winner's neighbour's neighbour
  float value[1];
  const float near[1] = {0.02f}, far[1] = {4.0f};
  ASSERT_TRUE(m.recall_cluster(near, value));
  EXPECT_NEAR(value[0], (3 * 0.2 + 1 * 0.4 + 2 * 0.6) / 6, 1e-6);
  ASSERT_TRUE(m.recall_cluster(far, value));
  EXPECT_NEAR(value[0], 0.9f, 1e-6);
}

// Recall runs every control step of a SOIAM flight: from both sets, with several neighbours.
class RecallAllocation : public ::testing::TestWithParam<bool> {};

TEST_P(RecallAllocation, AllocatesNothing) {
  PoolConfig config;
  config.options.neighbours = 4;
  if (GetParam()) {  // the cluster mean over a key with the last command
    config.options.recall = RecallMethod::kCluster;
    config.options.command_key = CommandKey::kLast;
  }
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
INSTANTIATE_TEST_SUITE_P(DataPool, RecallAllocation, ::testing::Bool());

}  // namespace
}  // namespace quadcrl::policy::soiam
