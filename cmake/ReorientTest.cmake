# reorient_add_test(tests/<module>/<name>_test.cpp): one GoogleTest executable per test file,
# registered with ctest as <module>.<name>. Tests find ../shared through REORIENT_SHARED_DIR and
# skip when it is absent; the `reorient` binary through REORIENT_BINARY.
function(reorient_add_test src)
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_test$" "" name ${name})
  get_filename_component(dir ${src} DIRECTORY)
  get_filename_component(module ${dir} NAME)
  set(target test_${module}_${name})
  add_executable(${target} ${src})
  # A test of engine/<module> links only that module; tests/cli and tests/server the server.
  if(TARGET reorient_${module})
    target_link_libraries(${target} PRIVATE reorient_${module} GTest::gtest GTest::gtest_main)
  else()
    target_link_libraries(${target} PRIVATE reorient_server GTest::gtest GTest::gtest_main)
  endif()
  target_compile_definitions(${target} PRIVATE
    REORIENT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    REORIENT_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared"
    REORIENT_BINARY="$<TARGET_FILE:reorient>")
  if(module STREQUAL "cli" OR module STREQUAL "server")
    add_dependencies(${target} reorient)
  endif()
  add_test(NAME ${module}.${name} COMMAND ${target} WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(${module}.${name} PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_NUM_THREADS=2;OMP_WAIT_POLICY=PASSIVE")
endfunction()
