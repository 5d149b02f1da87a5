// The data rows of a CSV file the training writes (metrics.csv, eval.csv): its lines but the
// header; 0 while it does not exist.
#pragma once

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

namespace quadcrl::testing {

inline int csv_rows(const std::filesystem::path& path) {
  std::ifstream csv(path);
  int lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  return std::max(lines - 1, 0);
}

}  // namespace quadcrl::testing
