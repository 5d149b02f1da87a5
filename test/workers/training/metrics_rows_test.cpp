#include "workers/training/metrics_rows.hpp"

#include <gtest/gtest.h>

namespace quadcrl::workers {
namespace {

TEST(MetricsRows, AMetricsRowReadsBackAsWritten) {
  const MetricsRow row{12.5, 40'000, 7, -812.25, 3.5, 0.0099, 1.25, 0.5, 3200.5};
  std::string line = format_row(row);
  ASSERT_EQ(line.back(), '\n');
  line.pop_back();
  const std::optional<MetricsRow> read = parse_metrics_row(line);
  ASSERT_TRUE(read);
  EXPECT_DOUBLE_EQ(read->wall_s, 12.5);
  EXPECT_EQ(read->env_steps, 40'000);
  EXPECT_EQ(read->updates, 7);
  EXPECT_DOUBLE_EQ(read->mean_return, -812.25);
  EXPECT_DOUBLE_EQ(read->mean_episode_s, 3.5);
  EXPECT_DOUBLE_EQ(read->kl, 0.0099);
  EXPECT_DOUBLE_EQ(read->entropy, 1.25);
  EXPECT_DOUBLE_EQ(read->value_loss, 0.5);
  EXPECT_DOUBLE_EQ(read->steps_per_s, 3200.5);
}

TEST(MetricsRows, AnEvalRowReadsBackAsWritten) {
  const EvalRow row{1.5, 1000, 3, -5.5, -9.25, 200, -4.5};
  std::string line = format_row(row);
  line.pop_back();
  const std::optional<EvalRow> read = parse_eval_row(line);
  ASSERT_TRUE(read);
  EXPECT_EQ(read->updates, 3);
  EXPECT_DOUBLE_EQ(read->mean_return, -5.5);
  EXPECT_DOUBLE_EQ(read->min_return, -9.25);
  EXPECT_DOUBLE_EQ(read->mean_steps, 200);
  EXPECT_DOUBLE_EQ(read->best_half_mean, -4.5);
}

// A reader follows a file its writer is appending to: the header and a row cut short are
// not rows, and neither is a row of the other file.
TEST(MetricsRows, TheHeaderATornRowAndAForeignRowAreNoRows) {
  EXPECT_FALSE(parse_metrics_row(kMetricsHeader));
  EXPECT_FALSE(parse_eval_row(kEvalHeader));
  EXPECT_FALSE(parse_metrics_row("12.5,40000,7,-812.25,3.5,0.0099"));
  EXPECT_FALSE(parse_metrics_row("12.5,40000,7,-812.25,3.5,0.0099,1.25,0.5,"));
  EXPECT_FALSE(parse_metrics_row("12.5,40000,7,-812.25,3.5,0.0099,1.25,0.5,x"));
  EXPECT_FALSE(parse_eval_row("1.5,1000,3,-5.5,-9.25,200,-4.5,1"));
  EXPECT_FALSE(parse_metrics_row(""));
}

TEST(MetricsRows, ARunResumedFromAnUpdateKeepsTheRowsUpToItAndTheHeader) {
  std::string metrics = std::string(kMetricsHeader) + "\n";
  for (std::int64_t u = 1; u <= 5; ++u) metrics += format_row(MetricsRow{.env_steps = 100 * u, .updates = u});
  const std::string kept = std::string(kMetricsHeader) + "\n" + format_row(MetricsRow{.env_steps = 100, .updates = 1}) +
                           format_row(MetricsRow{.env_steps = 200, .updates = 2}) +
                           format_row(MetricsRow{.env_steps = 300, .updates = 3});
  EXPECT_EQ(rows_up_to(metrics + "3.5,1", 3), kept);  // a torn last line goes too
  EXPECT_EQ(rows_up_to(metrics, 5), metrics);
  const std::string evals =
      std::string(kEvalHeader) + "\n" + format_row(EvalRow{.updates = 2}) + format_row(EvalRow{.updates = 4});
  EXPECT_EQ(rows_up_to(evals, 3), std::string(kEvalHeader) + "\n" + format_row(EvalRow{.updates = 2}));
  EXPECT_EQ(rows_up_to(evals, 0), std::string(kEvalHeader) + "\n");
}

TEST(MetricsRows, ColumnsFollowTheHeader) {
  const std::vector<std::string> columns = columns_of(kMetricsHeader);
  ASSERT_EQ(columns.size(), 9u);
  EXPECT_EQ(columns.front(), "wall_s");
  EXPECT_EQ(columns[2], "updates");
  EXPECT_EQ(columns.back(), "steps_per_s");
  EXPECT_EQ(columns_of(kEvalHeader).size(), 7u);
}

}  // namespace
}  // namespace quadcrl::workers
