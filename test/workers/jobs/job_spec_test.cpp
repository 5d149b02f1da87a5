// The hyperparameters of the field table (workers/jobs/job_spec.hpp): each reaches the
// trainer's configuration from the command line and from JSON, a bad value is refused by
// name, a task's defaults fill only what was not given, and a resumed run keeps the
// checkpoint's architecture.
#include "workers/jobs/job_spec.hpp"
#include "workers/jobs/command_options.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "workers/jobs/spec_fields.hpp"
#include "workers/jobs/training_job.hpp"

namespace quadcrl::workers {
namespace {

// Parses `train`-like arguments into a spec (CLI11 wants argv in reverse order as a vector).
JobSpec parse_cli(std::vector<std::string> args, const TaskDefaults& defaults = {}) {
  CLI::App app;
  JobSpec spec;
  add_job_options(app, spec, defaults);
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  app.parse(reversed);
  return spec;
}

// Every new field, with a value that is not its default.
const std::vector<std::pair<std::string, nlohmann::json>> kNewFields = {
    {"policy_hidden", 32},
    {"policy_trunk", 16},
    {"initial_sigma", 0.25},
    {"value_network", "mlp"},
    {"value_hidden", 24},
    {"value_trunk", 8},
    {"gamma", 0.9},
    {"lambda", 0.5},
    {"reward_scale", 0.1},
    {"normalize_observations", "off"},
    {"cg_iterations", 7},
    {"cg_damping", 0.05},
    {"line_search_steps", 4},
    {"backtrack_ratio", 0.8},
    {"value_targets", "lambda"},
    {"warm_start", "/var/tmp/demo.csv"},
};

std::string cli_text(const nlohmann::json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

TEST(JobSpec, EveryNewFieldRoundTripsFromTheCommandLineThroughJson) {
  const JobSpec defaults;
  for (const auto& [field, value] : kNewFields) {
    const JobSpec spec = parse_cli({option_name(field), cli_text(value)});
    const nlohmann::json json = to_json(spec);
    EXPECT_EQ(json.at(field), value) << field;
    EXPECT_NE(to_json(defaults).value(field, nlohmann::json()), value) << field << " should differ from its default";
    EXPECT_EQ(to_json(job_spec_from_json(json)), json) << field;
  }
}

TEST(JobSpec, NewFieldsReachTheTrainersConfiguration) {
  nlohmann::json json = nlohmann::json::object();
  for (const auto& [field, value] : kNewFields) json[field] = value;
  json["policy"] = "lstm";
  const TrainerConfig c = trainer_config(job_spec_from_json(json));
  EXPECT_EQ(c.policy_sizes.hidden, 32);
  EXPECT_EQ(c.policy_sizes.trunk, 16);
  EXPECT_EQ(c.initial_sigma, 0.25);
  EXPECT_EQ(c.value_network, policy::Trunk::kMlp);
  EXPECT_EQ(c.value_sizes.hidden, 24);
  EXPECT_EQ(c.value_sizes.trunk, 8);
  EXPECT_EQ(c.gae.gamma, 0.9);
  EXPECT_EQ(c.gae.lambda, 0.5);
  EXPECT_EQ(c.reward_scale, 0.1);
  EXPECT_FALSE(c.normalize_observations);
  EXPECT_EQ(c.trpo.cg_iterations, 7);
  EXPECT_EQ(c.trpo.cg_damping, 0.05);
  EXPECT_EQ(c.trpo.line_search_steps, 4);
  EXPECT_EQ(c.trpo.backtrack_ratio, 0.8);
  EXPECT_TRUE(c.lambda_returns);
}

// Today's behaviour, the thesis's where it states it.
TEST(JobSpec, DefaultsAreTodaysBehaviour) {
  const TrainerConfig c = trainer_config(JobSpec{});
  const TrainerConfig today;
  EXPECT_EQ(c.gae.gamma, 0.995);
  EXPECT_EQ(c.gae.lambda, 0.97);
  EXPECT_EQ(c.reward_scale, 1.0);
  EXPECT_TRUE(c.normalize_observations);
  EXPECT_FALSE(c.lambda_returns);
  EXPECT_FALSE(c.value_network.has_value());
  EXPECT_EQ(c.trpo.cg_iterations, today.trpo.cg_iterations);
  EXPECT_EQ(c.trpo.cg_damping, today.trpo.cg_damping);
  EXPECT_EQ(c.trpo.line_search_steps, today.trpo.line_search_steps);
  EXPECT_EQ(c.trpo.backtrack_ratio, today.trpo.backtrack_ratio);
  EXPECT_EQ(c.initial_sigma, today.initial_sigma);
}

std::string field_refused(const nlohmann::json& json) {
  try {
    job_spec_from_json(json);
  } catch (const FieldError& e) {
    return e.field;
  }
  return "(accepted)";
}

TEST(JobSpec, OutOfRangeAndWrongTypesAreRefusedNamingTheField) {
  const std::vector<std::pair<std::string, nlohmann::json>> out_of_range = {
      {"policy_hidden", -1},  {"policy_trunk", 4097}, {"initial_sigma", 0.0},   {"value_network", "gru"},
      {"value_hidden", -1},   {"value_trunk", 5000},  {"gamma", 0.0},           {"gamma", 1.5},
      {"lambda", -0.1},       {"lambda", 1.01},       {"reward_scale", 0.0},    {"normalize_observations", "yes"},
      {"cg_iterations", 0},   {"cg_damping", -1.0},   {"line_search_steps", 0}, {"backtrack_ratio", 1.0},
      {"value_targets", "td"}};
  for (const auto& [field, value] : out_of_range) EXPECT_EQ(field_refused({{field, value}}), field) << value;
  for (const auto& [field, value] : kNewFields) {
    const nlohmann::json wrong = value.is_string() ? nlohmann::json(1) : nlohmann::json("1");
    EXPECT_EQ(field_refused({{field, wrong}}), field) << "wrong type";
  }
  EXPECT_EQ(field_refused({{"cg_iterations", 2.5}}), "cg_iterations");
  for (const auto& [option, value] : std::vector<std::pair<std::string, std::string>>{
           {"--gamma", "2"}, {"--lambda", "x"}, {"--cg-iterations", "0"}, {"--value-network", "gru"}}) {
    try {
      parse_cli({option, value});
      ADD_FAILURE() << option << " " << value << " accepted";
    } catch (const CLI::ParseError& e) {
      EXPECT_NE(std::string(e.what()).find(option), std::string::npos) << e.what();
    }
  }
}

// Every integer and number field's bounds, as the field table gives them.
struct FieldBounds {
  std::vector<std::tuple<std::string, double, double>> reals;
  std::vector<std::tuple<std::string, std::int64_t, std::int64_t>> integers;
  template <class T>
  void integer(const char* name, T&, T lo, T hi, const char*) {
    integers.emplace_back(name, lo, hi);
  }
  void number(const char* name, double&, double lo, double hi, const char*) { reals.emplace_back(name, lo, hi); }
  void numbers(const char*, std::vector<double>&, int, double, double, const char*) {}
  void choice(const char*, std::string&, const std::vector<std::string>&, const char*) {}
  void path(const char*, std::string&, const char*) {}
  void hosts(const char*, std::vector<std::string>&, const char*) {}
};

// Each bound is the field's own: taken at the bound, refused just beyond it.
TEST(JobSpec, EveryIntegerAndNumberFieldTakesItsBoundsAndRefusesBeyondThem) {
  JobSpec spec;
  FieldBounds bounds;
  visit_job_fields(spec, bounds);
  ASSERT_GT(bounds.integers.size() + bounds.reals.size(), 30u);
  for (const auto& [name, lo, hi] : bounds.integers) {
    EXPECT_EQ(field_refused({{name, lo}}), "(accepted)") << name << " = " << lo;
    EXPECT_EQ(field_refused({{name, hi}}), "(accepted)") << name << " = " << hi;
    if (lo > std::numeric_limits<std::int64_t>::min()) {
      EXPECT_EQ(field_refused({{name, lo - 1}}), name) << lo - 1;
    }
    if (hi < std::numeric_limits<std::int64_t>::max()) {
      EXPECT_EQ(field_refused({{name, hi + 1}}), name) << hi + 1;
    }
  }
  for (const auto& [name, lo, hi] : bounds.reals) {
    EXPECT_EQ(field_refused({{name, lo}}), "(accepted)") << name << " = " << lo;
    EXPECT_EQ(field_refused({{name, hi}}), "(accepted)") << name << " = " << hi;
    EXPECT_EQ(field_refused({{name, std::nextafter(lo, -HUGE_VAL)}}), name) << "below " << lo;
    EXPECT_EQ(field_refused({{name, std::nextafter(hi, HUGE_VAL)}}), name) << "above " << hi;
  }
}

const TaskDefaults kCartPoleRow = {{"cartpole", {{"gamma", 0.9}, {"batch_steps", 1234}}}};

TEST(TaskDefaults, FillOnlyTheFieldsNotGivenOnTheCommandLine) {
  const JobSpec plain = parse_cli({"--task", "cartpole"}, kCartPoleRow);
  EXPECT_EQ(plain.gamma, 0.9);
  EXPECT_EQ(plain.batch_steps, 1234);
  // Given, even with the global default's value: the user's value wins.
  const JobSpec given = parse_cli({"--task", "cartpole", "--gamma", "0.995"}, kCartPoleRow);
  EXPECT_EQ(given.gamma, 0.995);
  EXPECT_EQ(given.batch_steps, 1234);
  const JobSpec other_task = parse_cli({"--task", "hover"}, kCartPoleRow);
  EXPECT_EQ(other_task.gamma, JobSpec{}.gamma);
  EXPECT_EQ(other_task.batch_steps, JobSpec{}.batch_steps);
}

TEST(TaskDefaults, FillOnlyTheFieldsAbsentFromJson) {
  const JobSpec plain = job_spec_from_json({{"task", "cartpole"}}, kCartPoleRow);
  EXPECT_EQ(plain.gamma, 0.9);
  EXPECT_EQ(plain.batch_steps, 1234);
  const JobSpec given = job_spec_from_json({{"task", "cartpole"}, {"batch_steps", 5000}}, kCartPoleRow);
  EXPECT_EQ(given.gamma, 0.9);
  EXPECT_EQ(given.batch_steps, 5000);
  // A spec written out and read back (the daemon's job table) keeps its values.
  EXPECT_EQ(job_spec_from_json(to_json(given), kCartPoleRow).batch_steps, 5000);
}

TEST(TaskDefaults, ABadRowIsRefusedNamingItsField) {
  const TaskDefaults bad = {{"cartpole", {{"gamma", 7.0}}}}, unknown = {{"cartpole", {{"gama", 0.9}}}};
  try {
    job_spec_from_json({{"task", "cartpole"}}, bad);
    ADD_FAILURE();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field, "gamma");
  }
  try {
    job_spec_from_json({{"task", "cartpole"}}, unknown);
    ADD_FAILURE();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field, "gama");
  }
}

// --help keeps the global defaults and says that a task may override them.
TEST(TaskDefaults, HelpShowsTheGlobalDefaultAndTheOverrides) {
  CLI::App app;
  JobSpec spec;
  add_job_options(app, spec, kCartPoleRow);
  const std::string help = app.help();
  EXPECT_NE(help.find("0.995"), std::string::npos) << help;
  EXPECT_NE(help.find("a task may override"), std::string::npos) << help;
  EXPECT_NE(help.find("cartpole: --batch-steps 1234 --gamma 0.9"), std::string::npos) << help;
}

}  // namespace
}  // namespace quadcrl::workers
