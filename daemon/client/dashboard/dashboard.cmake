# Included by daemon/client/CMakeLists.txt (the generated source's rule must be in the folder of
# the target that compiles it). quadcrl dashboard: an HTTP server (Boost.Beast) and its page,
# whose files — with the charting library uPlot, installed from npm by scripts/setup-deps
# (web/package.json, web/package-lock.json) — are embedded into the program at build time.
set(dashboard_dir ${CMAKE_CURRENT_LIST_DIR})
if(NOT QUADCRL_DASHBOARD)  # the top-level CMakeLists.txt found no cpp-httplib (the tests') or no npm packages
  target_sources(quadcrl_client PRIVATE dashboard/dashboard_none.cpp)
  return()
endif()
set(dashboard_web ${dashboard_dir}/web)
set(dashboard_assets
  ${dashboard_web}/src/index.html
  ${dashboard_web}/src/dashboard.css
  ${dashboard_web}/src/dashboard.js
  ${dashboard_web}/node_modules/uplot/dist/uPlot.iife.min.js
  ${dashboard_web}/node_modules/uplot/dist/uPlot.min.css
)

set(dashboard_assets_cpp ${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.cpp)
add_custom_command(
  OUTPUT ${dashboard_assets_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${dashboard_assets_cpp} "-DASSETS=${dashboard_assets}" -P ${dashboard_dir}/embed_assets.cmake
  DEPENDS ${dashboard_assets} ${dashboard_dir}/embed_assets.cmake
  COMMENT "Embedding the dashboard's page and uPlot"
  VERBATIM
)

target_sources(quadcrl_client PRIVATE
  dashboard/dashboard_command.cpp
  dashboard/dashboard_server.cpp
  dashboard/job_events.cpp
  dashboard/job_flight.cpp
  dashboard/request_guard.cpp
  ${dashboard_assets_cpp}
)
target_link_libraries(quadcrl_client PRIVATE Boost::headers)
