#include "workers/demos/demonstration.hpp"

#include <sstream>
#include <stdexcept>

#include "sim/csv.hpp"

namespace quadcrl::workers {

namespace {

using policy::soiam::Planes;
using policy::soiam::Sample;

constexpr const char* kHeader = "episode,plane,time_s,ex_m,ey_m,ez_m,roll,pitch,yaw_rate,vertical_speed";
constexpr double kMaxPosition_m = 100.0;

struct Row {
  int episode;
  Planes plane;
  double time_s;
  Sample sample;
  float yaw_rate;
};

double field_number(const std::string& text, double low, double high, const char* name) {
  const double v = sim::parse_finite(text, name);
  if (v < low || v > high) {
    std::ostringstream message;
    message << name << " " << text << " is outside [" << low << ", " << high << "]";
    throw std::invalid_argument(message.str());
  }
  return v;
}

Row parse_row(const std::string& line) {
  const std::vector<std::string> f = sim::split_fields(line);
  if (f.size() != 10) throw std::invalid_argument("expected 10 fields, found " + std::to_string(f.size()));
  Row r;
  r.episode = static_cast<int>(field_number(f[0], 0, 1e9, "episode"));
  r.plane = policy::soiam::parse_planes(f[1]);
  r.time_s = field_number(f[2], 0, 1e9, "time_s");
  auto position = [&](int k, const char* name) {
    return static_cast<float>(field_number(f[k], -kMaxPosition_m, kMaxPosition_m, name));
  };
  auto command = [&](int k, const char* name) { return static_cast<float>(field_number(f[k], -1, 1, name)); };
  r.sample = {position(3, "ex_m"), position(4, "ey_m"), position(5, "ez_m"),
              command(6, "roll"),  command(7, "pitch"), command(9, "vertical_speed")};
  r.yaw_rate = command(8, "yaw_rate");
  return r;
}

}  // namespace

std::string demonstration_csv_header() { return std::string(kHeader) + "\n"; }

std::string demonstration_csv_rows(const DemoEpisode& e) {
  std::ostringstream csv;
  csv.precision(7);
  for (std::size_t k = 0; k < e.samples.size(); ++k) {
    const Sample& s = e.samples[k];
    csv << e.episode << ',' << policy::soiam::planes_name(e.plane) << ',' << e.time_s[k] << ',' << s.ex << ',' << s.ey << ','
        << s.ez << ',' << s.roll << ',' << s.pitch << ',' << e.yaw_rate[k] << ',' << s.vertical << '\n';
  }
  return csv.str();
}

std::vector<DemoEpisode> load_demonstration(const std::filesystem::path& path) {
  std::vector<DemoEpisode> episodes;
  sim::read_csv_rows(path, kHeader, "a demonstration", [&](const std::string& line) {
    const Row r = parse_row(line);
    if (episodes.empty() || episodes.back().episode != r.episode) episodes.push_back({r.episode, r.plane, {}, {}, {}});
    DemoEpisode& e = episodes.back();
    if (e.plane != r.plane) throw std::invalid_argument("episode " + std::to_string(r.episode) + " mixes planes");
    e.time_s.push_back(r.time_s);
    e.samples.push_back(r.sample);
    e.yaw_rate.push_back(r.yaw_rate);
  });
  if (episodes.empty()) throw std::runtime_error(path.string() + " holds no samples");
  return episodes;
}

}  // namespace quadcrl::workers
