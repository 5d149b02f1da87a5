// MPI_Allreduce latency for the vectors a multi-host sync update reduces: a few scalars
// (line-search trials, loss values), the moments of the advantages and of the observation
// normaliser, and θ- and φ-sized vectors of the hover task's MLP and LSTM networks (the
// gradient, every Fisher-vector product, every value-fit evaluation). Run under mpirun:
//   mpirun -np 2 --oversubscribe --mca btl self,tcp build/release/test/bench/bench_allreduce
// Rank 0 prints one JSON object per size: the median over `--repetitions` of the slowest
// rank's mean time per MPI_Allreduce (double sum, in place, as policy::Reducer::sum takes
// them) of back-to-back calls.
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "policy/networks/gaussian_policy.hpp"

namespace {

struct Size {
  std::string what;
  int values;  // doubles
};

std::vector<Size> sizes_to_measure() {
  const auto theta = [](const quadcrl::policy::PolicySpec& spec) {
    return static_cast<int>(quadcrl::policy::GaussianPolicy<float>(spec).parameter_count());
  };
  return {{"scalar", 1},
          {"moments (8-D observation)", 2 * 8 + 1},
          {"1 Ki doubles", 1024},
          {"theta, MLP policy (hover)", theta(quadcrl::policy::mlp_policy(8, 2))},
          {"16 Ki doubles", 16384},
          {"theta, LSTM policy (hover)", theta(quadcrl::policy::thesis_policy(8, 2))},
          {"1 Mi doubles", 1 << 20}};
}

// The slowest rank's mean seconds per call over `iterations` calls.
double time_allreduce(std::vector<double>& buffer, int iterations) {
  MPI_Barrier(MPI_COMM_WORLD);
  const double start = MPI_Wtime();
  for (int i = 0; i < iterations; ++i)
    MPI_Allreduce(MPI_IN_PLACE, buffer.data(), static_cast<int>(buffer.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  double mean = (MPI_Wtime() - start) / iterations;
  MPI_Allreduce(MPI_IN_PLACE, &mean, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  return mean;
}

int positive_option(int argc, char** argv, const std::string& name, int fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (argv[i] == name) {
      const int value = std::atoi(argv[i + 1]);
      if (value > 0) return value;
      std::fprintf(stderr, "bench_allreduce: %s must be a positive integer, not '%s'\n", name.c_str(), argv[i + 1]);
      MPI_Abort(MPI_COMM_WORLD, 2);
    }
  return fallback;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const int repetitions = positive_option(argc, argv, "--repetitions", 7);
  const int target_bytes = positive_option(argc, argv, "--bytes-per-repetition", 64 << 20);
  for (const Size& size : sizes_to_measure()) {
    std::vector<double> buffer(size.values, 1.0);
    const int bytes = size.values * static_cast<int>(sizeof(double));
    // Small messages: enough calls that a repetition lasts well beyond the clock's grain.
    const int iterations = std::clamp(target_bytes / bytes, 10, 2000);
    time_allreduce(buffer, std::min(iterations, 10));  // warm-up: connections, buffers
    std::vector<double> times;
    for (int r = 0; r < repetitions; ++r) times.push_back(time_allreduce(buffer, iterations));
    std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
    if (rank == 0)
      std::printf("{\"ranks\": %d, \"what\": \"%s\", \"values\": %d, \"bytes\": %d, \"iterations\": %d, \"median_us\": %.2f}\n",
                  ranks, size.what.c_str(), size.values, bytes, iterations, times[times.size() / 2] * 1e6);
  }
  MPI_Finalize();
  return 0;
}
