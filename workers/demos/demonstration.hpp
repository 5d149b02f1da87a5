// Demonstrations for SOIAM (thesis §3.4.1): time-aligned state–command pairs recorded while
// a pilot flies, as CSV —
//   episode,plane,time_s,ex_m,ey_m,ez_m,roll,pitch,yaw_rate,vertical_speed
// one row per control step; ex, ey, ez the position relative to the target (m; ez the
// altitude above the target altitude), then the AR.Drone command in [−1, 1]. `plane` (xy, z
// or both) says which plane the pilot flew in that episode, and so which networks learn it.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "policy/soiam/data_pool.hpp"

namespace quadcrl::workers {

struct DemoEpisode {
  int episode = 0;
  policy::soiam::Planes plane = policy::soiam::Planes::kBoth;
  std::vector<double> time_s;
  std::vector<policy::soiam::Sample> samples;
  std::vector<float> yaw_rate;  // the pilot's yaw-rate command per sample (recorded, not learned)
};

std::string demonstration_csv_header();
std::string demonstration_csv_rows(const DemoEpisode& episode);
// Throws std::runtime_error naming the file and the line: not a demonstration, a bad field
// (non-finite, out of range, unknown plane), an episode that mixes planes.
std::vector<DemoEpisode> load_demonstration(const std::filesystem::path& csv);

}  // namespace quadcrl::workers
