# Run by `cmake --install` (and CPack): installs the files whose place or content depends on
# the prefix installed to, which is known only now (the .deb installs to /usr a build
# configured for /usr/local):
#   - the units of daemon/systemd/, their /usr/local paths rewritten to the prefix
#     (the configuration to SYSCONFDIR), into PREFIX/lib/systemd/system;
#   - the example configurations into SYSCONFDIR/quadcrl (/etc for the prefix /usr, as
#     GNUInstallDirs has it, else PREFIX/etc) unless a configuration is there already: an
#     admin's edits survive a reinstall (the package's dpkg treats it as a conffile).
# quadcrl_systemd_dir, quadcrl_config_files and quadcrl_staged_units_dir (in the build tree)
# are set by daemon/CMakeLists.txt.
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(sysconfdir /etc)
else()
  set(sysconfdir ${CMAKE_INSTALL_PREFIX}/etc)
endif()

set(staged ${quadcrl_staged_units_dir})
file(MAKE_DIRECTORY ${staged})
foreach(unit quadcrld.service quadcrld.socket soiamd.service soiamd.socket)
  file(READ ${quadcrl_systemd_dir}/${unit} text)
  string(REPLACE "/usr/local/etc/" "${sysconfdir}/" text "${text}")
  string(REPLACE "/usr/local/" "${CMAKE_INSTALL_PREFIX}/" text "${text}")
  file(WRITE ${staged}/${unit} "${text}")
  file(INSTALL ${staged}/${unit} DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/systemd/system)
endforeach()
foreach(config ${quadcrl_config_files})
  get_filename_component(name ${config} NAME)
  if(EXISTS "$ENV{DESTDIR}${sysconfdir}/quadcrl/${name}")
    message(STATUS "Kept: $ENV{DESTDIR}${sysconfdir}/quadcrl/${name}")
  else()
    file(INSTALL ${config} DESTINATION ${sysconfdir}/quadcrl)
  endif()
endforeach()
