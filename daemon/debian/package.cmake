# The Debian package quadcrl_<version>_amd64.deb (scripts/package runs cpack -G DEB): what
# `cmake --install` puts under /usr, /etc/quadcrl/quadcrld.conf and soiamd.conf as conffiles, dependencies
# from dpkg-shlibdeps on the programs (the Debian packages of the libraries they link) plus
# what the maintainer scripts (postinst, prerm, postrm beside this file) run.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME quadcrl)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "quadcrl maintainers <root@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "quadcopter policies learned by concurrent TRPO, as a service")
set(CPACK_PACKAGE_DESCRIPTION "quadcrld trains quadcopter policies (hover, inverted pole) and MuJoCo tasks with\n serial, synchronous and asynchronous TRPO in forked workers; soiamd learns from\n demonstrations; quadcrl is their client. Socket-activated systemd units, a quadcrl system user.")
# The prefix the package installs to, whatever the build was configured for; DESTDIR staging,
# so that the install script (systemd/install_units.cmake) sees /usr as the prefix.
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_SET_DESTDIR ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser, passwd, init-system-helpers (>= 1.54~)")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "libmujoco-samples, gnuplot-nox")
set(quadcrl_debian_dir ${CMAKE_CURRENT_LIST_DIR})
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/debian/conffiles "/etc/quadcrl/quadcrld.conf\n/etc/quadcrl/soiamd.conf\n")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${quadcrl_debian_dir}/postinst ${quadcrl_debian_dir}/prerm ${quadcrl_debian_dir}/postrm
    ${CMAKE_CURRENT_BINARY_DIR}/debian/conffiles)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
