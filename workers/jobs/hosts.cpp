#include "workers/jobs/hosts.hpp"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "policy/io/atomic_file.hpp"
#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::workers {

namespace {

std::string without_workers(const std::string& entry) { return entry.substr(0, entry.find(':')); }

}  // namespace

// A hostfile's errors name its line, never what the line holds: the file may be one its
// owner can read and the daemon's log another user (/etc/shadow named as a hostfile).
std::vector<std::string> parse_hostfile(const std::string& text, const std::filesystem::path& file) {
  std::istringstream in(text);
  std::vector<std::string> hosts;
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    std::istringstream words(line.substr(0, line.find('#')));
    std::string host;
    if (!(words >> host)) continue;
    const std::string where = file.string() + " line " + std::to_string(number) + ": ";
    if (hosts.size() == kMaxHosts)
      throw FieldError("hostfile", file.string() + " names more than " + std::to_string(kMaxHosts) + " hosts");
    if (host.find(':') != std::string::npos)
      throw FieldError("hostfile", where + "a hostfile names hosts only, without ':WORKERS' (the job's `workers` runs on each)");
    if (!is_host_name(host)) throw FieldError("hostfile", where + kNotAHostName);
    hosts.push_back(host);
  }
  if (hosts.empty()) throw FieldError("hostfile", file.string() + " names no host");
  return hosts;
}

std::vector<std::string> read_hostfile(const std::filesystem::path& file) {
  std::error_code error;
  std::ifstream in(file, std::ios::binary);
  if (!in || !std::filesystem::is_regular_file(file, error)) throw FieldError("hostfile", "cannot read " + file.string());
  if (std::filesystem::file_size(file, error) > kMaxHostfileBytes)
    throw FieldError("hostfile", file.string() + " is larger than 1 MiB");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_hostfile(text.str(), file);
}

std::vector<std::string> rank_hosts(const JobSpec& spec) {
  if (!spec.hostfile.empty()) return read_hostfile(spec.hostfile);
  std::vector<std::string> hosts;
  for (const std::string& entry : spec.hosts) hosts.push_back(without_workers(entry));
  return hosts;
}

JobSpec rank_spec(JobSpec spec) {
  spec.hosts.clear();
  spec.hostfile.clear();
  return spec;
}

std::vector<std::string> mpirun_command(const MpirunLauncher& launcher, const std::vector<std::string>& hosts,
                                        const std::filesystem::path& spec_file, const std::filesystem::path& out,
                                        const std::filesystem::path& result) {
  std::string host_list;
  for (const std::string& h : hosts) host_list += (host_list.empty() ? "" : ",") + h;
  std::vector<std::string> command = {launcher.mpirun};
  command.insert(command.end(), launcher.options.begin(), launcher.options.end());
  command.insert(command.end(), {"-np", std::to_string(hosts.size()), "--host", host_list, launcher.program, "train", "--spec",
                                 spec_file.string(), "--out", out.string()});
  if (!result.empty()) command.insert(command.end(), {"--result", result.string()});
  return command;
}

void write_run_result(const std::filesystem::path& file, const RunResult& r) {
  const nlohmann::json j = {{"stopped", r.stopped},
                            {"env_steps", r.counters.env_steps},
                            {"updates", r.counters.updates},
                            {"wall_s", r.counters.wall_s},
                            {"last_mean_return", r.last_mean_return},
                            {"best_eval_return", r.best_eval_return},
                            {"checkpoint", r.checkpoint.string()}};
  policy::write_file_atomically(file, j.dump() + "\n");
}

RunResult read_run_result(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("rank 0 wrote no result (" + file.string() + ")");
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    RunResult r;
    r.stopped = j.at("stopped").get<bool>();
    r.counters.env_steps = j.at("env_steps").get<std::int64_t>();
    r.counters.updates = j.at("updates").get<std::int64_t>();
    r.counters.wall_s = j.at("wall_s").get<double>();
    r.last_mean_return = j.at("last_mean_return").get<double>();
    r.best_eval_return = j.at("best_eval_return").get<double>();
    r.checkpoint = j.at("checkpoint").get<std::string>();
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error("rank 0's result " + file.string() + " is malformed: " + e.what());
  }
}

void exec_command(std::vector<std::string> command) {
  std::vector<char*> argv;
  for (std::string& a : command) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::execvp(argv[0], argv.data());
}

std::vector<std::string> split_options(const std::string& text) {
  std::istringstream words(text);
  std::vector<std::string> options;
  for (std::string w; words >> w;) options.push_back(w);
  return options;
}

}  // namespace quadcrl::workers
