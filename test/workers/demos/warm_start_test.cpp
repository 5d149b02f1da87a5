// The warm start from demonstrations: the pilot's commands mapped onto the hover task's
// accelerations, cloning that lowers the action error on held-out demonstration episodes
// (MLP and LSTM), the warm-started checkpoint and what it refuses, a SOIAM memory as the
// source, and a short TRPO refinement that is at least as good as the clone.
#include "workers/demos/warm_start.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include "policy/soiam/memory_file.hpp"
#include "test/workers/demos/demo_rig.hpp"
#include "workers/evaluation/evaluation.hpp"
#include "workers/jobs/field_error.hpp"
#include "workers/jobs/training_job.hpp"
#include "workers/training/training_run.hpp"

namespace quadcrl::workers {
namespace {

using testing::record;

std::filesystem::path scratch(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("quadcrl_warm_start_" + std::to_string(::getpid()) + "_" + name);
}

std::filesystem::path demo_csv(const std::vector<DemoEpisode>& episodes, const std::string& name = "demo.csv") {
  std::string csv = demonstration_csv_header();
  for (const DemoEpisode& e : episodes) csv += demonstration_csv_rows(e);
  const std::filesystem::path p = scratch(name);
  std::ofstream(p) << csv;
  return p;
}

TrainerConfig small_hover(policy::Trunk trunk) {
  TrainerConfig c;
  c.network = trunk;
  c.policy_sizes = c.value_sizes = {32, 32};
  c.batch_steps = 1000;
  c.envs = 4;
  return c;
}

TEST(WarmStart, PilotCommandsMapToTheAccelerationOfTheSameTilt) {
  DemoEpisode e{0, policy::soiam::Planes::kXy, {}, {}, {}};
  for (int k = 0; k < 40; ++k) {  // flying +x at 0.5 m/s, a steady command
    e.time_s.push_back(0.05 * k);
    e.samples.push_back({static_cast<float>(-1.0 + 0.025 * k), 0.2f, 0.0f, 0.25f, -0.5f, 0.0f});
    e.yaw_rate.push_back(0.0f);
  }
  const std::vector<DemoTransitions> t = hover_transitions({e}, {});
  ASSERT_EQ(t.size(), 1u);
  const double deg = std::numbers::pi / 180, max = std::tan(15 * deg);  // the task's ±g·tan 15°
  // Pitch −0.5 (nose down 6°) flies forward: ẍ = g·tan 6°; roll 0.25 (3° right): ÿ = g·tan 3° / cos 6°.
  EXPECT_NEAR(t[0].actions(0, 10), std::tan(6 * deg) / max, 1e-6);
  EXPECT_NEAR(t[0].actions(1, 10), std::tan(3 * deg) / std::cos(6 * deg) / max, 1e-6);
  EXPECT_NEAR(t[0].observations(0, 10), -0.75, 1e-6);
  EXPECT_NEAR(t[0].observations(4, 10), 0.5, 1e-5) << "ẋ by central differences";
  EXPECT_NEAR(t[0].observations(5, 10), 0.0, 1e-9);
  // The replayed attitude has followed the commands (NED: pitch −6°, roll +3°), and is at rest at the start.
  EXPECT_NEAR(t[0].observations(3, 39), -6 * deg, 0.5 * deg);
  EXPECT_NEAR(t[0].observations(2, 39), 3 * deg, 0.5 * deg);
  EXPECT_NEAR(t[0].observations(3, 0), 0.0, 1e-9);
  EXPECT_NEAR(t[0].rewards[10], -(0.725 * 0.725 + 0.04 + 0.01 * 0.25), 1e-5) << "the hover reward of the next step";
}

TEST(WarmStart, ZEpisodesAreLeftOut) {
  const std::vector<DemoEpisode> episodes = record(30);  // separate planes: xy, xy, z
  EXPECT_EQ(hover_transitions(episodes, {}).size(), 2u);
}

class Cloning : public ::testing::TestWithParam<policy::Trunk> {};

TEST_P(Cloning, LowersTheActionErrorOnHeldOutDemonstrationEpisodes) {
  const std::vector<DemoTransitions> demos = hover_transitions(record(90), {});  // 6 XY episodes
  ASSERT_EQ(demos.size(), 6u);
  const std::span<const DemoTransitions> train(demos.data(), 4), held_out(demos.data() + 4, 2);
  policy::ObservationNormalizer normalizer(8);
  for (const DemoTransitions& d : train) normalizer.update(d.observations);
  const policy::PolicySpec spec = policy_spec_for(small_hover(GetParam()), sim::make_env("hover", {})->spec());
  const policy::GaussianPolicy<float> policy(spec);
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 1);
  const policy::DemonstrationBatch held_out_batch = cloning_batch(held_out, normalizer);
  const double untrained = policy::mean_action_error(policy, theta.data(), held_out_batch);
  policy::clone_mean_action(policy, theta, cloning_batch(train, normalizer), {.max_iterations = 60});
  const double cloned = policy::mean_action_error(policy, theta.data(), held_out_batch);
  EXPECT_LT(cloned, 0.3 * untrained) << "untrained " << untrained << ", cloned " << cloned;
}

INSTANTIATE_TEST_SUITE_P(BothPolicies, Cloning, ::testing::Values(policy::Trunk::kMlp, policy::Trunk::kLstm),
                         [](const auto& info) { return policy::trunk_name(info.param); });

TEST(WarmStart, CheckpointHoldsTheCloneTheFittedValueAndTheDemonstrationsNormaliser) {
  const TrainerConfig config = small_hover(policy::Trunk::kMlp);
  WarmStartReport report;
  const policy::Checkpoint c = warm_start_checkpoint(config, demo_csv(record(60)), &report);
  EXPECT_EQ(report.episodes, 4);
  EXPECT_EQ(c.counters.updates, 0);
  EXPECT_EQ(c.counters.env_steps, 0) << "recorded demonstrations cost the task no steps";
  EXPECT_GT(c.counters.wall_s, 0.0) << "the warm start's time counts towards the run's";
  EXPECT_EQ(c.normalizer.count(), static_cast<double>(report.samples));
  EXPECT_LT(report.cloning.loss_after, 0.2 * report.cloning.loss_before);
  EXPECT_LT(report.value.loss_after, 0.2 * report.value.loss_before);
  // σ stays the fresh policy's.
  EXPECT_FLOAT_EQ(std::exp(c.theta.back()), static_cast<float>(config.initial_sigma));
  SerialTrainer trainer(config, c);  // a run starts from it
  EXPECT_EQ(trainer.counters().updates, 0);
}

TEST(WarmStart, RefusesBadInputNamingThePath) {
  const TrainerConfig hover = small_hover(policy::Trunk::kMlp);
  auto refusal = [&](const TrainerConfig& config, const std::filesystem::path& path) {
    try {
      warm_start_checkpoint(config, path);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::filesystem::path missing = scratch("missing.csv");
  EXPECT_NE(refusal(hover, missing).find("cannot read demonstrations " + missing.string()), std::string::npos);
  const std::filesystem::path text = scratch("notes.csv");
  std::ofstream(text) << "x,y\n1,2\n";
  EXPECT_NE(refusal(hover, text).find(text.string() + " is not a demonstration"), std::string::npos) << refusal(hover, text);
  const std::filesystem::path checkpoint = scratch("policy.qcrl");
  SerialTrainer trainer(hover);
  policy::save_checkpoint(checkpoint, trainer.checkpoint(), 1);
  EXPECT_NE(refusal(hover, checkpoint).find(checkpoint.string() + ": "), std::string::npos) << refusal(hover, checkpoint);
  const std::filesystem::path demo = demo_csv(record(20), "pole_demo.csv");
  TrainerConfig pole = hover;
  pole.task = "pole";
  EXPECT_EQ(refusal(pole, demo), demo.string() +
                                     " holds demonstrations of the hover task (8 observations, 2 actions); "
                                     "task 'pole' has 12 observations and 2 actions");
  const std::filesystem::path z_only = scratch("z_only.csv");
  std::vector<DemoEpisode> z = record(30);
  z.erase(z.begin(), z.begin() + 2);
  std::ofstream(z_only) << demonstration_csv_header() << demonstration_csv_rows(z[0]);
  EXPECT_NE(refusal(hover, z_only).find(z_only.string() + " holds no XY demonstration episode"), std::string::npos);
}

TEST(WarmStart, FliesASoiamMemoryForItsDemonstration) {
  policy::soiam::DataPool pool(policy::soiam::PoolConfig{});
  for (const DemoEpisode& e : record(120)) pool.learn_demonstration(e.samples, e.plane);
  const std::filesystem::path memory = scratch("memory.soim");
  policy::soiam::save_memory_file(memory, pool.memories(), pool.options());
  WarmStartReport report;
  const policy::Checkpoint c = warm_start_checkpoint(small_hover(policy::Trunk::kMlp), memory, &report);
  EXPECT_EQ(report.episodes, static_cast<int>(kMemoryFlightSeconds / 10));
  EXPECT_EQ(report.flown_steps, report.samples);
  EXPECT_EQ(c.counters.env_steps, report.flown_steps) << "recall flights are counted as env steps";
  EXPECT_LT(report.cloning.loss_after, 0.2 * report.cloning.loss_before);
}

TEST(WarmStart, DaemonHeadCheck) {
  EXPECT_NO_THROW(check_warm_start_head(demonstration_csv_header() + "0,xy,0,1,2,3,0,0,0,0\n", "hover"));
  const std::string header = demonstration_csv_header();
  EXPECT_NO_THROW(check_warm_start_head(header.substr(0, header.size() - 1) + "\r\n0,xy,0,1,2,3,0,0,0,0\r\n", "hover"));
  EXPECT_NO_THROW(check_warm_start_head(policy::soiam::serialize_memories({}).substr(0, 64), "hover"));
  EXPECT_THROW(check_warm_start_head("x,y\n", "hover"), std::runtime_error);
  EXPECT_THROW(check_warm_start_head("QCRLCKPT", "hover"), std::runtime_error);
  EXPECT_THROW(check_warm_start_head(demonstration_csv_header(), "pole"), std::runtime_error);
}

// Short and honest: the clone (the default MLP, 600 s of demonstrations, raw observations as
// a job's warm start), then five TRPO updates from it, both flown by their mean action in the
// bench's wind on the evaluation's seeds: the refined policy's worst flight scores at least the
// clone's.
TEST(WarmStartLearning, RefinedPolicyIsAtLeastAsGoodAsTheClone) {
  TrainerConfig config;
  config.network = policy::Trunk::kMlp;
  config.normalize_observations = false;
  config.env.wind_force_n = {0.4, 0, 0};
  config.env.gust_sigma_n = 0.1;
  const policy::Checkpoint clone = warm_start_checkpoint(config, demo_csv(record(600), "refine_demo.csv"));
  auto worst_return = [&](const policy::Checkpoint& c) {
    double worst = 0;
    for (const EpisodeOutcome& o : evaluate_episodes(c, "hover", config.env, 5, EvalLog::kFirstSeed))
      worst = std::min(worst, o.episode_return);
    return worst;
  };
  SerialTrainer trainer(config, clone);
  for (int k = 0; k < 5; ++k) trainer.iterate();
  const double cloned = worst_return(clone), refined = worst_return(trainer.checkpoint());
  EXPECT_GE(refined, cloned) << "clone " << cloned << ", refined " << refined;
}

}  // namespace
}  // namespace quadcrl::workers

namespace quadcrl::workers {
namespace {

JobSpec warm_job(const std::string& warm_start) {
  return job_spec_from_json({{"task", "hover"},
                             {"policy", "mlp"},
                             {"policy_hidden", 16},
                             {"policy_trunk", 16},
                             {"batch_steps", 400},
                             {"envs", 2},
                             {"max_steps", 400},
                             {"warm_start", warm_start}});
}

TEST(WarmStartJob, TrainsFromTheCloneAndLogsWhatItDid) {
  const std::filesystem::path out = scratch("job");
  std::vector<std::string> log;
  RunSignals signals;
  const RunResult r = run_training_job(warm_job(demo_csv(record(20), "job_demo.csv")), out, signals,
                                       {nullptr, [&](const std::string& line) { log.push_back(line); }});
  ASSERT_EQ(log.size(), 1u);
  EXPECT_TRUE(log[0].starts_with("warm start: 2 demonstration episodes, 400 samples; mean-action error ")) << log[0];
  EXPECT_EQ(r.counters.updates, 1);
  EXPECT_EQ(policy::load_checkpoint(r.checkpoint).normalizer.count(), 0.0) << "raw observations";
  std::filesystem::remove_all(out);
}

TEST(WarmStartJob, TrainsOnRawObservationsUnlessTold) {
  JobSpec spec = warm_job("/var/tmp/demo.csv");
  EXPECT_FALSE(trainer_config(spec).normalize_observations);
  spec.normalize_observations = "on";
  EXPECT_TRUE(trainer_config(spec).normalize_observations);
  spec.warm_start.clear();
  spec.normalize_observations = "auto";
  EXPECT_TRUE(trainer_config(spec).normalize_observations);
}

TEST(WarmStartJob, AMissingFileIsRefusedNamingTheField) {
  RunSignals signals;
  try {
    run_training_job(warm_job("/nonexistent/demo.csv"), scratch("job_missing"), signals, {});
    ADD_FAILURE() << "accepted";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field, "warm_start");
    EXPECT_EQ(e.problem, "cannot read demonstrations /nonexistent/demo.csv");
  }
}

TEST(WarmStartJob, AResumedJobDoesNotWarmStartAgain) {
  const std::filesystem::path checkpoint = scratch("resume.qcrl");
  JobSpec spec = warm_job("/nonexistent/demo.csv");
  policy::save_checkpoint(checkpoint, SerialTrainer(trainer_config(spec)).checkpoint(), 1);
  spec.resume = checkpoint.string();
  RunSignals signals;
  EXPECT_NO_THROW(run_training_job(spec, scratch("job_resumed"), signals, {}));
  std::filesystem::remove_all(scratch("job_resumed"));
}

}  // namespace
}  // namespace quadcrl::workers
