# Man pages of the three programs, written by help2man (Debian's help2man; scripts/setup-deps
# installs it) from their --help and --version at build time, so that they never fall behind
# the options. In an empty environment but UTF-8 (the help texts hold dashes), so that the
# defaults they show (socket, state directory) are not the builder's session's; they are
# still those of the builder's user (root: the service's paths). Target man_pages (part of
# all); without help2man it builds none, nor in a sanitizer build (whose programs are for
# the tests, and whose leak reports at exit would fail help2man).
find_program(QUADCRL_HELP2MAN help2man)
if(NOT QUADCRL_HELP2MAN OR QUADCRL_SANITIZE)
  if(NOT QUADCRL_HELP2MAN)
    message(STATUS "help2man not found: no man pages (scripts/setup-deps installs it)")
  endif()
  add_custom_target(man_pages)
  return()
endif()

set(quadcrl_man_name_quadcrl "the quadcrl client: train, evaluate and fly, or submit jobs to quadcrld")
set(quadcrl_man_name_quadcrld "the quadcrl parameter daemon")
set(quadcrl_man_name_soiamd "the quadcrl SOIAM memory service")
set(quadcrl_man_pages "")
foreach(program quadcrl quadcrld soiamd)
  set(page ${CMAKE_CURRENT_BINARY_DIR}/man/${program}.1.gz)
  add_custom_command(OUTPUT ${page}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/man
    COMMAND env -i LC_ALL=C.UTF-8 PATH=/usr/bin:/bin ${QUADCRL_HELP2MAN} --no-info --version-option=--version "--name=${quadcrl_man_name_${program}}"
            --output=${CMAKE_CURRENT_BINARY_DIR}/man/${program}.1 $<TARGET_FILE:${program}>
    COMMAND gzip -9nf ${CMAKE_CURRENT_BINARY_DIR}/man/${program}.1
    DEPENDS ${program}
    COMMENT "help2man: ${program}.1"
    VERBATIM)
  list(APPEND quadcrl_man_pages ${page})
endforeach()
add_custom_target(man_pages ALL DEPENDS ${quadcrl_man_pages})
install(FILES ${quadcrl_man_pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
