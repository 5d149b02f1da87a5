// The observation normaliser: running statistics merged batch by batch equal those of the
// whole data, and normalize() maps mean + 2σ to 2.
#include "policy/networks/observation_normalizer.hpp"

#include <vector>

#include <gtest/gtest.h>

namespace quadcrl::policy {
namespace {

TEST(ObservationNormalizer, MergedStatisticsEqualTheWholeBatch) {
  const Eigen::MatrixXd all = Eigen::MatrixXd::Random(3, 100) * 5.0 + Eigen::MatrixXd::Constant(3, 100, 2.0);
  ObservationNormalizer merged(3);
  merged.update(all.leftCols(30));
  merged.update(all.middleCols(30, 50));
  merged.update(all.rightCols(20));
  const Eigen::VectorXd mean = all.rowwise().mean();
  const Eigen::VectorXd var = (all.colwise() - mean).rowwise().squaredNorm() / 100.0;
  EXPECT_LT((merged.mean() - mean).norm(), 1e-12);
  EXPECT_LT((merged.variance() - var).norm(), 1e-10);
  std::vector<float> out(3);
  const Eigen::VectorXd x = mean + 2.0 * var.cwiseSqrt();
  merged.normalize({x.data(), 3}, out);
  for (float v : out) EXPECT_NEAR(v, 2.0f, 1e-5f);
}

}  // namespace
}  // namespace quadcrl::policy
