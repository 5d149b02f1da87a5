#include "policy/io/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <string>
#include <string_view>
#include <system_error>

#include "core/process_identity.hpp"

namespace quadcrl::policy {

namespace {

[[noreturn]] void throw_errno(int error, const std::string& call, const std::filesystem::path& path) {
  throw std::system_error(error, std::generic_category(), call + " " + path.string());
}

void fsync_directory_of(const std::filesystem::path& path) {
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw_errno(errno, "open directory", dir);
  const int rc = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (rc != 0) throw_errno(error, "fsync directory", dir);
}

bool write_all(int fd, std::string_view data) {
  for (std::size_t done = 0; done < data.size();) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

std::filesystem::path temporary_sibling(const std::filesystem::path& path) {
  std::filesystem::path tmp = path;
  tmp += ".tmp." + std::to_string(::getpid());
  return tmp;
}

namespace {

// Removes the temporaries in `dir` whose names start with `stem` (empty: any) and end in
// ".tmp.<pid>" of a writer that is gone.
int remove_dead_writers_temporaries(const std::filesystem::path& dir, std::string_view stem) {
  int removed = 0;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(dir, error)) {
    const std::string name = entry.path().filename();
    const std::size_t marker = name.rfind(".tmp.");
    if (!name.starts_with(stem) || marker == std::string::npos || marker + 5 < stem.size()) continue;
    const std::string_view suffix = std::string_view(name).substr(marker + 5);
    pid_t pid = 0;
    const auto [end, parsed] = std::from_chars(suffix.data(), suffix.data() + suffix.size(), pid);
    if (parsed != std::errc() || end != suffix.data() + suffix.size() || pid <= 0) continue;  // no writer's name: not ours
    if (!pid_alive(pid) && std::filesystem::remove(entry.path(), error)) ++removed;
  }
  return removed;
}

}  // namespace

int remove_abandoned_temporaries(const std::filesystem::path& path) {
  const std::string prefix = temporary_sibling(path).filename().string();
  const std::string stem = prefix.substr(0, prefix.rfind('.') + 1);  // "<name>.tmp."
  return remove_dead_writers_temporaries(path.has_parent_path() ? path.parent_path() : ".", stem);
}

int remove_abandoned_temporaries_in(const std::filesystem::path& dir) { return remove_dead_writers_temporaries(dir, ""); }

void commit_file(const std::filesystem::path& from, const std::filesystem::path& to) {
  if (::rename(from.c_str(), to.c_str()) != 0) {
    const int error = errno;
    ::unlink(from.c_str());
    throw_errno(error, "rename to", to);
  }
  fsync_directory_of(to);
}

void remove_file_durably(const std::filesystem::path& path) {
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) throw_errno(errno, "unlink", path);
  fsync_directory_of(path);
}

void write_file_atomically(const std::filesystem::path& path, std::string_view content,
                           std::optional<faults::CrashPoint> midway) {
  const std::filesystem::path tmp = temporary_sibling(path);
  // O_NOFOLLOW: a symbolic link planted under the temporary's name is not written through.
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0) throw_errno(errno, "create", tmp);
  auto fail = [&](const char* call) {
    const int error = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    throw_errno(error, call, tmp);
  };
  // Two halves, so that a crash point between them leaves a torn temporary file behind.
  const std::size_t half = content.size() / 2;
  if (!write_all(fd, content.substr(0, half))) fail("write");
  if (midway) faults::crash_point(*midway);
  if (!write_all(fd, content.substr(half))) fail("write");
  if (::fsync(fd) != 0) fail("fsync");
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(tmp.c_str());
    throw_errno(error, "close", tmp);
  }
  commit_file(tmp, path);
}

}  // namespace quadcrl::policy
