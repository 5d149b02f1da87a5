// Crash points: named places where a process can be made to die mid-operation, so that tests
// and scripts/fault-soak hit the exact window a promise is about (a sequence left odd, a
// checkpoint half written) instead of relying on lucky timing.
//
//   QUADCRL_CRASH_AT=<point>[:n]   the process dies (SIGKILL, as kill -9) on its n-th pass
//                                  through <point> (default 1);
//   QUADCRL_CRASH_ONCE=<file>      only the first process to get there dies: it creates
//                                  <file> first, and a process that finds it goes on (so a
//                                  respawned worker that inherited the variable survives).
//   QUADCRL_STALL_AT=<point>:<ms>[,<point>:<ms>…]
//                                  every pass through each <point> sleeps <ms> milliseconds
//                                  first (a slow disk, a hung file system), so that a test
//                                  holds the window open instead of hoping it stays open.
//
// Without either variable a pass costs two relaxed loads. The variables are read once per
// process, at the first pass through any point.
#pragma once

#include <array>
#include <optional>
#include <string_view>

namespace quadcrl::faults {

enum class CrashPoint {
  kSyncPublish,       // the sync leader, between the two sequence bumps of its publish
  kStatisticsLock,    // a worker, holding the statistics lock
  kParameterAdd,      // an async worker, after adding Δθ/Δφ, before bumping the counters
  kMetricsRingWrite,  // a worker, half-way through writing a metrics record into the ring
  kCheckpointWrite,   // the job runner, with half of the checkpoint's temporary file written
  kCheckpointRotate,  // the job runner, between the steps of rotating checkpoint.1
  kJobTableSave,      // quadcrld, with half of a job record's temporary file written
  kMemorySave,        // soiamd, with half of a memory file's temporary file written
  kMpiExchange,       // a rank's job runner, about to exchange its host's sum or change with the other ranks
  kSubmitCheck,       // quadcrld's vetting thread, about to open a file a submit names, as the client
};

struct CrashPointName {
  CrashPoint point;
  std::string_view name;
};

// Every point and its name in QUADCRL_CRASH_AT; the crash-point test covers each of them.
inline constexpr std::array<CrashPointName, 10> kCrashPoints = {{
    {CrashPoint::kSyncPublish, "sync-publish"},
    {CrashPoint::kStatisticsLock, "statistics-lock"},
    {CrashPoint::kParameterAdd, "parameter-add"},
    {CrashPoint::kMetricsRingWrite, "metrics-ring-write"},
    {CrashPoint::kCheckpointWrite, "checkpoint-write"},
    {CrashPoint::kCheckpointRotate, "checkpoint-rotate"},
    {CrashPoint::kJobTableSave, "job-table-save"},
    {CrashPoint::kMemorySave, "memory-save"},
    {CrashPoint::kMpiExchange, "mpi-exchange"},
    {CrashPoint::kSubmitCheck, "submit-check"},
}};

std::string_view crash_point_name(CrashPoint point);
std::optional<CrashPoint> crash_point_named(std::string_view name);

// Sleeps here if QUADCRL_STALL_AT asks for it, then dies here if QUADCRL_CRASH_AT does;
// otherwise returns at once. Async-signal-safe and fork-safe once the variables have been
// read (the pass counts are per process).
void crash_point(CrashPoint point);

}  // namespace quadcrl::faults
