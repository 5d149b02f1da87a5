#include "workers/jobs/spec_fields.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <filesystem>

namespace quadcrl::workers {

namespace {

constexpr std::size_t kMaxPathLength = 4096;

std::string range_text(double lo, double hi) {
  std::ostringstream s;
  s << "must be a number in [" << lo << ", " << hi << "]";
  return s.str();
}

void check_number(const char* name, double v, double lo, double hi) {
  if (!(std::isfinite(v) && v >= lo && v <= hi)) throw FieldError(name, range_text(lo, hi));
}

void check_path(const char* name, const std::string& v);

// A choice "prefix:PATH" accepts the prefix followed by an absolute path (plugin:/lib.so).
void check_choice(const char* name, const std::string& v, const std::vector<std::string>& choices) {
  for (const std::string& c : choices) {
    if (v == c) return;
    if (c.ends_with(":PATH") && v.starts_with(c.substr(0, c.size() - 4)) && v.size() > c.size() - 4)
      return check_path(name, v.substr(c.size() - 4));
  }
  throw FieldError(name, "'" + v.substr(0, 64) + "' is not one of " + join_choices(choices));
}

void check_path(const char* name, const std::string& v) {
  if (v.empty()) return;
  if (v.size() > kMaxPathLength || v.find('\0') != std::string::npos)
    throw FieldError(name, "must be a path of at most 4096 characters");
  const std::filesystem::path p(v);
  if (!p.is_absolute()) throw FieldError(name, "must be an absolute path");
  for (const auto& part : p)
    if (part == "..") throw FieldError(name, "must not contain '..'");
}

void check_hosts(const char* name, const std::vector<std::string>& hosts) {
  if (hosts.size() > kMaxHosts) throw FieldError(name, "must name at most " + std::to_string(kMaxHosts) + " hosts");
  for (const std::string& h : hosts) check_host_entry(name, h);
}

bool host_name_character(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_'; }

}  // namespace

bool is_host_name(std::string_view host) {
  return !host.empty() && host.size() <= 253 && std::isalnum(static_cast<unsigned char>(host[0])) &&
         std::all_of(host.begin(), host.end(), host_name_character);
}

void check_host_entry(const char* field, const std::string& entry) {
  const std::string shown = "'" + entry.substr(0, 64) + "'";
  const std::size_t colon = entry.find(':');
  if (!is_host_name(std::string_view(entry).substr(0, colon))) throw FieldError(field, shown + " is " + kNotAHostName);
  if (colon == std::string::npos) return;
  const std::string workers = entry.substr(colon + 1);
  int n = 0;
  const auto [end, error] = std::from_chars(workers.data(), workers.data() + workers.size(), n);
  if (workers.empty() || error != std::errc() || end != workers.data() + workers.size() || n < 1 || n > 256)
    throw FieldError(field, shown + ": the workers after ':' must be an integer in [1, 256]");
}

std::string option_name(const std::string& field) {
  std::string out = "--" + field;
  std::replace(out.begin(), out.end(), '_', '-');
  return out;
}

std::string join_choices(const std::vector<std::string>& choices) {
  std::string out;
  for (const std::string& c : choices) out += (out.empty() ? "" : " | ") + c;
  return out;
}

void CliFields::number(const char* name, double& field, double lo, double hi, const char* help) {
  command_.add_option(option_name(name), field, help)->capture_default_str()->check(CLI::Range(lo, hi));
}

void CliFields::numbers(const char* name, std::vector<double>& field, int count, double lo, double hi, const char* help) {
  command_.add_option(option_name(name), field, help)->delimiter(',')->expected(count)->check(CLI::Range(lo, hi));
}

void CliFields::choice(const char* name, std::string& field, const std::vector<std::string>& choices, const char* help) {
  command_.add_option(option_name(name), field, std::string(help) + ": " + join_choices(choices))
      ->capture_default_str()
      ->check(CLI::Validator(
          [name, choices](std::string& v) {
            try {
              check_choice(name, v, choices);
              return std::string();
            } catch (const FieldError& e) {
              return std::string(e.what()).substr(e.field.size() + 2);  // CLI11 names the option itself
            }
          },
          "", "choice"));
}

void CliFields::path(const char* name, std::string& field, const char* help) {
  command_.add_option(option_name(name), field, help);
}

void CliFields::hosts(const char* name, std::vector<std::string>& field, const char* help) {
  command_.add_option(option_name(name), field, help)
      ->delimiter(',')
      ->check(CLI::Validator(
          [name](std::string& v) {
            try {
              check_host_entry(name, v);
              return std::string();
            } catch (const FieldError& e) {
              return e.problem;
            }
          },
          "HOST[:WORKERS]", "host"));
}

void JsonWriter::numbers(const char* name, const std::vector<double>& field, int, double, double, const char*) {
  if (!field.empty()) out_[name] = field;
}

void JsonWriter::path(const char* name, const std::string& field, const char*) {
  if (!field.empty()) out_[name] = field;
}

void JsonWriter::hosts(const char* name, const std::vector<std::string>& field, const char*) {
  if (!field.empty()) out_[name] = field;
}

JsonReader::JsonReader(const nlohmann::json& object) : object_(object) {
  if (!object.is_object()) throw FieldError("spec", "must be a JSON object");
}

const nlohmann::json* JsonReader::take(const char* name) {
  taken_.insert(name);
  const auto it = object_.find(name);
  return it == object_.end() ? nullptr : &*it;
}

void JsonReader::number(const char* name, double& field, double lo, double hi, const char*) {
  const nlohmann::json* v = take(name);
  if (!v) return;
  if (!v->is_number()) throw FieldError(name, range_text(lo, hi));
  check_number(name, v->get<double>(), lo, hi);
  field = v->get<double>();
}

void JsonReader::numbers(const char* name, std::vector<double>& field, int count, double lo, double hi, const char*) {
  const nlohmann::json* v = take(name);
  if (!v) return;
  if (!v->is_array() || v->size() != static_cast<std::size_t>(count))
    throw FieldError(name, "must be an array of " + std::to_string(count) + " numbers");
  std::vector<double> values;
  for (const nlohmann::json& x : *v) {
    if (!x.is_number()) throw FieldError(name, "must be an array of " + std::to_string(count) + " numbers");
    check_number(name, x.get<double>(), lo, hi);
    values.push_back(x.get<double>());
  }
  field = std::move(values);
}

void JsonReader::choice(const char* name, std::string& field, const std::vector<std::string>& choices, const char*) {
  const nlohmann::json* v = take(name);
  if (!v) return;
  if (!v->is_string()) throw FieldError(name, "must be a string, one of " + join_choices(choices));
  check_choice(name, v->get<std::string>(), choices);
  field = v->get<std::string>();
}

void JsonReader::path(const char* name, std::string& field, const char*) {
  const nlohmann::json* v = take(name);
  if (!v) return;
  if (!v->is_string()) throw FieldError(name, "must be a string");
  check_path(name, v->get<std::string>());
  field = v->get<std::string>();
}

void JsonReader::hosts(const char* name, std::vector<std::string>& field, const char*) {
  const nlohmann::json* v = take(name);
  if (!v) return;
  if (!v->is_array()) throw FieldError(name, "must be an array of host names");
  if (v->size() > kMaxHosts) throw FieldError(name, "must name at most " + std::to_string(kMaxHosts) + " hosts");
  std::vector<std::string> hosts;
  for (const nlohmann::json& h : *v) {
    if (!h.is_string()) throw FieldError(name, "must be an array of host names");
    hosts.push_back(h.get<std::string>());
  }
  check_hosts(name, hosts);
  field = std::move(hosts);
}

void JsonReader::finish() const {
  for (const auto& [key, value] : object_.items())
    if (!taken_.contains(key)) throw FieldError(key, "unknown field");
}

void RangeCheck::number(const char* name, const double& field, double lo, double hi, const char*) {
  check_number(name, field, lo, hi);
}

void RangeCheck::numbers(const char* name, const std::vector<double>& field, int count, double lo, double hi, const char*) {
  if (field.empty()) return;
  if (field.size() != static_cast<std::size_t>(count)) throw FieldError(name, "must hold " + std::to_string(count) + " numbers");
  for (double v : field) check_number(name, v, lo, hi);
}

void RangeCheck::choice(const char* name, const std::string& field, const std::vector<std::string>& choices, const char*) {
  check_choice(name, field, choices);
}

void RangeCheck::path(const char* name, const std::string& field, const char*) { check_path(name, field); }

void RangeCheck::hosts(const char* name, const std::vector<std::string>& field, const char*) { check_hosts(name, field); }

}  // namespace quadcrl::workers
