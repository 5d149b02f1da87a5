// soiamd end to end, with the real daemon on a private socket and memory file: it recalls
// what it learned, refuses hostile input and keeps serving, keeps to its mode, survives
// kill -9 with its last save, saves on SIGTERM, refuses a damaged memory file (at start and
// on load) without touching it, and reports a failed save; `quadcrl soiam` talks to it.
// (Its systemd units are verified with quadcrld's, in daemon_test.cpp.)
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "daemon/common/daemon_connection.hpp"
#include "daemon/soiamd/soiam_client.hpp"
#include "policy/io/binary_io.hpp"
#include "policy/soiam/memory_file.hpp"
#include "test/daemon/daemons.hpp"
#include "test/daemon/process_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using quadcrl::test::Connection;
using quadcrl::test::file_text;
namespace soiam = quadcrl::policy::soiam;

const std::string kQuadcrl = std::string(QUADCRL_BINARY_DIR) + "/bin/quadcrl";
using quadcrl::test::kSoiamd;
using quadcrl::test::Soiamd;
using quadcrl::test::steady_samples;

fs::path fresh_dir(const std::string& name) { return quadcrl::test::fresh_dir("qs_" + name); }

json window_at(double ex) { return json::array({{ex, 0.5 * ex, -ex}, {ex, 0.5 * ex, -ex}, {ex, 0.5 * ex, -ex}}); }

std::string code_of(const json& reply) {
  return reply.is_object() && reply.contains("error") ? reply["error"].value("code", "") : "";
}

// Two demonstrations far apart: the pilot pushes one way at +2 m and the other way at −2 m.
void learn_two_demonstrations(Connection& c) {
  ASSERT_TRUE(c.request({{"cmd", "learn"}, {"samples", steady_samples(10, 2.0, 0.5)}}).value("ok", false));
  ASSERT_TRUE(c.request({{"cmd", "learn"}, {"samples", steady_samples(10, -2.0, -0.25)}, {"planes", "both"}}).value("ok", false));
}

json networks(const std::string& socket) { return Connection(socket).request({{"cmd", "stats"}})["networks"]; }

bool is_fine(const std::string& network) { return network.ends_with("_fine"); }

long long total_nodes(const json& networks) {
  long long n = 0;
  for (const auto& [name, network] : networks.items()) n += network["nodes"].get<long long>();
  return n;
}

TEST(Soiamd, RecallsTheCommandOfWhatItLearned) {
  const fs::path dir = fresh_dir("recall");
  Soiamd d(dir, {"--neighbours", "1"});  // the nearest node alone: exactly what it learned
  Connection c(d.socket());
  const json learned = c.request({{"cmd", "learn"}, {"samples", steady_samples(10, 2.0, 0.5)}});
  EXPECT_EQ(learned.value("windows", 0), 8) << learned.dump();
  EXPECT_EQ(learned.value("fine", -1), 0);
  EXPECT_EQ(learned.value("inputs", 0), 24);  // 8 windows into each of the x, y and z networks
  ASSERT_TRUE(c.request({{"cmd", "learn"}, {"samples", steady_samples(10, -2.0, -0.25)}}).value("ok", false));
  json r = c.request({{"cmd", "recall"}, {"window", window_at(1.9)}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_FLOAT_EQ(r["command"][0].get<float>(), 0.5f);
  EXPECT_FLOAT_EQ(r["command"][1].get<float>(), -0.5f);
  EXPECT_FLOAT_EQ(r["command"][2].get<float>(), 0.25f);
  EXPECT_FALSE(r["fine_xy"].get<bool>());
  r = c.request({{"cmd", "recall"}, {"windows", {window_at(-2.1), window_at(2.2)}}});
  ASSERT_EQ(r["commands"].size(), 2u) << r.dump();
  EXPECT_FLOAT_EQ(r["commands"][0]["command"][0].get<float>(), -0.25f);
  EXPECT_FLOAT_EQ(r["commands"][1]["command"][0].get<float>(), 0.5f);

  // The same through the client library.
  quadcrl::daemon::SoiamClient client(d.socket());
  soiam::Recalled out;
  soiam::Window w;
  w.fill({-2.0f, -1.0f, 2.0f});
  ASSERT_TRUE(client.recall(w, out));
  EXPECT_FLOAT_EQ(out.roll, -0.25f);
  EXPECT_FLOAT_EQ(out.vertical, -0.125f);
  std::vector<soiam::Sample> near(5, soiam::Sample{0.1f, 0.1f, 0.1f, 0.2f, 0.1f, 0.0f});
  const soiam::DemonstrationLearned l = client.learn(near, soiam::Planes::kXy);
  EXPECT_EQ(l.windows, 3);
  EXPECT_EQ(l.fine, 3);  // within 0.3 m with fine commands
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

// A new memory's pool: the improved one by default, the thesis's with --pool thesis; the
// teacher's delay a learn request gives is kept (stats, and the saved file) and undone.
TEST(Soiamd, ServesTheImprovedPoolByDefaultAndTheThesissOnRequest) {
  const fs::path dir = fresh_dir("pool");
  for (const std::string pool : {"improved", "thesis"}) {
    fs::create_directories(dir / pool);
    Soiamd d(dir / pool, {"--pool", pool});
    Connection c(d.socket());
    const json learned = c.request({{"cmd", "learn"}, {"samples", steady_samples(10, 2.0, 0.5)}, {"teacher_delay_steps", 2}});
    EXPECT_EQ(learned.value("windows", 0), pool == "improved" ? 6 : 8)
        << learned.dump();  // the last 2 positions answer nothing yet
    const json options = c.request({{"cmd", "stats"}})["pool"];
    EXPECT_EQ(options.value("teacher_delay_steps", -1), 2) << options.dump();
    EXPECT_EQ(options.value("undo_teacher_delay", pool != "improved"), pool == "improved");
    EXPECT_EQ(options.value("neighbours", 0), pool == "improved" ? 3 : 1);
    EXPECT_EQ(options.value("command_key", ""), pool == "improved" ? "mean" : "none");
    const json flown = json::array({{1.9, 0.95, -1.9, 0, 0.5, 0}, {1.9, 0.95, -1.9, 0, 0.5, 0}, {1.9, 0.95, -1.9, 0, 0, 0}});
    EXPECT_TRUE(c.request({{"cmd", "recall"}, {"window", flown}}).value("ok", false));  // rows with the commands flown
    const json with_means = json::array({{1.9, 0.95, -1.9, 0, 0.5, 0, 0, 0.4, 0},
                                         {1.9, 0.95, -1.9, 0, 0.5, 0, 0, 0.4, 0},
                                         {1.9, 0.95, -1.9, 0, 0, 0, 0, 0.4, 0}});
    EXPECT_TRUE(c.request({{"cmd", "recall"}, {"window", with_means}}).value("ok", false));  // … and their running means
    EXPECT_TRUE(c.request({{"cmd", "learn"}, {"samples", with_means}}).value("ok", false));
    ASSERT_TRUE(c.request({{"cmd", "save"}}).value("ok", false));
    EXPECT_EQ(soiam::load_memory_file(d.memory()).options.teacher_delay_steps, 2);
    EXPECT_EQ(d.stop(), 0);
  }
  fs::remove_all(dir);
}

TEST(Soiamd, CountsItsNetworks) {
  const fs::path dir = fresh_dir("stats");
  Soiamd d(dir);
  Connection c(d.socket());
  learn_two_demonstrations(c);
  const json s = c.request({{"cmd", "stats"}});
  EXPECT_EQ(s.value("mode", ""), "both");
  EXPECT_EQ(s.value("memory_file", ""), d.memory().string());
  EXPECT_TRUE(s.value("unsaved_changes", false));
  EXPECT_TRUE(s["last_save_unix"].is_null());
  ASSERT_EQ(s["networks"].size(), 6u) << s.dump();
  for (const char* name : {"x", "y", "z", "x_fine", "y_fine", "z_fine"}) EXPECT_TRUE(s["networks"].contains(name)) << name;
  for (const auto& [name, network] : s["networks"].items()) {
    const bool fine = is_fine(name);
    EXPECT_EQ(network["inputs"], fine ? 0 : 16) << name << ": " << s.dump();
    EXPECT_EQ(network["nodes"].get<int>() >= 2, !fine) << name;
    EXPECT_EQ(network["clusters"].get<int>() >= 1, !fine) << name;
    if (fine) {
      EXPECT_EQ(network["edges"], 0) << name;
    }
  }
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

TEST(Soiamd, RefusesMalformedRequestsAndKeepsServing) {
  const fs::path dir = fresh_dir("hostile");
  Soiamd d(dir);
  Connection c(d.socket());
  learn_two_demonstrations(c);
  const std::string two_rows = R"({"v":1,"cmd":"recall","window":[[1,1,1],[1,1,1]]})";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"not json", "bad_json"},
      {"[1,2]", "bad_request"},
      {R"({"cmd":"stats"})", "bad_request"},
      {R"({"v":2,"cmd":"stats"})", "unsupported_version"},
      {R"({"v":1,"cmd":"fly"})", "unknown_command"},
      {R"({"v":1,"cmd":"stats","extra":1})", "bad_field"},
      {R"({"v":1,"cmd":"recall","window":[[1,1,1],[1,1,1],[1,1,1]],"planes":"xy"})", "bad_field"},
      {R"({"v":1,"cmd":"recall","window":"near"})", "bad_field"},
      {R"({"v":1,"cmd":"recall","window":[[1,1,"1"],[1,1,1],[1,1,1]]})", "bad_field"},
      {R"({"v":1,"cmd":"recall","window":[[NaN,1,1],[1,1,1],[1,1,1]]})", "bad_json"},
      {R"({"v":1,"cmd":"recall","window":[[1e400,1,1],[1,1,1],[1,1,1]]})", "bad_json"},
      {R"({"v":1,"cmd":"recall","window":[[101,1,1],[1,1,1],[1,1,1]]})", "bad_field"},
      {two_rows, "bad_field"},
      {R"({"v":1,"cmd":"recall"})", "bad_field"},
      {R"({"v":1,"cmd":"recall","windows":[]})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0],[1,1,1,0,0,0]]})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0],[1,1,1,0,0,0],[1,1,1,0,0,1.5]]})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0],[1,1,1,0,0,0],[1,1,1,0,0]]})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0],[1,1,1,0,0,0],[1,1,1,0,0,0]],"planes":"x"})", "bad_field"},
      {R"({"v":1,"cmd":"learn"})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0],[1,1,1,0,0,0],[1,1,1,0,0,0]],"teacher_delay_steps":41})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0],[1,1,1,0,0,0],[1,1,1,0,0,0]],"teacher_delay_steps":-1})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0],[1,1,1,0,0,0],[1,1,1,0,0,0]],"teacher_delay_steps":2.5})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0],[1,1,1,0,0,0],[1,1,1,0,0,0]],"teacher_delay_steps":"4"})", "bad_field"},
      {R"({"v":1,"cmd":"recall","window":[[1,1,1,0,0,0],[1,1,1],[1,1,1]]})", "bad_field"},
      {R"({"v":1,"cmd":"recall","window":[[1,1,1,0,0,2],[1,1,1,0,0,0],[1,1,1,0,0,0]]})", "bad_field"},
      {R"({"v":1,"cmd":"recall","window":[[1,1,1,0,0,0,0],[1,1,1,0,0,0,0],[1,1,1,0,0,0,0]]})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0,0,0,2],[1,1,1,0,0,0,0,0,0],[1,1,1,0,0,0,0,0,0]]})", "bad_field"},
      {R"({"v":1,"cmd":"learn","samples":[[1,1,1,0,0,0,0],[1,1,1,0,0,0,0],[1,1,1,0,0,0,0]]})", "bad_field"},
      {R"({"v":1,"cmd":"load","path":"relative.soim"})", "bad_field"},
      {R"({"v":1,"cmd":"mode","mode":"fly"})", "bad_field"},
      {R"({"v":1,"cmd":"mode","mode":1})", "bad_field"},
  };
  for (const auto& [line, code] : cases) {
    ASSERT_TRUE(c.send_raw(line + "\n"));
    const json r = c.reply(5);
    EXPECT_EQ(code_of(r), code) << line << " → " << r.dump();
  }
  std::string many = R"({"v":1,"cmd":"learn","samples":[)";
  for (int k = 0; k < 20'001; ++k) many += "[0,0,0,0,0,0],";
  many.back() = ']';
  ASSERT_TRUE(c.send_raw(many + "}\n"));
  EXPECT_EQ(code_of(c.reply(10)), "bad_field");
  std::string windows = R"({"v":1,"cmd":"recall","windows":[)";
  for (int k = 0; k < 1001; ++k) windows += "[[0,0,0],[0,0,0],[0,0,0]],";
  windows.back() = ']';
  ASSERT_TRUE(c.send_raw(windows + "}\n"));
  EXPECT_EQ(code_of(c.reply(10)), "bad_field");
  EXPECT_TRUE(c.request({{"cmd", "recall"}, {"window", window_at(2)}}).value("ok", false));  // still serving, same connection

  Connection flood(d.socket());
  ASSERT_TRUE(flood.send_raw(std::string(quadcrl::daemon::kMaxSoiamLineBytes + 20'000, 'x')));
  const json r = flood.reply(10);
  EXPECT_EQ(code_of(r), "line_too_long") << r.dump();
  EXPECT_TRUE(flood.reply(5).is_null());  // and closed
  const json after = networks(d.socket());
  for (const auto& [name, network] : after.items())
    EXPECT_EQ(network["inputs"], is_fine(name) ? 0 : 16) << name;  // nothing refused was learned
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

TEST(Soiamd, KeepsToItsMode) {
  const fs::path dir = fresh_dir("mode");
  Soiamd d(dir, {"--mode", "recall"});
  Connection c(d.socket());
  EXPECT_EQ(code_of(c.request({{"cmd", "learn"}, {"samples", steady_samples(5, 1, 0)}})), "wrong_mode");
  EXPECT_EQ(c.request({{"cmd", "mode"}})["mode"], "recall");
  EXPECT_EQ(c.request({{"cmd", "mode"}, {"mode", "learn"}})["mode"], "learn");
  EXPECT_TRUE(c.request({{"cmd", "learn"}, {"samples", steady_samples(5, 1, 0)}}).value("ok", false));
  EXPECT_EQ(code_of(c.request({{"cmd", "recall"}, {"window", window_at(1)}})), "wrong_mode");
  EXPECT_EQ(c.request({{"cmd", "mode"}, {"mode", "both"}})["mode"], "both");
  EXPECT_TRUE(c.request({{"cmd", "recall"}, {"window", window_at(1)}}).value("ok", false));
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

TEST(Soiamd, SaysWhenItsMemoryIsEmpty) {
  const fs::path dir = fresh_dir("empty");
  Soiamd d(dir);
  Connection c(d.socket());
  EXPECT_EQ(code_of(c.request({{"cmd", "recall"}, {"window", window_at(1)}})), "empty_memory");
  quadcrl::daemon::SoiamClient client(d.socket());
  soiam::Recalled out;
  EXPECT_FALSE(client.recall(soiam::Window{}, out));
  learn_two_demonstrations(c);
  EXPECT_TRUE(c.request({{"cmd", "reset"}}).value("ok", false));
  EXPECT_FALSE(client.recall(soiam::Window{}, out));
  EXPECT_EQ(total_nodes(networks(d.socket())), 0);
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

TEST(Soiamd, ItsMemoryFileIsPrivateToItsUserAndGroup) {
  const fs::path dir = fresh_dir("private");
  Soiamd d(dir, {}, dir / "memories" / "memory.soim");
  Connection c(d.socket());
  learn_two_demonstrations(c);
  ASSERT_TRUE(c.request({{"cmd", "save"}}).value("ok", false));
  EXPECT_EQ(quadcrl::test::open_to_others(dir / "memories"), std::vector<std::string>{});
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

TEST(Soiamd, KeepsTheLastSaveThroughKill9) {
  const fs::path dir = fresh_dir("kill9");
  Soiamd d(dir);
  Connection c(d.socket());
  learn_two_demonstrations(c);
  const json saved = c.request({{"cmd", "save"}});
  ASSERT_TRUE(saved.value("ok", false)) << saved.dump();
  EXPECT_EQ(saved["saved"], d.memory().string());
  EXPECT_EQ(saved["bytes"], fs::file_size(d.memory()));
  const json before = networks(d.socket());
  EXPECT_FALSE(Connection(d.socket()).request({{"cmd", "stats"}})["unsaved_changes"].get<bool>());
  c.request({{"cmd", "learn"}, {"samples", steady_samples(10, 5.0, 1.0)}});  // after the save: lost
  d.kill9();
  d.start();
  EXPECT_EQ(networks(d.socket()), before) << d.log();
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

// Dies half-way through writing the memory file (QUADCRL_CRASH_AT=memory-save, the second
// save): the file keeps the first save, whole, and the restarted daemon loads it.
TEST(Soiamd, KeepsThePreviousSaveThroughACrashMidSave) {
  const fs::path dir = fresh_dir("crash_save");
  std::unique_ptr<Soiamd> d;
  {
    const quadcrl::test::ScopedEnvironment crash("QUADCRL_CRASH_AT", "memory-save:2");
    d = std::make_unique<Soiamd>(dir);
  }
  Connection c(d->socket());
  learn_two_demonstrations(c);
  ASSERT_TRUE(c.request({{"cmd", "save"}}).value("ok", false));
  const json before = networks(d->socket());
  c.request({{"cmd", "learn"}, {"samples", steady_samples(10, 5.0, 1.0)}});
  ASSERT_TRUE(c.request({{"cmd", "save"}}).is_null()) << "did not die";
  const int status = d->wait();
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << d->log();
  EXPECT_NO_THROW(soiam::load_memory_file(d->memory()));
  d->start();
  EXPECT_EQ(networks(d->socket()), before) << d->log();
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find("memory.soim.tmp."), std::string::npos)
        << "the torn save stayed: " << entry.path();
  EXPECT_EQ(d->stop(), 0);
  fs::remove_all(dir);
}

TEST(Soiamd, SavesOnSigterm) {
  const fs::path dir = fresh_dir("sigterm");
  Soiamd d(dir);
  {
    Connection c(d.socket());
    learn_two_demonstrations(c);
  }
  const json before = networks(d.socket());
  const int status = d.stop();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << d.log();
  ASSERT_TRUE(fs::exists(d.memory())) << d.log();
  d.start();
  EXPECT_EQ(networks(d.socket()), before) << d.log();
  EXPECT_FALSE(Connection(d.socket()).request({{"cmd", "stats"}})["unsaved_changes"].get<bool>());
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

// A saved memory file with one byte flipped.
std::string damaged_memory(const fs::path& dir) {
  {
    Soiamd d(dir / "donor");
    Connection c(d.socket());
    learn_two_demonstrations(c);
    EXPECT_EQ(d.stop(), 0);
  }
  std::string bytes = file_text(dir / "donor" / "memory.soim");
  EXPECT_GT(bytes.size(), 100u);
  bytes[bytes.size() / 2] ^= 0x20;
  return bytes;
}

TEST(Soiamd, RefusesToStartOnADamagedMemoryAndLeavesIt) {
  const fs::path dir = fresh_dir("damaged");
  const std::string bytes = damaged_memory(dir);
  std::ofstream(dir / "memory.soim", std::ios::binary) << bytes;
  const pid_t pid = quadcrl::test::spawn(
      {kSoiamd, "--socket", (dir / "sock").string(), "--memory", (dir / "memory.soim").string()}, dir / "soiamd.log");
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1);
  EXPECT_NE(file_text(dir / "soiamd.log").find((dir / "memory.soim").string()), std::string::npos)
      << file_text(dir / "soiamd.log");
  EXPECT_EQ(file_text(dir / "memory.soim"), bytes);
  EXPECT_FALSE(fs::exists(dir / "sock"));
  fs::remove_all(dir);
}

TEST(Soiamd, RefusesToLoadADamagedMemoryAndKeepsItsOwn) {
  const fs::path dir = fresh_dir("load");
  const std::string bytes = damaged_memory(dir);
  std::ofstream(dir / "damaged.soim", std::ios::binary) << bytes;
  Soiamd d(dir);
  Connection c(d.socket());
  learn_two_demonstrations(c);
  const json before = networks(d.socket());
  const json r = c.request({{"cmd", "load"}, {"path", (dir / "damaged.soim").string()}});
  EXPECT_EQ(code_of(r), "bad_memory_file") << r.dump();
  EXPECT_NE(r["error"].value("message", "").find("damaged.soim"), std::string::npos);
  EXPECT_EQ(networks(d.socket()), before);
  const json loaded = c.request({{"cmd", "load"}, {"path", (dir / "donor" / "memory.soim").string()}});
  EXPECT_TRUE(loaded.value("ok", false)) << loaded.dump();
  EXPECT_EQ(file_text(dir / "damaged.soim"), bytes);
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

// A file with a memory's header and 512 MiB of anything else is refused by its CRC, read in
// pieces: soiamd never holds it (it read all of it into memory once).
TEST(Soiamd, RefusesALargeFileWithAMemorysHeaderWithoutHoldingIt) {
  const fs::path dir = fresh_dir("load_large");
  Soiamd d(dir);
  Connection c(d.socket());
  learn_two_demonstrations(c);
  ASSERT_TRUE(c.request({{"cmd", "save"}}).value("ok", false));
  const fs::path large = dir / "large.soim";
  std::ofstream(large, std::ios::binary) << file_text(d.memory()).substr(0, quadcrl::policy::kFrameHeaderBytes);
  fs::resize_file(large, std::uintmax_t{512} << 20);  // sparse: the rest reads as zeros
  const json r = c.request({{"cmd", "load"}, {"path", large.string()}});
  EXPECT_EQ(code_of(r), "bad_memory_file") << r.dump();
  EXPECT_NE(r["error"].value("message", "").find("CRC-32"), std::string::npos) << r.dump();
  EXPECT_LT(quadcrl::test::peak_rss_kib(d.pid()), 128 * 1024) << "soiamd held the file in memory";
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

// A load is answered once its thread is done; a request sent behind it in the same write waits
// for that answer: replies keep the order of requests.
TEST(Soiamd, ARequestPipelinedBehindALoadIsAnsweredAfterIt) {
  const fs::path dir = fresh_dir("load_order");
  Soiamd d(dir);
  Connection c(d.socket());
  learn_two_demonstrations(c);
  ASSERT_TRUE(c.request({{"cmd", "save"}}).value("ok", false));
  ASSERT_TRUE(c.send_raw(json{{"cmd", "load"}, {"v", 1}}.dump() + "\n" + json{{"cmd", "stats"}, {"v", 1}}.dump() + "\n"));
  const json first = c.reply(10), second = c.reply(10);
  EXPECT_TRUE(first.contains("loaded")) << first.dump();
  EXPECT_TRUE(second.contains("networks")) << second.dump();
  EXPECT_EQ(d.stop(), 0);
  fs::remove_all(dir);
}

TEST(Soiamd, ReportsAFailedSaveAndKeepsServing) {
  const fs::path dir = fresh_dir("nospace");
  Soiamd d(dir, {}, dir / "gone" / "memory.soim");
  fs::rename(dir / "gone", dir / "moved");           // its folder (made at start) replaced by a file:
  std::ofstream(dir / "gone") << "not a directory";  // the memory file cannot be written now
  Connection c(d.socket());
  learn_two_demonstrations(c);
  EXPECT_EQ(code_of(c.request({{"cmd", "save"}})), "io_error");
  EXPECT_TRUE(c.request({{"cmd", "recall"}, {"window", window_at(2)}}).value("ok", false));
  const int status = d.stop();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << d.log();  // the last save failed too
  EXPECT_NE(d.log().find("not saved"), std::string::npos);
  fs::remove_all(dir);
}

// Runs `quadcrl ARGUMENTS` with its output (stdout and stderr) into `out`; its exit code.
int quadcrl_run(const std::string& arguments, const fs::path& out) {
  const int status = std::system((kQuadcrl + " " + arguments + " > " + out.string() + " 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

int quadcrl_soiam(const std::string& arguments, const fs::path& out) { return quadcrl_run("soiam " + arguments, out); }

TEST(Soiamd, AnswersTheQuadcrlSoiamCommands) {
  const fs::path dir = fresh_dir("cli");
  Soiamd d(dir);
  const fs::path out = dir / "out";
  const std::string socket = " --socket " + d.socket();
  EXPECT_EQ(quadcrl_soiam("stats" + socket, out), 0) << file_text(out);
  EXPECT_NE(file_text(out).find("_fine"), std::string::npos) << file_text(out);
  EXPECT_EQ(quadcrl_soiam("mode recall --json" + socket, out), 0);
  EXPECT_EQ(json::parse(file_text(out))["mode"], "recall");
  EXPECT_EQ(quadcrl_soiam("save" + socket, out), 0) << file_text(out);
  EXPECT_EQ(quadcrl_soiam("load --path " + (dir / "missing.soim").string() + socket, out), 2);
  EXPECT_NE(file_text(out).find("bad_memory_file"), std::string::npos) << file_text(out);
  EXPECT_EQ(quadcrl_soiam("mode fly" + socket, out), 2);
  EXPECT_EQ(quadcrl_soiam("stats --socket " + (dir / "nothing.sock").string(), out), 1);
  EXPECT_NE(file_text(out).find("cannot reach soiamd"), std::string::npos) << file_text(out);
  EXPECT_EQ(quadcrl_soiam("shutdown" + socket, out), 0);
  EXPECT_EQ(d.wait(), 0);
  fs::remove_all(dir);
}

// Chapter 3 end to end: scripted demonstrations streamed into soiamd, flight by recall over
// its socket, on-line learning from the pilot while flying.
TEST(SoiamFlight, DemonstrationsLearnedInSoiamdFlyTheHoverByRecall) {
  const fs::path dir = fresh_dir("flight");
  Soiamd d(dir);
  const fs::path out = dir / "out", demo = dir / "demo.csv";
  ASSERT_EQ(quadcrl_run("demo record --seconds 150 --seed 3 --gusts 0.05 --out " + demo.string(), out), 0) << file_text(out);
  EXPECT_EQ(file_text(demo).rfind("episode,plane,time_s,ex_m,ey_m,ez_m,roll,pitch,yaw_rate,vertical_speed\n", 0), 0u);
  ASSERT_EQ(quadcrl_soiam("learn --demo " + demo.string() + " --socket " + d.socket(), out), 0) << file_text(out);
  // Every window of every episode: samples − (ω − 1) − d per episode (an episode that crashed
  // is shorter), the teacher's delay d undone: its last d positions answer no command yet.
  std::istringstream rows(file_text(demo));
  std::set<std::string> episodes;
  long samples = -1;  // the header
  for (std::string row; std::getline(rows, row); ++samples) episodes.insert(row.substr(0, row.find(',')));
  const std::string learned = file_text(out);
  const auto estimate = learned.find("estimated ");
  ASSERT_NE(estimate, std::string::npos) << learned;
  const long delay = std::stol(learned.substr(estimate + 10));
  EXPECT_NEAR(delay, 4, 1);  // the scripted pilot's 0.2 s at 20 Hz
  const long windows = samples - (2 + delay) * static_cast<long>(episodes.size() - 1);
  EXPECT_NE(file_text(out).find(" " + std::to_string(windows) + " windows"), std::string::npos) << file_text(out);

  const std::string socket = " --soiam-socket " + d.socket();
  ASSERT_EQ(quadcrl_run("fly --controller soiam --seconds 30 --gusts 0.05 --seed 5 --json" + socket, out), 0) << file_text(out);
  const json flight = json::parse(file_text(out));
  EXPECT_EQ(flight["soiam"]["steps"], 600);
  EXPECT_EQ(flight["soiam"]["recall_misses"], 0);
  EXPECT_TRUE(flight["left_area_at_s"].is_null());
  EXPECT_LT(flight["absement_x"].get<double>() + flight["absement_y"].get<double>(), 8.0) << flight;

  const long long before = total_nodes(networks(d.socket()));
  const json inputs_before = networks(d.socket())["x"]["inputs"];
  ASSERT_EQ(quadcrl_run("fly --controller soiam --learn-online --start 1.5,0 --seconds 20 --seed 6 --json" + socket, out), 0)
      << file_text(out);
  const json online = json::parse(file_text(out));
  EXPECT_GE(online["soiam"]["takeovers"].get<int>(), 1) << online;
  EXPECT_GT(networks(d.socket())["x"]["inputs"].get<long long>(), inputs_before.get<long long>() + 10);
  EXPECT_GT(total_nodes(networks(d.socket())), before);  // the teacher's lessons far from the target are new
  fs::remove_all(dir);
}

TEST(SoiamFlight, LocalMemoryWaypointsAndBadInput) {
  const fs::path dir = fresh_dir("local");
  fs::create_directories(dir);
  const fs::path out = dir / "out", demo = dir / "demo.csv", memory = dir / "m.soim", waypoints = dir / "wp.csv";
  ASSERT_EQ(quadcrl_run("demo record --seconds 100 --out " + demo.string(), out), 0) << file_text(out);
  ASSERT_EQ(quadcrl_soiam("learn --demo " + demo.string() + " --memory " + memory.string(), out), 0) << file_text(out);
  ASSERT_TRUE(fs::exists(memory));
  std::ofstream(waypoints) << "x_m,y_m,altitude_m,hold_s\n0.5,0,5.1,0\n0.5,0.5,5.1,0\n";
  ASSERT_EQ(quadcrl_run("fly --controller soiam:" + memory.string() + " --waypoints " + waypoints.string() +
                            " --seconds 30 --json --trajectory " + (dir / "t.csv").string(),
                        out),
            0)
      << file_text(out);
  EXPECT_EQ(json::parse(file_text(out))["waypoints_reached"], 2) << file_text(out);
  EXPECT_NE(file_text(dir / "t.csv").find("roll_cmd,pitch_cmd,yaw_rate_cmd,vertical_speed_cmd"), std::string::npos);
  const fs::path adapted = dir / "adapted.soim";
  ASSERT_EQ(quadcrl_run("fly --controller soiam:" + memory.string() + " --learn-online --save-memory " + adapted.string() +
                            " --start 1,1 --seconds 10",
                        out),
            0)
      << file_text(out);
  EXPECT_GT(fs::file_size(adapted), fs::file_size(memory));

  // Bad input: a clear message, exit 2 (or 1 for what is wrong at run time), nothing overwritten.
  EXPECT_EQ(quadcrl_run("demo record --seconds 10", out), 2);
  EXPECT_NE(file_text(out).find("--out"), std::string::npos) << file_text(out);
  EXPECT_EQ(
      quadcrl_run("demo record --pilot joystick --device " + (dir / "js9").string() + " --out " + (dir / "x.csv").string(), out),
      1);
  EXPECT_NE(file_text(out).find("js9"), std::string::npos) << file_text(out);
  const fs::path bad = dir / "bad.csv";
  std::ofstream(bad) << "episode,plane,time_s,ex_m,ey_m,ez_m,roll,pitch,yaw_rate,vertical_speed\n0,xy,0,0,0,0,7,0,0,0\n";
  const std::string memory_before = file_text(memory);
  EXPECT_EQ(quadcrl_soiam("learn --demo " + bad.string() + " --memory " + memory.string(), out), 2);
  EXPECT_NE(file_text(out).find("bad.csv:2: roll"), std::string::npos) << file_text(out);
  EXPECT_EQ(file_text(memory), memory_before);
  EXPECT_EQ(quadcrl_run("fly --controller pid --learn-online", out), 2);
  EXPECT_NE(file_text(out).find("--learn-online needs"), std::string::npos) << file_text(out);
  EXPECT_EQ(quadcrl_run("fly --controller soiam:" + (dir / "none.soim").string(), out), 2);
  EXPECT_NE(file_text(out).find("none.soim"), std::string::npos) << file_text(out);
  EXPECT_EQ(quadcrl_run("fly --controller pid:1,2", out), 2);
  EXPECT_NE(file_text(out).find("KP,KI,KD"), std::string::npos) << file_text(out);
  fs::remove_all(dir);
}

// "N windows (F also fine)" of a `quadcrl soiam learn` report.
std::string windows_learned(const std::string& report) {
  const std::size_t from = report.find("→ "), to = report.find(" into");
  return from == std::string::npos || to == std::string::npos ? "(no report) " + report : report.substr(from, to - from);
}

// A flight longer than one learn request (12,000 samples, 10,000 a request), learned into
// soiamd with a teacher's delay, learns the windows that learning it whole into a file does:
// none lost, none twice, at the request boundary.
TEST(SoiamFlight, LearningOverTheSocketInRequestsLearnsWhatLearningItWholeDoes) {
  const fs::path dir = fresh_dir("batches");
  Soiamd daemon(dir);
  const fs::path out = dir / "out", demo = dir / "demo.csv";
  ASSERT_EQ(quadcrl_run("demo record --seconds 1200 --episode-seconds 600 --out " + demo.string(), out), 0) << file_text(out);
  const std::string learn = "learn --teacher-delay 3 --demo " + demo.string();
  ASSERT_EQ(quadcrl_soiam(learn + " --socket " + daemon.socket(), out), 0) << file_text(out);
  const std::string over_the_socket = windows_learned(file_text(out));
  ASSERT_EQ(quadcrl_soiam(learn + " --memory " + (dir / "whole.soim").string(), out), 0) << file_text(out);
  EXPECT_EQ(over_the_socket, windows_learned(file_text(out)));
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// One writer per memory file: while soiamd holds it, `quadcrl soiam learn --memory` and a
// second soiamd on it are refused, naming soiamd's pid, and the file stays as it was.
TEST(SoiamFlight, ASecondWriterOfAMemoryFileIsRefusedAndChangesNothing) {
  const fs::path dir = fresh_dir("two_writers");
  Soiamd daemon(dir);
  Connection c(daemon.socket());
  ASSERT_TRUE(c.request({{"cmd", "learn"}, {"samples", steady_samples(50, 0.3, 0.2)}}).value("ok", false));
  ASSERT_TRUE(c.request({{"cmd", "save"}}).value("ok", false));
  const std::string saved = file_text(daemon.memory());
  const std::string in_use = "is in use by pid " + std::to_string(daemon.pid());
  const fs::path out = dir / "out", demo = dir / "demo.csv";
  ASSERT_EQ(quadcrl_run("demo record --seconds 20 --out " + demo.string(), out), 0) << file_text(out);
  EXPECT_EQ(quadcrl_soiam("learn --demo " + demo.string() + " --memory " + daemon.memory().string(), out), 1);
  EXPECT_NE(file_text(out).find(in_use), std::string::npos) << file_text(out);
  quadcrl::test::Process second;
  second.start({kSoiamd, "--socket", (dir / "second.sock").string(), "--memory", daemon.memory().string()}, dir / "second.log");
  ASSERT_TRUE(quadcrl::test::exits_within(second.pid(), 10)) << "the second soiamd runs: " << file_text(dir / "second.log");
  const int status = second.wait();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status;
  EXPECT_NE(file_text(dir / "second.log").find(in_use), std::string::npos) << file_text(dir / "second.log");
  EXPECT_EQ(file_text(daemon.memory()), saved);
  EXPECT_TRUE(c.request({{"cmd", "stats"}}).value("ok", false));
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

}  // namespace
