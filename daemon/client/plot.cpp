#include "daemon/client/plot.hpp"

#include <sys/wait.h>

#include <cstdio>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "policy/io/atomic_file.hpp"

namespace quadcrl::daemon {

using policy::commit_file;
using policy::temporary_sibling;
using policy::write_file_atomically;

namespace {

// gnuplot strings are single-quoted here; refuse what would break out of them.
std::string quoted(const std::string& s) {
  if (s.find_first_of("'\n\r") != std::string::npos)
    throw std::invalid_argument("plot: a quote or newline in '" + s + "' cannot be passed to gnuplot");
  return "'" + s + "'";
}

std::string flight_data(const sim::Flight& flight) {
  std::ostringstream data;
  data.precision(9);
  for (const auto& s : flight.samples) {
    data << s.time_s << ' ' << s.x_m << ' ' << s.y_m;
    if (s.pole_top) data << ' ' << s.pole_top->x_m << ' ' << s.pole_top->y_m;
    data << '\n';
  }
  return data.str();
}

void run_gnuplot(const std::string& script) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(::popen("gnuplot 2>&1", "w"), ::pclose);
  if (!pipe) throw std::runtime_error("plot: cannot start gnuplot");
  std::fwrite(script.data(), 1, script.size(), pipe.get());
  const int status = ::pclose(pipe.release());
  if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(WIFEXITED(status) && WEXITSTATUS(status) == 127
                                 ? "plot: gnuplot not found; install it with scripts/setup-deps (package gnuplot-nox)"
                                 : "plot: gnuplot failed (its messages are above)");
}

}  // namespace

void plot_flight(const sim::Flight& flight, double half_width_m, const std::string& title, const std::filesystem::path& png) {
  const std::filesystem::path data = temporary_sibling(png).string() + ".dat";
  const std::filesystem::path out = temporary_sibling(png);
  write_file_atomically(data, flight_data(flight));

  const double w = half_width_m;
  const bool pole = !flight.samples.empty() && flight.samples.front().pole_top;
  std::ostringstream gp;
  gp << "set terminal pngcairo size 900,1100 font 'sans,10' noenhanced\n"
     << "set output " << quoted(out.string()) << "\n"
     << "set multiplot layout 2,1 title " << quoted(title) << "\n"
     << "set size ratio -1\nset grid\nset xlabel 'x (m)'\nset ylabel 'y (m)'\n"
     << "set object 1 rect from " << -w << ',' << -w << " to " << w << ',' << w << " fs empty border rgb '#999999'\n"
     << "plot " << quoted(data.string()) << " using 2:3 with lines lw 1.5 title 'path', "
     << "'' every ::0::0 using 2:3 with points pt 7 ps 1.5 lc rgb '#2ca02c' title 'start', "
     << "'' using 2:3 every ::" << flight.samples.size() - 1 << " with points pt 7 ps 1.5 lc rgb '#d62728' title 'end'"
     << (pole ? ", '' using 4:5 with lines lw 1 dt 2 lc rgb '#ff7f0e' title 'pole top'\n" : "\n")
     << "unset object 1\nset size noratio\nset xlabel 't (s)'\nset ylabel 'position (m)'\n"
     << "plot " << quoted(data.string()) << " using 1:2 with lines lw 1.5 title 'x', '' using 1:3 with lines lw 1.5 title 'y'"
     << (pole ? ", '' using 1:4 with lines lw 1 dt 2 title 'pole top x', '' using 1:5 with lines lw 1 dt 2 title 'pole top y'\n"
              : "\n")
     << "unset multiplot\n";
  try {
    run_gnuplot(gp.str());
  } catch (...) {
    std::filesystem::remove(data);
    std::filesystem::remove(out);
    throw;
  }
  std::filesystem::remove(data);
  commit_file(out, png);
}

}  // namespace quadcrl::daemon
