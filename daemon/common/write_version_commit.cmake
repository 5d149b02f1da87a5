# Run at every build (cmake -P): writes OUTPUT, a header defining QUADCRL_GIT_COMMIT as
# `git describe` of SOURCE_DIR ("unknown" outside a git checkout or without git), and rewrites
# it only when that changed, so that an unchanged tree rebuilds nothing.
set(commit unknown)
if(GIT_EXECUTABLE)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --abbrev=12
                  WORKING_DIRECTORY ${SOURCE_DIR} OUTPUT_VARIABLE described
                  OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE described_status ERROR_QUIET)
  if(described_status EQUAL 0 AND described)
    set(commit ${described})
  endif()
endif()
set(text "#define QUADCRL_GIT_COMMIT \"${commit}\"\n")
if(EXISTS ${OUTPUT})
  file(READ ${OUTPUT} old)
endif()
if(NOT old STREQUAL text)
  file(WRITE ${OUTPUT} "${text}")
endif()
