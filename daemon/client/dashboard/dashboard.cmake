# Included by daemon/client/CMakeLists.txt (the generated source's rule must be in the folder of
# the target that compiles it). quadcrl dashboard: an HTTP server (cpp-httplib, Debian's libcpp-httplib-dev) and its page,
# whose files — with the charting library uPlot, installed from npm by scripts/setup-deps
# (web/package.json, web/package-lock.json) — are embedded into the program at build time.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

set(dashboard_dir ${CMAKE_CURRENT_LIST_DIR})
set(dashboard_web ${dashboard_dir}/web)
set(dashboard_assets
  ${dashboard_web}/src/index.html
  ${dashboard_web}/src/dashboard.css
  ${dashboard_web}/src/dashboard.js
  ${dashboard_web}/node_modules/uplot/dist/uPlot.iife.min.js
  ${dashboard_web}/node_modules/uplot/dist/uPlot.min.css
)
# The build fails rather than making a quadcrl without its documented dashboard command: the
# library is one command away, as every other dependency is.
foreach(asset IN LISTS dashboard_assets)
  if(NOT EXISTS ${asset})
    message(FATAL_ERROR "${asset} is missing: run scripts/setup-deps (it installs the dashboard's npm packages with npm ci in ${dashboard_web})")
  endif()
endforeach()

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
target_link_libraries(quadcrl_client PUBLIC PkgConfig::HTTPLIB)
