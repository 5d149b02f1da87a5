// Reading the project's own CSV files (waypoints, demonstrations, gain lists): comma-
// separated fields without quoting, a fixed header line, errors that name file and line.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace quadcrl::sim {

std::vector<std::string> split_fields(const std::string& line);

// The whole of `text` as a finite number; throws std::invalid_argument naming `name` otherwise.
double parse_finite(const std::string& text, const std::string& name);

// Calls `row` for every non-empty line after the header (lines may end "\r\n"). Throws std::runtime_error: the
// file cannot be read; its first line is not `header` ("<path> is not <what> …"); `row`
// threw std::invalid_argument ("<path>:<line>: <its message>").
void read_csv_rows(const std::filesystem::path& path, const std::string& header, const std::string& what,
                   const std::function<void(const std::string&)>& row);

}  // namespace quadcrl::sim
