# reorient_add_test(tests/<module>/<name>_test.cpp): one GoogleTest executable per test file,
# registered with ctest as <module>.<name>. Tests find ../shared through REORIENT_SHARED_DIR and
# skip when it is absent; the `reorient` binary through REORIENT_BINARY.
#
# The tests of the modules that link libtorch reuse one precompiled header (tests/pch.h), built
# by reorient_test_pch with the same flags and definitions: parsing libtorch's headers was most
# of each of those tests' compile time.
set(REORIENT_TORCH_TEST_MODULES nn sim learn eval diagnostics scene jobs cli server)

function(reorient_test_definitions target)
  target_compile_definitions(${target} PRIVATE
    REORIENT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    REORIENT_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared"
    REORIENT_BINARY="$<TARGET_FILE:reorient>")
endfunction()

add_executable(reorient_test_pch ${CMAKE_SOURCE_DIR}/tests/pch_main.cpp)
target_link_libraries(reorient_test_pch PRIVATE reorient_core ${TORCH_LIBRARIES} GTest::gtest)
reorient_test_definitions(reorient_test_pch)
target_precompile_headers(reorient_test_pch PRIVATE ${CMAKE_SOURCE_DIR}/tests/pch.h)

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
  reorient_test_definitions(${target})
  if(module IN_LIST REORIENT_TORCH_TEST_MODULES)
    target_precompile_headers(${target} REUSE_FROM reorient_test_pch)
    target_compile_options(${target} PRIVATE -Winvalid-pch)
  endif()
  if(module STREQUAL "cli" OR module STREQUAL "server")
    add_dependencies(${target} reorient)
  endif()
  add_test(NAME ${module}.${name} COMMAND ${target} WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(${module}.${name} PROPERTIES TIMEOUT 900 ENVIRONMENT "OMP_NUM_THREADS=2;OMP_WAIT_POLICY=PASSIVE")
endfunction()
