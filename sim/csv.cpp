#include "sim/csv.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/bad_file_error.hpp"

namespace quadcrl::sim {

namespace {

// A line without its end: "\n" or, in a file written on Windows, "\r\n".
bool read_line(std::istream& in, std::string& line) {
  if (!std::getline(in, line)) return false;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

}  // namespace

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::istringstream in(line);
  for (std::string field; std::getline(in, field, ',');) fields.push_back(field);
  return fields;
}

double parse_finite(const std::string& text, const std::string& name) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v))
    throw std::invalid_argument(name + " '" + text + "' is not a finite number");
  return v;
}

void read_csv_rows(const std::filesystem::path& path, const std::string& header, const std::string& what,
                   const std::function<void(const std::string&)>& row) {
  std::ifstream in(path);
  if (!in) throw BadFileError("cannot read " + what + " " + path.string());
  std::string line;
  if (!read_line(in, line) || line != header)
    throw BadFileError(path.string() + " is not " + what + " (its first line must be '" + header + "')");
  for (int number = 2; read_line(in, line); ++number) {
    if (line.empty()) continue;
    try {
      row(line);
    } catch (const std::invalid_argument& e) {
      throw BadFileError(path.string() + ":" + std::to_string(number) + ": " + e.what());
    }
  }
}

}  // namespace quadcrl::sim
