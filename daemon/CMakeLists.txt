# The three programs, one room each, and what they share (daemon/common).

add_subdirectory(common)
add_subdirectory(soiamd)
add_subdirectory(quadcrld)
add_subdirectory(client)

# The installed service (FHS paths under the prefix): the units and the example configurations
# (systemd/install_units.cmake), the system user and the state directory (sysusers.d,
# tmpfiles.d), the docs, the man pages and the Debian package — the service parts only with
# systemd (QUADCRL_SYSTEMD).
include(GNUInstallDirs)
if(QUADCRL_SYSTEMD)
  install(CODE "set(quadcrl_systemd_dir \"${CMAKE_CURRENT_SOURCE_DIR}/systemd\")
                set(quadcrl_config_files \"${CMAKE_CURRENT_SOURCE_DIR}/quadcrld/quadcrld.conf;${CMAKE_CURRENT_SOURCE_DIR}/soiamd/soiamd.conf\")
                set(quadcrl_staged_units_dir \"${CMAKE_CURRENT_BINARY_DIR}/installed_units\")")
  install(SCRIPT systemd/install_units.cmake)
  install(FILES systemd/quadcrl.sysusers DESTINATION lib/sysusers.d RENAME quadcrl.conf)
  install(FILES systemd/quadcrl.tmpfiles DESTINATION lib/tmpfiles.d RENAME quadcrl.conf)
endif()
# The README with the docs/ it links (as in the source tree), and the license as the package's
# copyright file.
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/CONTRIBUTING.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR} RENAME copyright)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs FILES_MATCHING PATTERN "*.md" PATTERN "*.png")
include(man_pages.cmake)
if(QUADCRL_SYSTEMD)
  include(debian/package.cmake)
endif()
