// Windows of long sequences (sequence_windows.hpp) and the narrow step product the LSTM runs
// them with (narrow_product.hpp), against the full-sequence pass and Eigen.
#include "policy/networks/sequence_windows.hpp"

#include <random>

#include <gtest/gtest.h>

#include "policy/networks/narrow_product.hpp"

namespace quadcrl::policy {
namespace {

constexpr int kSteps = 23, kBatch = 3, kWindow = 5;

struct Sequences {
  Network<double> net{NetworkSpec{Trunk::kLstm, 3, 6, 5, 2}};
  Vector<double> params;
  Matrix<double> input;
  std::vector<double> continues;
};

// Three 23-step sequences with episode starts at t = 0 and in the middle of some windows.
Sequences make_sequences() {
  Sequences s;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  s.params.resize(s.net.parameter_count());
  s.net.initialize({s.params.data(), static_cast<std::size_t>(s.params.size())}, 3, 1.0);
  s.params += 0.1 * Vector<double>::NullaryExpr(s.params.size(), [&] { return normal(rng); });
  s.input = Matrix<double>::NullaryExpr(3, kSteps * kBatch, [&] { return normal(rng); });
  s.continues.assign(kSteps * kBatch, 1.0);
  for (int t = 0; t < kSteps; ++t)
    for (int b = 0; b < kBatch; ++b)
      if (t == 0 || t == 7 + 4 * b) s.continues[t * kBatch + b] = 0.0;
  return s;
}

// The windowed pass: inputs gathered, initial states from the full pass `full`.
void windowed_forward(const Sequences& s, const SequenceWindows& w, const NetworkCache<double>& full, NetworkCache<double>& out) {
  Matrix<double> input;
  std::vector<double> continues;
  RecurrentState<double> initial;
  w.gather(s.input, input);
  w.gather<double>(s.continues, continues, 0.0);
  w.initial_states(full, initial);
  s.net.forward(s.params.data(), input, w.steps(), w.batch(), continues, &initial, out);
}

TEST(SequenceWindows, WindowsFromStoredStatesReproduceTheFullPass) {
  const Sequences s = make_sequences();
  NetworkCache<double> full, windowed;
  s.net.forward(s.params.data(), s.input, kSteps, kBatch, s.continues, nullptr, full);
  const SequenceWindows w(kSteps, kBatch, kWindow);
  ASSERT_EQ(w.steps(), kWindow);
  ASSERT_EQ(w.batch(), kBatch * 5);  // ⌈23/5⌉ windows per sequence
  windowed_forward(s, w, full, windowed);
  Matrix<double> expected;
  w.gather(full.output, expected);
  std::vector<double> real;  // 0 for the tail's padding, whose outputs mean nothing
  w.gather<double>(std::vector<double>(kSteps * kBatch, 1.0), real, 0.0);
  const Eigen::Map<const Eigen::RowVectorXd> mask(real.data(), static_cast<Eigen::Index>(real.size()));
  EXPECT_LT(((windowed.output - expected).array().rowwise() * mask.array()).abs().maxCoeff(), 1e-12);
  EXPECT_EQ(mask.sum(), kSteps * kBatch);
}

TEST(SequenceWindows, GradientThroughWindowsIsBackpropagationTruncatedAtTheirBoundaries) {
  const Sequences s = make_sequences();
  std::mt19937_64 rng(4);
  std::normal_distribution<double> normal;
  const Matrix<double> d_output = Matrix<double>::NullaryExpr(2, kSteps * kBatch, [&] { return normal(rng); });
  NetworkCache<double> full, windowed;
  s.net.forward(s.params.data(), s.input, kSteps, kBatch, s.continues, nullptr, full);
  Vector<double> truncated = Vector<double>::Zero(s.net.parameter_count()), through_windows = truncated;
  s.net.backward(s.params.data(), full, d_output, truncated.data(), kWindow);
  const SequenceWindows w(kSteps, kBatch, kWindow);
  windowed_forward(s, w, full, windowed);
  Matrix<double> d_windowed;
  w.gather(d_output, d_windowed);  // padding gets zero
  s.net.backward(s.params.data(), windowed, d_windowed, through_windows.data());
  EXPECT_LT((through_windows - truncated).norm(), 1e-10 * truncated.norm());
}

TEST(SequenceWindows, SubsampleKeepsEveryKthWindowOfEachSequenceAndPadsTheTail) {
  // 2 sequences of 7 steps in windows of 2: windows k = 0 … 3 of each; every 2nd from 1: k 1, 3.
  const SequenceWindows w(7, 2, 2, 2, 1);
  ASSERT_EQ(w.batch(), 4);
  std::vector<double> packed(14);
  for (int j = 0; j < 14; ++j) packed[j] = j;  // the value of sample (t, b) is t·2 + b
  std::vector<double> out;
  w.gather<double>(packed, out, -1.0);
  // Columns (k 1, b 0), (k 1, b 1), (k 3, b 0), (k 3, b 1) at τ = 0, then at τ = 1: steps 2, 6
  // and 3, 7 (past the end: padding).
  EXPECT_EQ(out, (std::vector<double>{4, 5, 12, 13, 6, 7, -1, -1}));
}

TEST(SequenceWindows, ASubsampleOfShortSequencesIsNeverEmpty) {
  // 3 windows per sequence, every 4th from offset 3: window 0 of each rather than none.
  const SequenceWindows w(150, 8, 50, 4, 3);
  EXPECT_EQ(w.batch(), 8);
  std::vector<double> packed(150 * 8), out;
  for (std::size_t j = 0; j < packed.size(); ++j) packed[j] = static_cast<double>(j);
  w.gather<double>(packed, out, -1.0);
  EXPECT_EQ(out[0], 0.0);  // step 0 of sequence 0
}

TEST(SequenceWindows, WholeSequencesAreTheIdentity) {
  EXPECT_TRUE(SequenceWindows(40, 8, 40).identity());
  EXPECT_TRUE(SequenceWindows(40, 8, 1000).identity());
  EXPECT_FALSE(SequenceWindows(40, 8, 39).identity());
  EXPECT_FALSE(SequenceWindows(40, 8, 20, 2).identity());
  EXPECT_THROW(SequenceWindows(40, 8, 10, 2, 2), std::invalid_argument);
}

TEST(NarrowProduct, AgreesWithEigenAtEveryWidthAndShape) {
  std::mt19937_64 rng(5);
  std::normal_distribution<float> normal;
  for (const auto& [rows, depth] : {std::pair{512, 128}, {128, 512}, {40, 7}, {16, 5}})
    for (int cols = 1; cols <= 17; ++cols) {
      const Matrix<float> w = Matrix<float>::NullaryExpr(rows, depth, [&] { return normal(rng); });
      const Matrix<float> x = Matrix<float>::NullaryExpr(depth, cols, [&] { return normal(rng); });
      Matrix<float> y = Matrix<float>::NullaryExpr(rows, cols, [&] { return normal(rng); }), expected = y;
      expected.noalias() += w * x;
      add_narrow_product(w.data(), rows, depth, x.data(), cols, y.data());
      EXPECT_LT((y - expected).cwiseAbs().maxCoeff(), 1e-4f * std::sqrt(static_cast<float>(depth)))
          << rows << " x " << depth << " · " << cols << " columns";
    }
}

}  // namespace
}  // namespace quadcrl::policy
