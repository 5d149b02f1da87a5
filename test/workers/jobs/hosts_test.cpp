// A job's hosts (workers/jobs/hosts.hpp): which host lists and hostfiles the spec takes and
// which it refuses by name — a name mpirun could read as an option among them — how the
// workers of an entry become the job's, the mpirun command a job on several hosts runs, and
// rank 0's result file.
#include "workers/jobs/hosts.hpp"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/daemon/process_helpers.hpp"
#include "workers/jobs/command_options.hpp"
#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::workers {
namespace {

namespace fs = std::filesystem;

std::string refusal(const nlohmann::json& json) {
  try {
    job_spec_from_json(json);
  } catch (const FieldError& e) {
    return e.field + ": " + e.problem;
  }
  return "(accepted)";
}

TEST(Hosts, AListOfNamesWithOrWithoutWorkersIsTakenAndItsWorkersBecomeTheJobs) {
  const JobSpec plain = job_spec_from_json({{"mode", "sync"}, {"workers", 3}, {"hosts", {"node-1.example.org", "10.0.0.2"}}});
  EXPECT_EQ(plain.workers, 3);
  EXPECT_EQ(rank_hosts(plain), (std::vector<std::string>{"node-1.example.org", "10.0.0.2"}));
  const JobSpec counted = job_spec_from_json({{"mode", "async"}, {"hosts", {"a:2", "b", "a:2"}}});
  EXPECT_EQ(counted.workers, 2);
  EXPECT_EQ(rank_hosts(counted), (std::vector<std::string>{"a", "b", "a"}));  // mpirun's "a:2" would mean two slots
  EXPECT_EQ(to_json(job_spec_from_json(to_json(counted))), to_json(counted));
  EXPECT_TRUE(rank_spec(counted).hosts.empty());
  EXPECT_FALSE(to_json(JobSpec{}).contains("hosts")) << "a job on this host alone names none";
}

TEST(Hosts, BadHostListsAreRefusedNamingTheField) {
  const std::vector<nlohmann::json> bad = {
      {"-mca"}, {"--host=x"}, {"a b"}, {""}, {"a;rm"}, {"a:0"}, {"a:257"}, {"a:x"}, {"a:"}, {"a:2:3"}, {std::string(254, 'h')},
      {1},
  };
  for (const nlohmann::json& hosts : bad)
    EXPECT_EQ(refusal({{"mode", "sync"}, {"hosts", hosts}}).substr(0, 6), "hosts:") << hosts.dump();
  EXPECT_EQ(refusal({{"mode", "sync"}, {"hosts", "a"}}), "hosts: must be an array of host names");
  EXPECT_EQ(refusal({{"mode", "sync"}, {"hosts", std::vector<std::string>(257, "a")}}), "hosts: must name at most 256 hosts");
  EXPECT_EQ(refusal({{"mode", "sync"}, {"hosts", {"a:2", "b:3"}}}).substr(0, 40), "hosts: every host runs the same number o");
  EXPECT_EQ(refusal({{"hosts", {"a", "b"}}}), "hosts: a job on several hosts needs mode sync or async");
  EXPECT_EQ(refusal({{"mode", "sync"}, {"hosts", {"a"}}, {"hostfile", "/etc/hosts"}}),
            "hostfile: give hosts or hostfile, not both");
  EXPECT_EQ(refusal({{"mode", "sync"}, {"hostfile", "relative"}}), "hostfile: must be an absolute path");
}

TEST(Hosts, TheCommandLineRefusesABadHostByItsOption) {
  CLI::App app;
  JobSpec spec;
  add_job_options(app, spec);
  std::vector<std::string> args = {"-x", "--hosts"};  // reversed argv
  EXPECT_THROW(app.parse(args), CLI::ParseError);
  CLI::App serial_app;
  JobSpec serial;
  add_job_options(serial_app, serial);
  std::vector<std::string> serial_args = {"a,b", "--hosts"};
  try {
    serial_app.parse(serial_args);
    ADD_FAILURE() << "a serial job on two hosts was accepted";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field, "hosts");
  }
}

// A hostfile's error names its line, not what the line holds (the file may be a secret its
// owner could read), and a NUL byte does not cut it short.
TEST(Hosts, AHostfilesErrorNamesTheLineAndQuotesNothingOfIt) {
  const auto error_of = [](const std::string& text) -> std::string {
    try {
      parse_hostfile(text, "/etc/shadow");
    } catch (const FieldError& e) {
      return e.what();
    }
    return "(accepted)";
  };
  EXPECT_EQ(error_of("root:$6$secret:19000:0:99999:7:::\n"),
            "hostfile: /etc/shadow line 1: a hostfile names hosts only, without ':WORKERS' (the job's `workers` runs on each)");
  EXPECT_EQ(error_of("node1\n# two\nsecret$value\n"), std::string("hostfile: /etc/shadow line 3: ") + kNotAHostName);
  const char with_nul[] = "node1\nno\0de2 after the NUL\n";
  EXPECT_EQ(error_of(std::string(with_nul, sizeof with_nul - 1)), std::string("hostfile: /etc/shadow line 2: ") + kNotAHostName);
}

TEST(Hosts, AHostfileNamesOneRankPerLine) {
  EXPECT_EQ(parse_hostfile("# the cluster\nnode1 slots=4\n\n  node2   # spare\nnode1\n", "f"),
            (std::vector<std::string>{"node1", "node2", "node1"}));
  EXPECT_THROW(parse_hostfile("# nothing\n\n", "f"), FieldError);
  EXPECT_THROW(parse_hostfile("node1\n-oops\n", "f"), FieldError);
  EXPECT_THROW(parse_hostfile("node1:4\n", "f"), FieldError);  // the workers are the job's, as in `hosts` without them
  std::string many;
  for (int i = 0; i < 257; ++i)
    many.append("n").append(std::to_string(i)).append("\n");  // GCC 12 warns (-Wrestrict) on "n" + string
  EXPECT_THROW(parse_hostfile(many, "f"), FieldError);

  const fs::path dir = test::fresh_dir("hostfile");
  fs::create_directories(dir);
  EXPECT_THROW(read_hostfile(dir / "missing"), FieldError);
  EXPECT_THROW(read_hostfile(dir), FieldError);
  std::ofstream(dir / "big") << std::string(kMaxHostfileBytes + 1, '#');
  EXPECT_THROW(read_hostfile(dir / "big"), FieldError);
  std::ofstream(dir / "two") << "a\nb\n";
  JobSpec spec = job_spec_from_json({{"mode", "sync"}, {"hostfile", (dir / "two").string()}});
  EXPECT_EQ(rank_hosts(spec), (std::vector<std::string>{"a", "b"}));
  fs::remove_all(dir);
}

TEST(Hosts, MpirunRunsOneRankPerHostOfTheSpecFile) {
  MpirunLauncher launcher;
  launcher.mpirun = "/usr/bin/mpirun";
  launcher.options = split_options("  --mca btl self,tcp   --oversubscribe ");
  launcher.program = "/usr/bin/quadcrl";
  EXPECT_EQ(mpirun_command(launcher, {"a", "b", "a"}, "/j/mpi-spec.json", "/j", "/j/result.json"),
            (std::vector<std::string>{"/usr/bin/mpirun", "--mca", "btl", "self,tcp", "--oversubscribe", "-np", "3", "--host",
                                      "a,b,a", "/usr/bin/quadcrl", "train", "--spec", "/j/mpi-spec.json", "--out", "/j",
                                      "--result", "/j/result.json"}));
  EXPECT_EQ(mpirun_command(launcher, {"a"}, "/s", "/o", "").back(), "/o");
}

TEST(Hosts, RankZerosResultRoundTripsAndAMalformedOneIsAnError) {
  const fs::path dir = test::fresh_dir("result");
  fs::create_directories(dir);
  RunResult r;
  r.stopped = true;
  r.counters.env_steps = 123456;
  r.counters.updates = 7;
  r.counters.wall_s = 8.5;
  r.last_mean_return = -1.25;
  r.checkpoint = dir / "checkpoint.qcrl";
  write_run_result(dir / "result.json", r);
  const RunResult back = read_run_result(dir / "result.json");
  EXPECT_TRUE(back.stopped);
  EXPECT_EQ(back.counters.env_steps, 123456);
  EXPECT_EQ(back.counters.updates, 7);
  EXPECT_EQ(back.last_mean_return, -1.25);
  EXPECT_EQ(back.checkpoint, r.checkpoint);
  EXPECT_THROW(read_run_result(dir / "missing.json"), std::runtime_error);
  std::ofstream(dir / "torn.json") << R"({"stopped": true, "env_st)";
  EXPECT_THROW(read_run_result(dir / "torn.json"), std::runtime_error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace quadcrl::workers
