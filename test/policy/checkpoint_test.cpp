#include "policy/checkpoint.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace quadcrl::policy {
namespace {

Checkpoint sample() {
  Checkpoint c;
  c.task = "hover";
  c.policy = thesis_policy(8, 2);
  c.value = {Trunk::kLstm, 8, 128, 128, 1};
  GaussianPolicy<float> policy(c.policy);
  c.theta.resize(policy.parameter_count());
  policy.initialize(c.theta, 1);
  c.phi.resize(Network<float>(c.value).parameter_count());
  Network<float>(c.value).initialize(c.phi, 2, 1.0f);
  c.normalizer = ObservationNormalizer(8);
  c.normalizer.update(Eigen::MatrixXd::Random(8, 50));
  c.counters = {123456, 42, 99, 61.5};
  return c;
}

std::string error_of(const std::string& bytes) {
  try {
    parse_checkpoint(bytes);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, RoundTripIsExact) {
  const Checkpoint c = sample();
  const auto path = std::filesystem::temp_directory_path() / ("quadcrl_ckpt_" + std::to_string(::getpid()) + ".qcrl");
  save_checkpoint(path, c, 1);
  const Checkpoint back = load_checkpoint(path);
  std::filesystem::remove(path);
  EXPECT_EQ(back.task, c.task);
  EXPECT_EQ(back.policy, c.policy);
  EXPECT_EQ(back.value, c.value);
  EXPECT_EQ(back.theta, c.theta);
  EXPECT_EQ(back.phi, c.phi);
  EXPECT_EQ(back.normalizer.count(), c.normalizer.count());
  EXPECT_EQ(back.normalizer.mean(), c.normalizer.mean());
  EXPECT_EQ(back.normalizer.sum_of_squares(), c.normalizer.sum_of_squares());
  EXPECT_EQ(back.counters, c.counters);
}

TEST(Checkpoint, KeepsTheLastVersionsNewestFirst) {
  const auto dir = std::filesystem::temp_directory_path() / ("quadcrl_keep_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "checkpoint.qcrl";
  Checkpoint c = sample();
  for (int updates = 1; updates <= 5; ++updates) {
    c.counters.updates = updates;
    save_checkpoint(path, c, 3);
  }
  EXPECT_EQ(older_checkpoint(path, 2), dir / "checkpoint.2.qcrl");
  EXPECT_EQ(load_checkpoint(path).counters.updates, 5);
  EXPECT_EQ(load_checkpoint(older_checkpoint(path, 1)).counters.updates, 4);
  EXPECT_EQ(load_checkpoint(older_checkpoint(path, 2)).counters.updates, 3);
  EXPECT_FALSE(std::filesystem::exists(older_checkpoint(path, 3)));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 3);
  std::filesystem::remove_all(dir);
}

TEST(Checkpoint, EveryFlippedByteIsDetected) {
  const std::string bytes = serialize_checkpoint(sample());
  // A sample of positions across header, parameters and trailer.
  for (std::size_t at = 0; at < bytes.size(); at += bytes.size() / 97 + 1) {
    std::string damaged = bytes;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x10);
    EXPECT_FALSE(error_of(damaged).empty()) << "flip at byte " << at << " went unnoticed";
  }
  std::string damaged = bytes;
  damaged[bytes.size() / 2] ^= 1;
  EXPECT_NE(error_of(damaged).find("CRC"), std::string::npos);
}

TEST(Checkpoint, ForeignTruncatedAndMissingFilesAreRefusedClearly) {
  const std::string bytes = serialize_checkpoint(sample());
  EXPECT_NE(error_of("PNG and other things").find("not a quadcrl checkpoint"), std::string::npos);
  EXPECT_FALSE(error_of(bytes.substr(0, bytes.size() / 3)).empty());
  std::string future = bytes;
  future[8] = 7;  // format version
  EXPECT_NE(error_of(future).find("version 7"), std::string::npos);
  try {
    load_checkpoint("/nonexistent/checkpoint.qcrl");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/checkpoint.qcrl"), std::string::npos);
  }
}

}  // namespace
}  // namespace quadcrl::policy
