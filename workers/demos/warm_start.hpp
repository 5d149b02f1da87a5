// A warm start from demonstrations (thesis §5.5.2's outlook): the TRPO policy and value
// network initialised from a pilot's demonstrations, then refined by TRPO.
//
// The source is a demonstration CSV (`quadcrl demo record`, demonstration.hpp) or a SOIAM
// memory file (`.soim`): a memory is flown by recall (SoiamController, on the AR.Drone hover
// task, XY episodes from random starts) and what it flies is its demonstration — recall gives
// the labels.
//
// Demonstrations record the position error and the AR.Drone command; the hover task the
// policy learns observes 8 values and takes the accelerations [ẍ, ÿ]. Both are mapped:
//  - observation: x, y from the demonstration; ẋ, ẏ by central differences of those
//    positions; roll, pitch and their rates from a replay of the recorded commands through
//    the same flight controller and physics (the attitude follows the commands and hardly
//    depends on where the quadcopter is), without disturbances;
//  - action: the acceleration whose attitude set-point is the command's (interface (a) tilts
//    to pitch = atan(−ẍ/g), roll = atan(ÿ cos pitch / g); interface (b) to the command times
//    12°), in the task's normalised units: the pilot's ±1 is ±0.79 of the task's ±2.63 m/s².
// Only XY episodes are used (a Z episode's horizontal commands are not flown to the target).
// The heading is taken as held (the pilot's yaw-rate commands keep it, interface (a) holds it).
//
// Then: the observation normaliser is initialised from the demonstrations' observations (when
// the run normalises; a job's warm start by default does not, workers/jobs/training_job.cpp
// says why), the policy's mean is cloned on them (policy/behaviour_cloning.hpp; σ
// stays the fresh policy's), and the value network is fitted as in an update (L-BFGS, the
// run's value_iterations) to the demonstrations' discounted hover returns (each episode's last
// reward taken as going on: the pilot ends hovering at the target).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "policy/behaviour_cloning.hpp"
#include "policy/checkpoint.hpp"
#include "policy/networks/value_function.hpp"
#include "workers/demos/demonstration.hpp"
#include "workers/training/serial_trainer.hpp"

namespace quadcrl::workers {

// One demonstration episode as the hover task's transitions, a column per control step.
struct DemoTransitions {
  Eigen::MatrixXd observations;  // 8 × T, raw (unnormalised)
  Eigen::MatrixXd actions;       // 2 × T, normalised units
  std::vector<double> rewards;   // T: the hover task's reward of each step
};

// Seconds of recall flight that make a SOIAM memory's demonstration (30 XY episodes of 10 s).
inline constexpr double kMemoryFlightSeconds = 300.0;

struct LoadedDemonstrations {
  std::vector<DemoEpisode> episodes;
  bool recalled = false;  // flown by a memory's recall (not recorded)
};

// The demonstration episodes in `path`: a CSV, or a memory file (told by its magic) flown for
// kMemoryFlightSeconds from starts seeded by `seed`. Throws std::runtime_error naming the path.
LoadedDemonstrations load_warm_start_episodes(const std::filesystem::path& path, std::uint64_t seed);

// The XY episodes (at least 3 samples each) mapped onto the hover task of `env`.
std::vector<DemoTransitions> hover_transitions(const std::vector<DemoEpisode>& episodes, const sim::EnvOptions& env);

// Packs transitions for the policy and the value network, observations normalised by
// `normalizer`; the value targets are discounted returns of the rewards × reward_scale.
policy::DemonstrationBatch cloning_batch(std::span<const DemoTransitions> demos, const policy::ObservationNormalizer& normalizer);
policy::ValueBatch value_batch(const policy::DemonstrationBatch& cloning, std::span<const DemoTransitions> demos, double gamma,
                               double reward_scale);

// What a warm start did, for the job's log.
struct WarmStartReport {
  int episodes = 0;
  std::int64_t samples = 0;
  std::int64_t flown_steps = 0;  // a memory's recall flights (env steps of the AR.Drone task)
  policy::CloningStats cloning;
  policy::ValueFitStats value;
  double seconds = 0.0;
  std::string summary() const;
};

// The fresh run of `config` (its θ and φ initialised from its seed as SerialTrainer does)
// warm-started from `path`: a checkpoint with no updates to resume from, whose wall_s is the
// time the warm start took (and env_steps a memory's recall flights). Throws
// std::invalid_argument naming the path when the task is not the hover task or the file is
// missing, of another format or damaged.
policy::Checkpoint warm_start_checkpoint(const TrainerConfig& config, const std::filesystem::path& path,
                                         WarmStartReport* report = nullptr);

// What a daemon can check from a file's first bytes before a job reads it all: a memory
// file's magic and version or the demonstration CSV's header, and a hover task. Throws
// std::runtime_error.
void check_warm_start_head(const std::string& head, const std::string& task);

}  // namespace quadcrl::workers
