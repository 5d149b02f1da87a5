// The dashboard's page, script, style sheet and charting library (uPlot), embedded into the
// program at build time (daemon/client/dashboard/embed_assets.cmake turns web/ into a
// generated source), so nothing is fetched at run time.
#pragma once

#include <span>
#include <string_view>

namespace quadcrl::daemon {

struct DashboardAsset {
  std::string_view name;          // "index.html", "uPlot.min.css", ...
  std::string_view content_type;  // "text/html; charset=utf-8", ...
  std::string_view body;
};

std::span<const DashboardAsset> dashboard_assets();

}  // namespace quadcrl::daemon
