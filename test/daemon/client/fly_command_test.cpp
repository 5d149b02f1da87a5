// `quadcrl fly` end to end: the real binary, its JSON and its exit codes.
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test/daemon/process_helpers.hpp"

namespace {

struct CommandRun {
  int exit_code;
  std::string output;  // stdout and stderr
};

CommandRun quadcrl(const std::string& args) {
  const std::string command = std::string(QUADCRL_BINARY_DIR) + "/bin/quadcrl " + args + " 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(::popen(command.c_str(), "r"), ::pclose);
  std::string out;
  char buffer[4096];
  while (const std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe.get())) out.append(buffer, n);
  const int status = ::pclose(pipe.release());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

nlohmann::json fly_json(const std::string& controller) {
  const CommandRun r = quadcrl("fly --task hover --controller " + controller + " --seconds 40 --wind 0.4,0,0 --seed 1 --json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return nlohmann::json::parse(r.output);
}

double absement_sum(const nlohmann::json& j) { return j["absement_x"].get<double>() + j["absement_y"].get<double>(); }

TEST(FlyCommand, JsonHasExactlyTheDocumentedFields) {
  const nlohmann::json j = fly_json("pid");
  for (const char* field : {"survived_s", "left_area_at_s", "absement_x", "absement_y", "stability_x", "stability_y", "sigma_x",
                            "sigma_y", "episode_return"})
    EXPECT_TRUE(j.contains(field)) << field;
  EXPECT_EQ(j.size(), 9u) << j.dump();
  EXPECT_TRUE(j["left_area_at_s"].is_null());
  EXPECT_TRUE(j["absement_x"].is_number());
}

// The acceptance figures: PID holds the hover in wind, no control drifts far away,
// the AR.Drone's on-board hover survives but wanders more than PID.
TEST(FlyCommand, BaselinesRankAsInTheThesis) {
  const nlohmann::json pid = fly_json("pid"), none = fly_json("none"), onboard = fly_json("onboard");
  EXPECT_DOUBLE_EQ(pid["survived_s"].get<double>(), 40.0);
  EXPECT_LT(absement_sum(pid), 1.0);
  EXPECT_GT(absement_sum(none), 20.0);
  EXPECT_FALSE(none["left_area_at_s"].is_null());
  EXPECT_DOUBLE_EQ(onboard["survived_s"].get<double>(), 40.0);
  EXPECT_GT(absement_sum(onboard), absement_sum(pid));
}

TEST(FlyCommand, CvodeBackendAgreesWithOde) {
  const CommandRun r = quadcrl("fly --controller pid --seconds 10 --wind 0.4,0,0 --gusts 0.1 --seed 2 --physics cvode --json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const CommandRun o = quadcrl("fly --controller pid --seconds 10 --wind 0.4,0,0 --gusts 0.1 --seed 2 --physics ode --json");
  const double a = absement_sum(nlohmann::json::parse(r.output)), b = absement_sum(nlohmann::json::parse(o.output));
  EXPECT_NEAR(a, b, 0.01 * b);
}

TEST(FlyCommand, BadInputGetsAClearErrorAndExitCode) {
  CommandRun r = quadcrl("fly --task hoover");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--task: 'hoover' is not one of hover | pole | pole-free"), std::string::npos) << r.output;
  r = quadcrl("fly --task pole --physics cvode");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("no pole"), std::string::npos) << r.output;
  r = quadcrl("fly --wind 1,2");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--wind"), std::string::npos) << r.output;
  r = quadcrl("fly --seconds -3");
  EXPECT_NE(r.exit_code, 0);
  r = quadcrl("fly --wind nan,0,0");
  EXPECT_NE(r.exit_code, 0);
}

// A file named as a checkpoint or memory that is missing or another file is bad input (2).
TEST(FlyCommand, AFileThatIsNoCheckpointOrMemoryIsBadInput) {
  const auto dir = quadcrl::test::fresh_dir("quadcrl_fly_bad_files");
  std::filesystem::create_directories(dir);
  const std::string demo = (dir / "demo.csv").string();
  std::ofstream(demo) << "t,x\n0,1\n";
  for (const std::string& args : {"fly --controller policy:" + demo, "fly --controller policy:" + (dir / "missing.qcrl").string(),
                                  "fly --controller soiam:" + demo, "eval --task hover --checkpoint " + demo}) {
    const CommandRun r = quadcrl(args + " --seconds 1");
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find(dir.string()), std::string::npos) << args << ": " << r.output;
  }
  std::filesystem::remove_all(dir);
}

TEST(FlyCommand, WritesTrajectoryAndPlot) {
  const auto dir = std::filesystem::temp_directory_path() / ("quadcrl_fly_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto csv = dir / "t.csv", png = dir / "p.png";
  const CommandRun r = quadcrl("fly --seconds 5 --trajectory " + csv.string() + " --plot " + png.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("time_s,x_m,y_m,altitude_m", 0), 0u);
  int rows = 0;
  for (std::string line; std::getline(in, line);) ++rows;
  EXPECT_EQ(rows, 101);  // 5 s at 20 Hz plus t = 0
  std::ifstream image(png, std::ios::binary);
  char magic[4] = {};
  image.read(magic, 4);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 2) << "temporary files left behind";
  std::filesystem::remove_all(dir);
}

// Fig. 5.5 needs the pole's top: on the pole task it rides 1.15 m (the pole's length) above
// the quadcopter's body and within a pole length of it horizontally.
TEST(FlyCommand, PoleTaskTrajectoryCarriesThePoleTop) {
  const auto csv = std::filesystem::temp_directory_path() / ("quadcrl_fly_pole_" + std::to_string(::getpid()) + ".csv");
  const CommandRun r = quadcrl("fly --task pole --seconds 0.5 --trajectory " + csv.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(csv);
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  std::filesystem::remove(csv);
  EXPECT_NE(header.find(",reward,pole_top_x_m,pole_top_y_m,pole_top_altitude_m"), std::string::npos) << header;
  std::vector<double> v;
  std::stringstream row(first);
  for (std::string cell; std::getline(row, cell, ',');) v.push_back(std::stod(cell));
  ASSERT_EQ(v.size(), 16u) << first;
  const double quad_x = v[1], quad_y = v[2], quad_altitude = v[3], top_x = v[13], top_y = v[14], top_altitude = v[15];
  EXPECT_GT(top_altitude - quad_altitude, 0.9);
  EXPECT_LT(top_altitude - quad_altitude, 1.3);
  EXPECT_LT(std::hypot(top_x - quad_x, top_y - quad_y), 0.5);
}

}  // namespace
