# The fuzz build (-DQUADCRL_FUZZ=ON, clang): only the request parser, with libFuzzer, ASan
# and UBSan. See test/fuzz/fuzz_request.cpp.
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
add_executable(fuzz_request
  fuzz_request.cpp
  ${PROJECT_SOURCE_DIR}/daemon/common/json_lines.cpp
  ${PROJECT_SOURCE_DIR}/daemon/quadcrld/protocol.cpp
  ${PROJECT_SOURCE_DIR}/workers/jobs/job_spec.cpp
  ${PROJECT_SOURCE_DIR}/workers/jobs/spec_fields.cpp
  ${PROJECT_SOURCE_DIR}/workers/jobs/task_defaults.cpp
  ${PROJECT_SOURCE_DIR}/workers/concurrent/async_update_rule.cpp
)
target_include_directories(fuzz_request PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(fuzz_request PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(fuzz_request PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_request PRIVATE nlohmann_json::nlohmann_json Eigen3::Eigen)
