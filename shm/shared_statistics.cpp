// The parameter store's shared statistics (ParameterStore::with_statistics): two copies
// behind a robust process-shared mutex, the scratch one committed by one index store.
#include <pthread.h>

#include <algorithm>
#include <cerrno>
#include <system_error>

#include "faults/crash_point.hpp"
#include "shm/parameter_store.hpp"
#include "shm/segment.hpp"

namespace quadcrl::shm {

using namespace segment;

void segment::init_statistics(Statistics& statistics, const std::string& segment_name) {
  pthread_mutexattr_t attributes;
  int rc = ::pthread_mutexattr_init(&attributes);
  if (rc == 0) rc = ::pthread_mutexattr_setpshared(&attributes, PTHREAD_PROCESS_SHARED);
  if (rc == 0) rc = ::pthread_mutexattr_setrobust(&attributes, PTHREAD_MUTEX_ROBUST);
  if (rc == 0) rc = ::pthread_mutex_init(&statistics.mutex, &attributes);
  ::pthread_mutexattr_destroy(&attributes);
  if (rc != 0) throw std::system_error(rc, std::generic_category(), "statistics mutex of " + segment_name);
}

ParameterStore::StatisticsView ParameterStore::statistics_copy(int which) {
  char* statistics = mapping_->base() + offsets_of(layout_).statistics;
  double* first = reinterpret_cast<double*>(statistics + align_up(sizeof(Statistics))) + which * statistics_copy_doubles(layout_);
  const auto d = static_cast<std::size_t>(layout_.statistics_size);
  return {first, {first + 1, d}, {first + 1 + d, d}};
}

ParameterStore::StatisticsView ParameterStore::lock_statistics() {
  auto& statistics = *reinterpret_cast<Statistics*>(mapping_->base() + offsets_of(layout_).statistics);
  const int rc = ::pthread_mutex_lock(&statistics.mutex);
  // EOWNERDEAD: the holder died; what it left half-merged is in the scratch copy, which is
  // about to be overwritten, and the committed copy is whole.
  if (rc == EOWNERDEAD)
    ::pthread_mutex_consistent(&statistics.mutex);
  else if (rc != 0)
    throw std::system_error(rc, std::generic_category(), "lock the statistics of " + segment_name(job_id_));
  const StatisticsView committed = statistics_copy(statistics.committed), scratch = statistics_copy(1 - statistics.committed);
  std::copy_n(committed.count, statistics_copy_doubles(layout_), scratch.count);
  return scratch;
}

void ParameterStore::unlock_statistics(bool commit) {
  auto& statistics = *reinterpret_cast<Statistics*>(mapping_->base() + offsets_of(layout_).statistics);
  if (commit) {
    faults::crash_point(faults::CrashPoint::kStatisticsLock);
    statistics.committed = 1 - statistics.committed;
  }
  ::pthread_mutex_unlock(&statistics.mutex);
}

}  // namespace quadcrl::shm
