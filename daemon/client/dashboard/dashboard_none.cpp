// A quadcrl built without the dashboard (QUADCRL_DASHBOARD=OFF): `quadcrl dashboard` says so.
#include <stdexcept>

#include "daemon/client/dashboard/dashboard_command.hpp"

namespace quadcrl::daemon {

void add_dashboard_command(CLI::App& app) {
  CLI::App* command = app.add_subcommand("dashboard", "The live dashboard (not in this build: QUADCRL_DASHBOARD=OFF)");
  command->allow_extras();
  command->callback([] {
    throw std::runtime_error(
        "this quadcrl was built without the dashboard (QUADCRL_DASHBOARD=OFF): install libcpp-httplib-dev "
        "and the dashboard's npm packages (scripts/setup-deps) and build it again");
  });
}

}  // namespace quadcrl::daemon
