// The control protocol's parser and the job spec's strict JSON: every malformed request gets
// the documented error code and names what is wrong.
#include "daemon/quadcrld/protocol.hpp"

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace quadcrl::daemon {
namespace {

std::string code_of(const std::string& line) {
  try {
    parse_request(line);
  } catch (const ProtocolError& e) {
    return e.code;
  }
  return "ok";
}

TEST(Protocol, ParsesEveryCommand) {
  const Request submit = parse_request(
      R"({"v":1,"cmd":"submit","spec":{"task":"cartpole","mode":"async","workers":3,"policy":"mlp","max_steps":5000,"wind":[0.4,0,0],"max_kl":0.02}})");
  EXPECT_EQ(submit.command, Command::kSubmit);
  EXPECT_EQ(submit.spec.env.task, "cartpole");
  EXPECT_EQ(submit.spec.workers, 3);
  EXPECT_EQ(submit.spec.max_steps, 5000);
  EXPECT_EQ(submit.spec.env.wind_n, (std::vector<double>{0.4, 0, 0}));
  EXPECT_DOUBLE_EQ(submit.spec.max_kl, 0.02);
  EXPECT_EQ(submit.spec.batch_steps, 5000);  // a default
  EXPECT_TRUE(parse_request(R"({"v":1,"cmd":"status"})").job.empty());
  EXPECT_EQ(parse_request(R"({"v":1,"cmd":"status","job":"job-12"})").job, "job-12");
  EXPECT_EQ(parse_request(R"({"v":1,"cmd":"metrics","job":"job-1","rows":7})").rows, 7);
  EXPECT_EQ(parse_request(R"({"v":1,"cmd":"metrics","job":"job-1"})").file, "metrics");
  EXPECT_EQ(parse_request(R"({"v":1,"cmd":"metrics","job":"job-1","file":"eval"})").file, "eval");
  for (const char* cmd : {"list", "shutdown"}) EXPECT_EQ(code_of(std::string(R"({"v":1,"cmd":")") + cmd + "\"}"), "ok");
  for (const char* cmd : {"cancel", "watch", "checkpoint"})
    EXPECT_EQ(code_of(std::string(R"({"v":1,"cmd":")") + cmd + R"(","job":"job-3"})"), "ok");
}

TEST(Protocol, RefusesMalformedRequestsWithTheirCode) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"v":1,"cmd":"list")", "bad_json"},
      {"NaN", "bad_json"},
      {R"({"v":1,"cmd":"submit","spec":{"max_kl":NaN}})", "bad_json"},
      {R"([1,2,3])", "bad_request"},
      {R"("list")", "bad_request"},
      {R"({"cmd":"list"})", "bad_request"},
      {R"({"v":1})", "bad_request"},
      {R"({"v":1,"cmd":7})", "bad_request"},
      {R"({"v":2,"cmd":"list"})", "unsupported_version"},
      {R"({"v":"1","cmd":"list"})", "unsupported_version"},
      {R"({"v":1.0000001,"cmd":"list"})", "unsupported_version"},
      {R"({"v":1,"cmd":"rm -rf"})", "unknown_command"},
      {R"({"v":1,"cmd":"list","job":"job-1"})", "bad_field"},
      {R"({"v":1,"cmd":"list","extra":true})", "bad_field"},
      {R"({"v":1,"cmd":"cancel"})", "bad_field"},
      {R"({"v":1,"cmd":"cancel","job":"../../etc/passwd"})", "bad_field"},
      {R"({"v":1,"cmd":"cancel","job":"job-1/../x"})", "bad_field"},
      {R"({"v":1,"cmd":"cancel","job":"JOB-1"})", "bad_field"},
      {R"({"v":1,"cmd":"cancel","job":5})", "bad_field"},
      {R"({"v":1,"cmd":"metrics","job":"job-1","rows":0})", "bad_field"},
      {R"({"v":1,"cmd":"metrics","job":"job-1","rows":1e9})", "bad_field"},
      {R"({"v":1,"cmd":"metrics","job":"job-1","file":"../spec.json"})", "bad_field"},
      {R"({"v":1,"cmd":"metrics","job":"job-1","file":"log"})", "bad_field"},
      {R"({"v":1,"cmd":"submit"})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":[]})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"workers":2.5}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"workers":-3}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"workers":0}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"workers":100000000000000000000000}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"workers":18446744073709551615}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"workers":"2"}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"max_kl":1e400}})", "bad_json"},  // beyond double: the parser refuses it
      {R"({"v":1,"cmd":"submit","spec":{"max_kl":-0.01}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"seconds":true}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"task":"hoover"}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"mode":"hogwild"}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"wind":[1,2]}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"wind":["a",1,2]}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"wind":[1,2,1000]}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"resume":"runs/x.qcrl"}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"mode":"sync","hosts":["--mca"]}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"mode":"sync","hosts":"a,b"}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"hosts":["a","b"]}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"mode":"sync","hostfile":"../hosts"}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"resume":"/tmp/../etc/shadow"}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"resume":7}})", "bad_field"},
      {R"({"v":1,"cmd":"submit","spec":{"out":"/etc"}})", "bad_field"},
      {std::string(kMaxLineBytes + 1, ' '), "line_too_long"},
  };
  for (const auto& [line, code] : cases) EXPECT_EQ(code_of(line), code) << line.substr(0, 120);
}

TEST(Protocol, FieldErrorsNameTheField) {
  try {
    parse_request(R"({"v":1,"cmd":"submit","spec":{"batch_steps":0}})");
    FAIL();
  } catch (const ProtocolError& e) {
    EXPECT_STREQ(e.what(), "spec.batch_steps: must be an integer in [1, 10000000]");
  }
  try {
    parse_request(R"({"v":1,"cmd":"submit","spec":{"lr":0.1}})");
    FAIL();
  } catch (const ProtocolError& e) {
    EXPECT_STREQ(e.what(), "spec.lr: unknown field");
  }
}

std::string message_of(const std::string& line) {
  try {
    parse_request(line);
  } catch (const ProtocolError& e) {
    return e.code + ": " + e.what();
  }
  return "ok";
}

// A key given twice is refused wherever it is: the parser would keep only the last one, so
// {"cmd":"list","cmd":"shutdown"} would read as a shutdown.
TEST(Protocol, DuplicateKeysAreRefusedByName) {
  EXPECT_EQ(message_of(R"({"v":1,"cmd":"list","cmd":"shutdown"})"), "bad_field: cmd: given twice");
  EXPECT_EQ(message_of(R"({"v":1,"v":1,"cmd":"list"})"), "bad_field: v: given twice");
  EXPECT_EQ(message_of(R"({"v":1,"cmd":"submit","spec":{"seed":1,"seed":2}})"), "bad_field: spec.seed: given twice");
  // The same key in different objects is no duplicate.
  EXPECT_EQ(message_of(R"({"v":1,"cmd":"submit","spec":{"task":"hover"},"x":{"task":1}})"),
            "bad_field: x: unknown field for this command");
}

// Every error names its field, also when the field's name is not printable or the field is
// not an object.
TEST(Protocol, EveryErrorNamesItsField) {
  EXPECT_EQ(message_of("{\"v\":1,\"cmd\":\"list\",\"\\u0000\":1}"), "bad_field: \"\\u0000\": unknown field for this command");
  EXPECT_EQ(message_of(R"({"v":1,"cmd":"submit","spec":{"a\u0001b":1}})"), "bad_field: spec.\"a\\u0001b\": unknown field");
  EXPECT_EQ(message_of(R"({"v":1,"cmd":"submit","spec":[]})"), "bad_field: spec: must be a JSON object");
  EXPECT_EQ(message_of(R"({"v":1,"cmd":"submit","spec":{"wind":{}}})").substr(0, 21), "bad_field: spec.wind:");
}

// Gives every field of a spec a value other than the one it holds, within its range.
struct EveryFieldChanged {
  template <class T>
  void integer(const char*, T& field, T lo, T hi, const char*) {
    field = field < hi ? field + 1 : lo;
  }
  void number(const char*, double& field, double lo, double hi, const char*) {
    field = field < hi ? field + 0.5 * std::min(1.0, hi - field) : lo;
  }
  void numbers(const char*, std::vector<double>& field, int count, double lo, double hi, const char*) {
    field.assign(static_cast<std::size_t>(count), lo + 0.25 * std::min(1.0, hi - lo));
  }
  void choice(const char* name, std::string& field, const std::vector<std::string>& choices, const char*) {
    if (std::string(name) == "task") {
      field = "pole";  // not a plugin's pattern, nor the default
      return;
    }
    field = choices.at((std::find(choices.begin(), choices.end(), field) - choices.begin() + 1) % choices.size());
  }
  void path(const char* name, std::string& field, const char*) { field = std::string("/var/lib/quadcrl/") + name; }
  void hosts(const char*, std::vector<std::string>& field, const char*) { field = {"node-a", "node-b"}; }
};

// Each field's value, by name, as text: what two specs are compared by.
struct FieldValues {
  std::map<std::string, std::string> values;
  template <class T>
  void integer(const char* name, const T& field, T, T, const char*) {
    values[name] = std::to_string(field);
  }
  void number(const char* name, const double& field, double, double, const char*) { values[name] = nlohmann::json(field).dump(); }
  void numbers(const char* name, const std::vector<double>& field, int, double, double, const char*) {
    values[name] = nlohmann::json(field).dump();
  }
  void choice(const char* name, const std::string& field, const std::vector<std::string>&, const char*) { values[name] = field; }
  void path(const char* name, const std::string& field, const char*) { values[name] = field; }
  void hosts(const char* name, const std::vector<std::string>& field, const char*) {
    values[name] = nlohmann::json(field).dump();
  }
};

std::map<std::string, std::string> values_of(workers::JobSpec spec) {
  FieldValues values;
  workers::visit_job_fields(spec, values);
  return values.values;
}

// Every field, set to a value that is not its default, comes back from JSON as it was: a
// field that to_json drops or job_spec_from_json ignores is named here. Twice, because hosts
// and hostfile exclude each other.
TEST(Protocol, EveryJobSpecFieldRoundTripsThroughJson) {
  for (const bool hostfile : {false, true}) {
    workers::JobSpec spec;
    EveryFieldChanged change;
    workers::visit_job_fields(spec, change);
    spec.mode = "sync";  // a job on hosts is sync or async
    if (hostfile)
      spec.hosts.clear();
    else
      spec.hostfile.clear();
    const auto defaults = values_of(workers::JobSpec{}), sent = values_of(spec);
    for (const auto& [name, value] : sent)
      if (name != (hostfile ? "hosts" : "hostfile")) {
        EXPECT_NE(value, defaults.at(name)) << name << " kept its default";
      }
    const auto received = values_of(workers::job_spec_from_json(to_json(spec)));
    for (const auto& [name, value] : sent) EXPECT_EQ(received.at(name), value) << name << (hostfile ? ", with hostfile" : "");
  }
}

TEST(Protocol, RepliesAreSingleJsonLines) {
  const std::string ok = ok_line({{"job", "job-1"}});
  EXPECT_EQ(ok.back(), '\n');
  EXPECT_EQ(nlohmann::json::parse(ok)["ok"], true);
  const auto error = nlohmann::json::parse(error_line("bad_field", "x: \xff invalid utf-8"));
  EXPECT_EQ(error["ok"], false);
  EXPECT_EQ(error["error"]["code"], "bad_field");
}

}  // namespace
}  // namespace quadcrl::daemon
