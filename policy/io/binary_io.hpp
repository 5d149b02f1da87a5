// Little-endian binary files of quadcrl (checkpoints, SOIAM memories): a Writer that appends
// fields, a bounds-checked Reader that refuses truncated input and implausible sizes, and
// the CRC-32 every file ends with. Header-only.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <Eigen/Core>
#include <boost/crc.hpp>

#include "core/bad_file_error.hpp"

namespace quadcrl::policy {

inline std::uint32_t crc32(const char* data, std::size_t n) {
  boost::crc_32_type crc;
  crc.process_bytes(data, n);
  return crc.checksum();
}

inline constexpr std::uintmax_t kMaxBinaryFileBytes = std::uintmax_t{1} << 30;

// Reads a whole file and parses it; throws BadFileError "<kind> <path>: <problem>"
// when it is not a regular file of at most 1 GiB (a FIFO would block the reader, a device
// never end), cannot be opened, or `parse` throws.
template <class Parse>
auto load_binary_file(const std::filesystem::path& path, const std::string& kind, Parse parse) {
  std::error_code error;
  if (std::filesystem::exists(path, error) && !std::filesystem::is_regular_file(path, error))
    throw BadFileError(kind + " " + path.string() + ": not a regular file");
  if (const auto size = std::filesystem::file_size(path, error); !error && size > kMaxBinaryFileBytes)
    throw BadFileError(kind + " " + path.string() + ": larger than 1 GiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BadFileError(kind + " " + path.string() + ": cannot open (missing or unreadable)");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  try {
    return parse(bytes.str());
  } catch (const std::exception& e) {
    throw BadFileError(kind + " " + path.string() + ": " + e.what());
  }
}

class Writer {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void put_string(const std::string& s) {
    put(static_cast<std::uint32_t>(s.size()));
    out_.append(s);
  }
  void put_floats(const std::vector<float>& v) {
    put(static_cast<std::int64_t>(v.size()));
    out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
  }
  void put_doubles(const Eigen::VectorXd& v) {
    put(static_cast<std::int64_t>(v.size()));
    out_.append(reinterpret_cast<const char*>(v.data()), static_cast<std::size_t>(v.size()) * sizeof(double));
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

// Reads the first `end` bytes; throws std::runtime_error on truncation or a size above the
// given bound.
class Reader {
 public:
  Reader(const std::string& bytes, std::size_t end) : bytes_(bytes), end_(end) {}
  template <class T>
  T get() {
    T v;
    std::memcpy(&v, take(sizeof v), sizeof v);
    return v;
  }
  std::string get_string(std::uint32_t max_size) {
    const auto n = get<std::uint32_t>();
    if (n > max_size) throw std::runtime_error("a name is too long");
    return std::string(take(n), n);
  }
  std::vector<float> get_floats(std::int64_t max_count) {
    const std::int64_t n = get<std::int64_t>();
    if (n < 0 || n > max_count) throw std::runtime_error("implausible array size");
    std::vector<float> v(static_cast<std::size_t>(n));
    std::memcpy(v.data(), take(v.size() * sizeof(float)), v.size() * sizeof(float));
    return v;
  }
  Eigen::VectorXd get_doubles(std::int64_t max_count) {
    const std::int64_t n = get<std::int64_t>();
    if (n < 0 || n > max_count) throw std::runtime_error("implausible array size");
    Eigen::VectorXd v(n);
    std::memcpy(v.data(), take(static_cast<std::size_t>(n) * sizeof(double)), static_cast<std::size_t>(n) * sizeof(double));
    return v;
  }
  bool done() const { return at_ == end_; }

 private:
  const char* take(std::size_t n) {
    if (n > end_ - at_) throw std::runtime_error("truncated");
    const char* p = bytes_.data() + at_;
    at_ += n;
    return p;
  }
  const std::string& bytes_;
  std::size_t end_, at_ = 0;
};

// Every quadcrl binary file is framed alike: an 8-byte magic, a u32 format version, the body,
// and a CRC-32 of everything before it. check_header() verifies the magic and the version
// from the file's first bytes alone (what a daemon checks before it reads a whole file);
// check_frame() verifies the whole frame (a foreign file, another version, damage) and
// returns a Reader positioned at the body.
inline constexpr std::size_t kFrameHeaderBytes = 8 + sizeof(std::uint32_t);

// The CRC-32 every file ends with, checked on a file of `size` bytes read through
// `read(offset, std::span<char>)` (returning the bytes it read) into one buffer of at most
// 1 MiB: a file that passed its header check but is not whole is refused without being held
// in memory. Throws std::runtime_error.
template <class Read>
void check_crc_in_pieces(std::uintmax_t size, Read read) {
  constexpr std::uintmax_t kPiece = 1 << 20;
  std::uint32_t stored_crc;
  if (size < kFrameHeaderBytes + sizeof stored_crc) throw std::runtime_error("truncated");
  const std::uintmax_t body = size - sizeof stored_crc;
  std::vector<char> piece(static_cast<std::size_t>(std::min(kPiece, body)));
  boost::crc_32_type crc;
  for (std::uintmax_t at = 0; at < body; at += piece.size()) {
    const std::span<char> part(piece.data(), static_cast<std::size_t>(std::min<std::uintmax_t>(piece.size(), body - at)));
    if (read(at, part) != part.size()) throw std::runtime_error("truncated");
    crc.process_bytes(part.data(), part.size());
  }
  char tail[sizeof stored_crc];
  if (read(body, std::span<char>(tail, sizeof tail)) != sizeof tail) throw std::runtime_error("truncated");
  std::memcpy(&stored_crc, tail, sizeof stored_crc);
  if (crc.checksum() != stored_crc) throw std::runtime_error("damaged (CRC-32 mismatch)");
}

inline void check_header(std::string_view head, const char (&magic)[8], std::uint32_t version, const std::string& kind) {
  if (head.size() < kFrameHeaderBytes || std::memcmp(head.data(), magic, sizeof magic) != 0)
    throw std::runtime_error("not a " + kind + " (bad magic)");
  std::uint32_t stored_version;
  std::memcpy(&stored_version, head.data() + sizeof magic, sizeof stored_version);
  if (stored_version != version)
    throw std::runtime_error(kind + " format version " + std::to_string(stored_version) + ", this build reads version " +
                             std::to_string(version));
}

inline Reader check_frame(const std::string& bytes, const char (&magic)[8], std::uint32_t version, const std::string& kind) {
  check_header(bytes, magic, version, kind);
  std::uint32_t stored_crc;
  if (bytes.size() < kFrameHeaderBytes + sizeof stored_crc) throw std::runtime_error("truncated");
  const std::size_t body = bytes.size() - sizeof stored_crc;
  std::memcpy(&stored_crc, bytes.data() + body, sizeof stored_crc);
  if (crc32(bytes.data(), body) != stored_crc) throw std::runtime_error("damaged (CRC-32 mismatch)");
  Reader r(bytes, body);
  for (std::size_t k = 0; k < sizeof magic + sizeof version; ++k) r.get<char>();
  return r;
}

}  // namespace quadcrl::policy
