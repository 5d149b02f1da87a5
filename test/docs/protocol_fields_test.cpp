// docs/protocol.md's job-spec table against the field table (workers/jobs/job_spec.hpp): the
// same fields in the same order, each once, each with the default a JobSpec{} has.
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/daemon/process_helpers.hpp"
#include "workers/jobs/job_spec.hpp"

namespace {

// The names visit_job_fields lists, in order.
struct FieldNames {
  std::vector<std::string> names;
  template <class T>
  void integer(const char* name, T&, T, T, const char*) {
    names.push_back(name);
  }
  void number(const char* name, double&, double, double, const char*) { names.push_back(name); }
  void numbers(const char* name, std::vector<double>&, int, double, double, const char*) { names.push_back(name); }
  void choice(const char* name, std::string&, const std::vector<std::string>&, const char*) { names.push_back(name); }
  void path(const char* name, std::string&, const char*) { names.push_back(name); }
  void hosts(const char* name, std::vector<std::string>&, const char*) { names.push_back(name); }
};

struct DocField {
  std::string name, default_text;
};

std::string trimmed(const std::string& s) {
  const std::size_t first = s.find_first_not_of(' '), last = s.find_last_not_of(' ');
  return first == std::string::npos ? "" : s.substr(first, last - first + 1);
}

// A Markdown table row's cells ("\|" is a pipe inside a cell).
std::vector<std::string> cells(const std::string& row) {
  std::vector<std::string> out;
  std::string cell;
  for (std::size_t i = 1; i < row.size(); ++i) {
    if (row[i] == '|' && row[i - 1] != '\\') {
      out.push_back(trimmed(cell));
      cell.clear();
    } else {
      cell += row[i];
    }
  }
  return out;
}

// "a, b" → {"a", "b"} (", " separates; "1,000" stays whole).
std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  for (std::size_t start = 0;;) {
    const std::size_t comma = text.find(", ", start);
    out.push_back(text.substr(start, comma - start));
    if (comma == std::string::npos) return out;
    start = comma + 2;
  }
}

std::string without(std::string text, char c) {
  std::erase(text, c);
  return text;
}

// The rows of the table under "### Job spec": one entry per field ("`a`, `b`" rows list two).
std::vector<DocField> documented_fields() {
  std::istringstream in(quadcrl::test::file_text(std::string(QUADCRL_SOURCE_DIR) + "/docs/protocol.md"));
  std::vector<DocField> fields;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("#")) inside = line == "### Job spec";
    if (!inside || !line.starts_with("| `")) continue;
    const std::vector<std::string> row = cells(line);
    const std::vector<std::string> names = split_list(row.at(0)), defaults = split_list(row.at(2));
    for (std::size_t i = 0; i < names.size(); ++i)
      fields.push_back({without(names[i], '`'), without(defaults.size() == names.size() ? defaults[i] : row.at(2), '`')});
  }
  return fields;
}

// Whether the table's default text says what a JobSpec{} holds (absent: an empty list or path).
bool same_default(const nlohmann::json& defaults, const DocField& field) {
  const auto value = defaults.find(field.name);
  if (value == defaults.end()) return field.default_text == "none" || field.default_text == "the task's own";
  if (value->is_string()) return field.default_text == value->get<std::string>();
  char* end = nullptr;
  const std::string number = without(field.default_text, ',');
  const double documented = std::strtod(number.c_str(), &end);
  return !number.empty() && *end == '\0' && documented == value->get<double>();
}

TEST(ProtocolDoc, ListsEveryJobSpecFieldOnceInTheTableOrder) {
  quadcrl::workers::JobSpec spec;
  FieldNames visited;
  quadcrl::workers::visit_job_fields(spec, visited);
  std::vector<std::string> documented;
  for (const DocField& f : documented_fields()) documented.push_back(f.name);
  EXPECT_EQ(documented, visited.names);
}

TEST(ProtocolDoc, GivesEveryJobSpecFieldItsDefault) {
  const nlohmann::json defaults = quadcrl::workers::to_json(quadcrl::workers::JobSpec{});
  const std::vector<DocField> fields = documented_fields();
  ASSERT_FALSE(fields.empty());
  for (const DocField& f : fields)
    EXPECT_TRUE(same_default(defaults, f)) << f.name << ": protocol.md says " << f.default_text << ", JobSpec{} has "
                                           << defaults.value(f.name, nlohmann::json()).dump();
}

}  // namespace
