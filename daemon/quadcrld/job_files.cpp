#include "daemon/quadcrld/job_files.hpp"

#include <fcntl.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdlib>
#include <sstream>

namespace quadcrl::daemon {

namespace {

// The last `max_bytes` of a job's file; empty if it cannot be read.
std::string tail_of(const std::filesystem::path& p, std::uintmax_t max_bytes) {
  const OwnedFd file = open_job_file(p);
  if (file.get() < 0) return "";
  const std::uintmax_t size = file_size(file);
  const std::uintmax_t start = size - std::min(size, max_bytes);
  return read_at(file, start, static_cast<std::size_t>(size - start));
}

// The last line of a job's text file (from its last 4 KiB); empty if there is none.
std::string last_line(const std::filesystem::path& p) {
  std::string tail = tail_of(p, 4096);
  while (!tail.empty() && tail.back() == '\n') tail.pop_back();
  return tail.substr(tail.rfind('\n') + 1);  // npos + 1: all of it
}

}  // namespace

OwnedFd open_job_file(const std::filesystem::path& p) {
  OwnedFd file(::open(p.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_NOCTTY | O_CLOEXEC));
  struct stat st {};
  if (file.get() >= 0 && (::fstat(file.get(), &st) != 0 || !S_ISREG(st.st_mode))) return OwnedFd();
  return file;
}

std::vector<std::string> last_lines(const std::filesystem::path& p, int rows) {
  std::istringstream in(tail_of(p, std::min(4 << 20, (rows + 2) * 256)));
  std::vector<std::string> lines;
  std::string line;
  std::getline(in, line);  // the header, or a partial line
  while (std::getline(in, line))
    if (!line.empty()) lines.push_back(line);
  if (lines.size() > static_cast<std::size_t>(rows)) lines.erase(lines.begin(), lines.end() - rows);
  return lines;
}

std::vector<double> csv_numbers(const std::string& line) {
  std::vector<double> out;
  std::istringstream s(line);
  for (std::string field; std::getline(s, field, ',');) out.push_back(std::strtod(field.c_str(), nullptr));
  return out;
}

bool finished_by_its_log(const std::filesystem::path& dir) { return last_line(dir / "log").starts_with("finished after "); }

}  // namespace quadcrl::daemon
