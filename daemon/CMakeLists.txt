# The three programs, one room each, and what they share (daemon/common).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_subdirectory(common)
add_subdirectory(soiamd)
add_subdirectory(quadcrld)
add_subdirectory(client)

install(FILES systemd/quadcrld.service systemd/quadcrld.socket systemd/soiamd.service systemd/soiamd.socket
        DESTINATION lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/docs/protocol.md DESTINATION share/doc/quadcrl)
