// Short, honest learning runs: serial TRPO must beat a random policy by far on cart-pole and
// on MuJoCo's inverted pendulum within a small budget (a random policy balances ≈ 20 and
// ≈ 5 steps). The full runs are in scripts/bench-learning. And an environment plugin trains,
// and a resumed run continues exactly as an uninterrupted one.
#include "workers/training/serial_trainer.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "sim/mujoco/mujoco_task.hpp"

#include "test/policy/same_training_state.hpp"
#include "workers/evaluation/evaluation.hpp"
#include "workers/jobs/field_error.hpp"
#include "workers/jobs/training_job.hpp"

namespace quadcrl::workers {
namespace {

double train_and_evaluate(policy::Trunk network, std::int64_t budget, const std::string& task = "cartpole") {
  TrainerConfig config;
  config.task = task;
  config.network = network;
  config.seed = 3;
  SerialTrainer trainer(config);
  while (trainer.counters().env_steps < budget) trainer.iterate();
  const auto outcomes = evaluate_episodes(trainer.checkpoint(), task, {}, 5, 100);
  double mean = 0;
  for (const auto& o : outcomes) mean += o.episode_return / outcomes.size();
  return mean;
}

TEST(SerialTrainerLearning, MlpBalancesTheCartPole) { EXPECT_GT(train_and_evaluate(policy::Trunk::kMlp, 60'000), 500.0); }

// A random policy keeps the pole up for ≈ 5 steps (return ≈ 5); 1,000 is the whole episode.
TEST(SerialTrainerLearning, MlpBalancesTheMujocoPendulum) {
  if (!sim::mujoco_built()) GTEST_SKIP() << "built without MuJoCo (QUADCRL_MUJOCO=OFF)";
  EXPECT_GT(train_and_evaluate(policy::Trunk::kMlp, 150'000, "mujoco:inverted-pendulum"), 500.0);
}

// Five times a random policy's ≈ 20 steps (seed 3 reaches ≈ 149 at 30,000 steps).
TEST(SerialTrainerLearning, LstmBeatsARandomPolicyByFar) { EXPECT_GT(train_and_evaluate(policy::Trunk::kLstm, 30'000), 100.0); }

TEST(SerialTrainer, TrainsAnEnvironmentPlugin) {
  TrainerConfig config;
  config.task = "plugin:" + std::string(QUADCRL_BINARY_DIR) + "/examples/plugin/libquadcrl_point_mass.so";
  config.network = policy::Trunk::kMlp;
  config.batch_steps = 800;
  SerialTrainer trainer(config);
  for (int k = 0; k < 3; ++k) {
    const UpdateReport r = trainer.iterate();
    EXPECT_TRUE(std::isfinite(r.mean_return)) << "update " << k;
    EXPECT_LT(r.mean_return, 0.0);  // costs only
  }
  EXPECT_EQ(trainer.counters().updates, 3);
  EXPECT_GE(trainer.counters().env_steps, 3 * 800);
}

TrainerConfig small_cartpole(policy::Trunk network, std::int64_t batch_steps) {
  TrainerConfig config;
  config.task = "cartpole";
  config.network = network;
  config.batch_steps = batch_steps;
  config.envs = 4;
  return config;
}

// Three updates straight equal one update, an interruption and two more, bit for bit: in
// memory and through the checkpoint file.
void expect_exact_resume(const TrainerConfig& config) {
  SerialTrainer straight(config);
  for (int k = 0; k < 3; ++k) straight.iterate();

  SerialTrainer interrupted(config);
  interrupted.iterate();
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("serial-resume-" + std::to_string(::getpid()) + ".qcrl");
  policy::save_checkpoint(file, interrupted.checkpoint(), 1);
  SerialTrainer in_memory(config, interrupted.checkpoint()), from_file(config, policy::load_checkpoint(file));
  std::filesystem::remove(file);
  for (SerialTrainer* resumed : {&in_memory, &from_file}) {
    for (int k = 0; k < 2; ++k) resumed->iterate();
    test::expect_same_training_state(resumed->checkpoint(), straight.checkpoint());
  }
}

long minor_page_faults() {
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

// An update frees and allocates its large buffers (Eigen's GEMM packing, the L-BFGS history,
// the passes' caches) again every batch; faulting them in page by page each time slowed sync
// LSTM jobs down (docs/benchmarks.md). An update must find the memory of one before it in the heap. The
// same update runs twice (resumed from one checkpoint: the same batch), so that no buffer
// grows between the two.
TEST(SerialTrainer, AnUpdateReusesTheMemoryOfTheOneBefore) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the sanitizer's allocator does not take glibc's mallopt settings";
#endif
  TrainerConfig config;
  config.task = "hover";
  config.network = policy::Trunk::kLstm;
  config.envs = 2;
  config.batch_steps = 1600;  // two whole 800-step episodes at least
  config.seed = 1;
  const policy::Checkpoint start = [&] {
    SerialTrainer warm_up(config);
    warm_up.iterate();
    return warm_up.checkpoint();
  }();
  SerialTrainer(config, start).iterate();
  SerialTrainer again(config, start);
  const long before = minor_page_faults();
  again.iterate();
  EXPECT_LT(minor_page_faults() - before, 100);  // ≈ 11,000 when glibc hands the blocks back
}

TEST(SerialTrainer, ResumesExactlyFromItsCheckpoint) { expect_exact_resume(small_cartpole(policy::Trunk::kMlp, 1000)); }

TEST(SerialTrainer, ResumesTheLstmExactlyFromItsCheckpoint) {
  TrainerConfig config = small_cartpole(policy::Trunk::kLstm, 100);
  config.trpo.cg_iterations = 5;  // a fast update: every part of it still runs
  config.value_fit.max_iterations = 5;
  expect_exact_resume(config);
}

TEST(SerialTrainer, RefusesACheckpointOfAnotherTask) {
  TrainerConfig config = small_cartpole(policy::Trunk::kMlp, 200);
  const policy::Checkpoint saved = SerialTrainer(config).checkpoint();
  config.task = "hover";
  EXPECT_THROW(SerialTrainer(config, saved), std::invalid_argument);
}

// One update of `config` from the same start: its report and its checkpoint.
std::pair<UpdateReport, policy::Checkpoint> one_update(const TrainerConfig& config) {
  SerialTrainer trainer(config);
  const UpdateReport report = trainer.iterate();
  return {report, trainer.checkpoint()};
}

TrainerConfig fast_cartpole(policy::Trunk network) {
  TrainerConfig config = small_cartpole(network, 300);
  config.trpo.cg_iterations = 5;
  config.value_fit.max_iterations = 5;
  return config;
}

// γ and λ shape the advantages, hence θ's step; λ-returns the value targets, hence φ.
TEST(SerialTrainer, UsesGammaLambdaAndTheValueTargets) {
  const TrainerConfig base = fast_cartpole(policy::Trunk::kMlp);
  const auto [base_report, reference] = one_update(base);
  TrainerConfig gamma = base, lambda = base, lambda_returns = base;
  gamma.gae.gamma = 0.9;
  lambda.gae.lambda = 0.5;
  lambda_returns.lambda_returns = true;
  EXPECT_NE(one_update(gamma).second.theta, reference.theta) << "gamma";
  EXPECT_NE(one_update(lambda).second.theta, reference.theta) << "lambda";
  const policy::Checkpoint with_lambda_returns = one_update(lambda_returns).second;
  EXPECT_EQ(with_lambda_returns.theta, reference.theta);  // the same advantages
  EXPECT_NE(with_lambda_returns.phi, reference.phi) << "lambda_returns";
}

// Rewards ×10 before GAE: value targets ×10 (their squared error ≈ ×100), returns reported as the task's.
TEST(SerialTrainer, ScalesRewardsBeforeGaeAndReportsTheTasksReturns) {
  const TrainerConfig base = fast_cartpole(policy::Trunk::kMlp);
  TrainerConfig scaled = base;
  scaled.reward_scale = 10.0;
  const UpdateReport plain = one_update(base).first, ten = one_update(scaled).first;
  EXPECT_EQ(ten.mean_return, plain.mean_return);
  EXPECT_GT(ten.value_loss, 10 * plain.value_loss);
}

// Off: no statistics are gathered, the normaliser stays the identity, and the checkpoint
// round-trips and resumes so (its normalisation is told by its empty statistics).
TEST(SerialTrainer, WithoutObservationNormalisationTheInputsStayRaw) {
  TrainerConfig config = fast_cartpole(policy::Trunk::kMlp);
  config.normalize_observations = false;
  SerialTrainer trainer(config);
  trainer.iterate();
  trainer.iterate();
  EXPECT_EQ(trainer.normalizer().count(), 0.0);
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("no-normaliser-" + std::to_string(::getpid()) + ".qcrl");
  policy::save_checkpoint(file, trainer.checkpoint(), 1);
  const policy::Checkpoint saved = policy::load_checkpoint(file);
  std::filesystem::remove(file);
  EXPECT_EQ(saved.normalizer.count(), 0.0);
  JobSpec resume;
  resume.env.task = "cartpole";
  const TrainerConfig adopted = trainer_config(resume, &saved);
  EXPECT_FALSE(adopted.normalize_observations);  // auto: as it was trained
  resume.normalize_observations = "on";
  EXPECT_THROW(trainer_config(resume, &saved), FieldError);
  SerialTrainer resumed(adopted, saved);
  resumed.iterate();
  EXPECT_EQ(resumed.normalizer().count(), 0.0);
  const std::vector<double> raw = {50.0, -3.0, 0.5, 12.0};
  std::vector<float> seen(raw.size());
  resumed.normalizer().normalize(raw, seen);
  for (std::size_t k = 0; k < raw.size(); ++k) EXPECT_EQ(seen[k], static_cast<float>(raw[k]));

  TrainerConfig normalised = config;
  normalised.normalize_observations = true;
  SerialTrainer on(normalised);
  on.iterate();
  EXPECT_GT(on.normalizer().count(), 0.0);
}

// The thesis's LSTM policy with an MLP value network: it trains, and its checkpoint reloads
// and resumes with the MLP value network.
TEST(SerialTrainer, TrainsAnLstmPolicyWithAnMlpValueNetwork) {
  TrainerConfig config = fast_cartpole(policy::Trunk::kLstm);
  config.batch_steps = 100;
  config.value_network = policy::Trunk::kMlp;
  SerialTrainer trainer(config);
  EXPECT_TRUE(std::isfinite(trainer.iterate().value_loss));
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("mlp-value-" + std::to_string(::getpid()) + ".qcrl");
  policy::save_checkpoint(file, trainer.checkpoint(), 1);
  const policy::Checkpoint saved = policy::load_checkpoint(file);
  std::filesystem::remove(file);
  EXPECT_EQ(saved.policy.trunk, policy::Trunk::kLstm);
  EXPECT_EQ(saved.value.trunk, policy::Trunk::kMlp);
  EXPECT_EQ(saved.value.hidden_size, 64);  // the MLP's own default widths
  EXPECT_EQ(saved.value.trunk_size, 64);
  EXPECT_EQ(saved.phi, trainer.checkpoint().phi);
  SerialTrainer resumed(config, saved);
  EXPECT_TRUE(std::isfinite(resumed.iterate().value_loss));
  EXPECT_EQ(resumed.counters().updates, 2);
}

// The value fit's subsample left to the value network's kind: every 4th window for an LSTM
// value network, every window for an MLP one; a given one stays.
TEST(SerialTrainer, TheValueNetworksKindChoosesTheValueSubsample) {
  TrainerConfig config = fast_cartpole(policy::Trunk::kLstm);
  EXPECT_EQ(SerialTrainer(config).config().value_fit.subsample, 4);
  config.value_network = policy::Trunk::kMlp;
  EXPECT_EQ(SerialTrainer(config).config().value_fit.subsample, 1);
  config.value_fit.subsample = 3;
  EXPECT_EQ(SerialTrainer(config).config().value_fit.subsample, 3);
}

// Cart-pole: 4 observations, 1 action. A dense layer has in·out + out parameters; an LSTM of
// width h on input x has 4h(x + h + 1).
TEST(SerialTrainer, NetworkSizesSetTheParameterCounts) {
  const sim::EnvSpec env = sim::make_env("cartpole", {})->spec();
  TrainerConfig mlp = small_cartpole(policy::Trunk::kMlp, 100);
  mlp.policy_sizes = {32, 16};
  const policy::PolicySpec mlp_policy = policy_spec_for(mlp, env);
  const std::int64_t mlp_count = (4 * 32 + 32) + (32 * 16 + 16) + (16 * 1 + 1) + 1;  // + log σ
  EXPECT_EQ(policy::GaussianPolicy<float>(mlp_policy).parameter_count(), mlp_count);
  // The value network mirrors the policy unless told otherwise.
  EXPECT_EQ(policy::Network<float>(value_spec_for(mlp, mlp_policy)).parameter_count(), mlp_count - 1);
  mlp.value_sizes = {8, 0};
  EXPECT_EQ(policy::Network<float>(value_spec_for(mlp, mlp_policy)).parameter_count(), (4 * 8 + 8) + (8 * 16 + 16) + (16 + 1));

  TrainerConfig lstm = small_cartpole(policy::Trunk::kLstm, 100);
  lstm.policy_sizes = {0, 32};
  const policy::PolicySpec lstm_policy = policy_spec_for(lstm, env);
  EXPECT_EQ(lstm_policy.hidden_size, 128);  // the thesis's dense layer
  EXPECT_EQ(policy::GaussianPolicy<float>(lstm_policy).parameter_count(),
            (4 * 128 + 128) + 4 * 32 * (128 + 32 + 1) + (32 * 2 + 2));  // μ and σ heads
  SerialTrainer trainer(mlp);
  EXPECT_EQ(static_cast<std::int64_t>(trainer.theta().size()), mlp_count);
}

// A resumed run keeps the checkpoint's architecture; a size or kind given that contradicts
// it is refused by name.
TEST(SerialTrainer, AResumeRefusesContradictingArchitectureFields) {
  TrainerConfig config = small_cartpole(policy::Trunk::kMlp, 100);
  config.policy_sizes = {32, 16};
  const policy::Checkpoint saved = SerialTrainer(config).checkpoint();
  JobSpec spec;
  spec.env.task = "cartpole";  // and policy auto, the default: the checkpoint's kind
  const TrainerConfig adopted = trainer_config(spec, &saved);
  EXPECT_EQ(adopted.network, policy::Trunk::kMlp);
  EXPECT_EQ(policy_spec_for(adopted, sim::make_env("cartpole", {})->spec()), saved.policy);
  EXPECT_EQ(value_spec_for(adopted, saved.policy), saved.value);
  const auto refused_field = [&](auto change) {
    JobSpec s = spec;
    change(s);
    try {
      trainer_config(s, &saved);
    } catch (const FieldError& e) {
      return e.field + ": " + e.problem;
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(refused_field([](JobSpec& s) { s.policy_hidden = 64; }),
            "policy_hidden: 64 differs from the resumed checkpoint's 32 (leave it 0 to resume)");
  EXPECT_EQ(refused_field([](JobSpec& s) { s.policy_trunk = 16; }), "(accepted)");
  EXPECT_EQ(refused_field([](JobSpec& s) { s.value_trunk = 17; }).substr(0, 12), "value_trunk:");
  EXPECT_EQ(refused_field([](JobSpec& s) { s.policy = "lstm"; }),
            "policy: 'lstm' differs from the resumed checkpoint's 'mlp' (leave it auto to resume)");
  EXPECT_EQ(refused_field([](JobSpec& s) { s.policy = "mlp"; }), "(accepted)");
  EXPECT_EQ(refused_field([](JobSpec& s) { s.value_network = "lstm"; }),
            "value_network: 'lstm' differs from the resumed checkpoint's 'mlp' (leave it auto to resume)");
}

}  // namespace
}  // namespace quadcrl::workers
