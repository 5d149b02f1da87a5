# The example environment plugin: a shared library loaded at run time (--task plugin:PATH).
# It needs only the headers sim/env.hpp and sim/plugins/env_plugin.hpp, not quadcrl's libraries.
add_library(quadcrl_point_mass MODULE point_mass.cpp)
target_include_directories(quadcrl_point_mass PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(quadcrl_point_mass PROPERTIES PREFIX "lib")
