// PNG plots drawn by gnuplot (Debian's gnuplot-nox, pngcairo terminal).
#pragma once

#include <filesystem>
#include <string>

#include "sim/quadcopter/flight_runner.hpp"

namespace quadcrl::daemon {

// Draws the x–y path (start and end marked, the task's square outlined) above x(t) and
// y(t), like thesis Fig. 5.4 — and on the pole tasks the pole's top beside them, like
// Fig. 5.5 — into `png` (written atomically). Throws std::runtime_error
// when gnuplot is missing or fails, std::invalid_argument for a path gnuplot cannot quote.
void plot_flight(const sim::Flight& flight, double area_half_width_m, const std::string& title, const std::filesystem::path& png);

}  // namespace quadcrl::daemon
