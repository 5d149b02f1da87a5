// The demonstration CSV: a round trip, and errors that name the line and the field.
#include "workers/demos/demonstration.hpp"

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "test/workers/demos/demo_rig.hpp"

namespace quadcrl::workers {
namespace {

using testing::record;

std::filesystem::path temp_file(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / name;
  std::ofstream(p) << text;
  return p;
}

TEST(Demonstration, CsvRoundTripAndErrorsNamingTheLine) {
  const auto episodes = record(20);
  std::string csv = demonstration_csv_header();
  for (const auto& e : episodes) csv += demonstration_csv_rows(e);
  const auto back = load_demonstration(temp_file("demo_ok.csv", csv));
  ASSERT_EQ(back.size(), episodes.size());
  EXPECT_EQ(back[1].plane, episodes[1].plane);
  ASSERT_EQ(back[1].samples.size(), episodes[1].samples.size());
  EXPECT_NEAR(back[1].samples[7].ex, episodes[1].samples[7].ex, 1e-6);
  EXPECT_NEAR(back[1].samples[7].pitch, episodes[1].samples[7].pitch, 1e-6);
  std::string windows;  // the same file saved with "\r\n" line ends
  for (const char c : csv) c == '\n' ? windows += "\r\n" : windows += c;
  const auto back_from_windows = load_demonstration(temp_file("demo_crlf.csv", windows));
  ASSERT_EQ(back_from_windows.size(), episodes.size());
  EXPECT_EQ(back_from_windows[1].samples.size(), episodes[1].samples.size());
  EXPECT_EQ(back_from_windows[1].samples[7].vertical, back[1].samples[7].vertical);

  const auto expect_error = [](const std::string& name, const std::string& text, const std::string& part) {
    try {
      load_demonstration(temp_file(name, text));
      ADD_FAILURE() << name << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  const std::string header = demonstration_csv_header();
  expect_error("demo_header.csv", "time,x\n", "not a demonstration");
  expect_error("demo_range.csv", header + "0,xy,0,0,0,0,1.5,0,0,0\n", ":2: roll");
  expect_error("demo_nan.csv", header + "0,xy,0,0,0,0,0,0,0,0\n0,xy,0,nan,0,0,0,0,0,0\n", ":3: ex_m");
  expect_error("demo_plane.csv", header + "0,up,0,0,0,0,0,0,0,0\n", "unknown plane");
  expect_error("demo_mixed.csv", header + "0,xy,0,0,0,0,0,0,0,0\n0,z,0,0,0,0,0,0,0,0\n", "mixes planes");
  expect_error("demo_fields.csv", header + "0,xy,0,0,0\n", "10 fields");
  expect_error("demo_empty.csv", header, "no samples");
}

}  // namespace
}  // namespace quadcrl::workers
