// One table of fields, four uses (integers are int or std::int64_t): a spec (EnvCliOptions, JobSpec) lists its fields once in a
// visit_fields() template — name, member, range, help — and these visitors turn that list
// into command-line options (CLI11), JSON (nlohmann-json), a strict JSON reader for the
// control protocol, and a range check. Field "batch_steps" is option --batch-steps.
//
// The reader refuses, naming the field: a wrong type (2.5 for an integer, "1" for a number),
// a value out of range (NaN and ±inf included), a string not among the choices, an array of
// the wrong length, a path that is not absolute or has a ".." part, a host list entry that is
// not `name[:workers]` (workers/jobs/hosts.hpp), and any unknown field.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "workers/jobs/field_error.hpp"

namespace quadcrl::workers {

// A field that fails validation; `field` names it. An std::invalid_argument (exit code 2).
std::string option_name(const std::string& field);  // "batch_steps" → "--batch-steps"

inline constexpr std::size_t kMaxHosts = 256;  // entries of a host list (MPI ranks)
// Throws FieldError(field, …) unless `entry` is "NAME" or "NAME:WORKERS": a host name of at
// most 253 letters, digits, '.', '-' and '_' that starts with a letter or a digit (so that
// mpirun never takes it for an option), and WORKERS in [1, 256].
void check_host_entry(const char* field, const std::string& entry);
// Whether `host` is such a host name (without ":WORKERS"); kNotAHostName says what one is.
bool is_host_name(std::string_view host);
inline constexpr const char* kNotAHostName =
    "not a host name (letters, digits, '.', '-', '_'; starting with a letter or a digit)";
std::string join_choices(const std::vector<std::string>& choices);  // "a | b | c"

// Registers every field as an option of a CLI11 command.
class CliFields {
 public:
  explicit CliFields(CLI::App& command) : command_(command) {}
  template <class T>
  void integer(const char* name, T& field, T lo, T hi, const char* help) {
    command_.add_option(option_name(name), field, help)->capture_default_str()->check(CLI::Range(lo, hi));
  }
  void number(const char* name, double& field, double lo, double hi, const char* help);
  void numbers(const char* name, std::vector<double>& field, int count, double lo, double hi, const char* help);
  void choice(const char* name, std::string& field, const std::vector<std::string>& choices, const char* help);
  void path(const char* name, std::string& field, const char* help);
  void hosts(const char* name, std::vector<std::string>& field, const char* help);

 private:
  CLI::App& command_;
};

// Writes every field into a JSON object (empty arrays and paths are left out).
class JsonWriter {
 public:
  explicit JsonWriter(nlohmann::json& out) : out_(out) {}
  template <class T>
  void integer(const char* name, const T& field, T, T, const char*) {
    out_[name] = field;
  }
  void number(const char* name, const double& field, double, double, const char*) { out_[name] = field; }
  void numbers(const char* name, const std::vector<double>& field, int, double, double, const char*);
  void choice(const char* name, const std::string& field, const std::vector<std::string>&, const char*) { out_[name] = field; }
  void path(const char* name, const std::string& field, const char*);
  void hosts(const char* name, const std::vector<std::string>& field, const char*);

 private:
  nlohmann::json& out_;
};

// Reads the fields present in a JSON object, strictly; finish() refuses unknown fields.
class JsonReader {
 public:
  explicit JsonReader(const nlohmann::json& object);
  template <class T>
  void integer(const char* name, T& field, T lo, T hi, const char*) {
    const nlohmann::json* v = take(name);
    if (!v) return;
    if (!v->is_number_integer()) throw FieldError(name, "must be an integer");
    // Through int64, so that no huge value wraps before the range check.
    std::int64_t x = 0;
    if (v->is_number_unsigned()) {
      const auto u = v->get<std::uint64_t>();
      x = u > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()) ? std::numeric_limits<std::int64_t>::max()
                                                                                   : static_cast<std::int64_t>(u);
    } else {
      x = v->get<std::int64_t>();
    }
    if (x < static_cast<std::int64_t>(lo) || x > static_cast<std::int64_t>(hi))
      throw FieldError(name, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    field = static_cast<T>(x);
  }
  void number(const char* name, double& field, double lo, double hi, const char*);
  void numbers(const char* name, std::vector<double>& field, int count, double lo, double hi, const char*);
  void choice(const char* name, std::string& field, const std::vector<std::string>& choices, const char*);
  void path(const char* name, std::string& field, const char*);
  void hosts(const char* name, std::vector<std::string>& field, const char*);
  void finish() const;

 private:
  const nlohmann::json* take(const char* name);
  const nlohmann::json& object_;
  std::set<std::string> taken_;
};

// Checks every field against its range (for specs built in code).
class RangeCheck {
 public:
  template <class T>
  void integer(const char* name, const T& field, T lo, T hi, const char*) {
    if (field < lo || field > hi) throw FieldError(name, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  void number(const char* name, const double& field, double lo, double hi, const char*);
  void numbers(const char* name, const std::vector<double>& field, int count, double lo, double hi, const char*);
  void choice(const char* name, const std::string& field, const std::vector<std::string>& choices, const char*);
  void path(const char* name, const std::string& field, const char*);
  void hosts(const char* name, const std::vector<std::string>& field, const char*);
};

}  // namespace quadcrl::workers
