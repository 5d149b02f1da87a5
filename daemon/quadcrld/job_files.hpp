// Reading a job's folder as quadcrld does: the folder is the job owner's, so no symbolic link
// is followed, no FIFO blocks the loop, and only a regular file is read — its end, bounded.
// Thread-safe (no state); errors read as "nothing there".
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "daemon/common/credentials.hpp"

namespace quadcrl::daemon {

// The file, or an invalid descriptor.
OwnedFd open_job_file(const std::filesystem::path& path);
// The last `rows` lines of a CSV file (at most 4 MiB of it), header excluded.
std::vector<std::string> last_lines(const std::filesystem::path& path, int rows);
// Whether the job process in `dir` ended its last run finished (not stopped, not failed): the
// last line it writes to its log says so (daemon/quadcrld/job_process.cpp).
bool finished_by_its_log(const std::filesystem::path& dir);
// The comma-separated numbers of a CSV line (a field that is no number reads as 0).
std::vector<double> csv_numbers(const std::string& line);

}  // namespace quadcrl::daemon
