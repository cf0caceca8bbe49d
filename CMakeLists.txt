cmake_minimum_required(VERSION 3.25)
project(reorient VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(REORIENT_BUILD_TESTS "Build the unit and integration tests" ON)
option(REORIENT_WITH_CUDA "Build the CUDA kernels when libtorch has CUDA" OFF)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# --- dependencies (all Debian 12 packages; scripts/setup.sh installs them) ---------------------
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Torch REQUIRED)
# at::parallel_for and at::parallel_reduce are header templates that run their body serially
# unless the including file is compiled with OpenMP (ATen/ParallelOpenMP.h tests _OPENMP), so
# every target is built with it: the same libgomp that Debian's libtorch already links.
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# minizip (zlib's): checkpoints are zip archives, checked before libtorch reads them.
pkg_check_modules(MINIZIP REQUIRED IMPORTED_TARGET minizip)
find_library(REORIENT_EGL_LIB EGL REQUIRED)
find_library(REORIENT_GLES_LIB GLESv2 REQUIRED)
# Bullet (Debian libbullet-dev: single-precision libraries; the -float64 ones exist too).
find_package(Bullet REQUIRED)
set(REORIENT_BULLET_INCLUDE /usr/include/bullet)
set(REORIENT_BULLET_LIBS BulletDynamics BulletCollision LinearMath)
# PCL (Debian libpcl-dev) for the registration baselines' pose estimator (engine/perception/):
# only its registration stack is linked, not the visualisation libraries its config lists.
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search features registration filters)
set(REORIENT_PCL_LIBS ${PCL_REGISTRATION_LIBRARIES} ${PCL_FEATURES_LIBRARIES} ${PCL_FILTERS_LIBRARIES}
    ${PCL_SAMPLE_CONSENSUS_LIBRARIES} ${PCL_SEARCH_LIBRARIES} ${PCL_KDTREE_LIBRARIES}
    ${PCL_OCTREE_LIBRARIES} ${PCL_COMMON_LIBRARIES} FLANN::FLANN)

# --- the engine: one static library per module, dependencies pointing one way ---------------
# Dependencies point one way (docs/architecture.md): core <- geometry <- plot <- assets <- render,
# sim <- scene; geometry <- nn <- learn <- eval (with sim) <- diagnostics; jobs on top of all.
# No HTTP, no SQL in engine/.
include(cmake/ReorientModule.cmake)
reorient_module(core DEPS Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads OpenMP::OpenMP_CXX)
target_compile_definitions(reorient_core PUBLIC REORIENT_VERSION="${PROJECT_VERSION}")
reorient_module(geometry DEPS reorient_core)
reorient_module(assets DEPS reorient_geometry reorient_plot ${OpenCV_LIBS})
reorient_module(plot DEPS reorient_core ${OpenCV_LIBS})
reorient_module(perception DEPS reorient_assets ${REORIENT_PCL_LIBS})
target_include_directories(reorient_perception PRIVATE ${PCL_INCLUDE_DIRS})
reorient_module(nn DEPS reorient_geometry ${TORCH_LIBRARIES})
# The per-cloud kernels (engine/nn/cloud_kernels.h) are built once per ISA path inside the file;
# FPS and ball query must round their distances as the scalar reference does (no FMA
# contraction). -Wno-psabi: the vector types of the AVX paths in the baseline's ABI (the bodies
# are always inlined, so no call crosses it).
set_source_files_properties(engine/nn/cloud_kernels_points.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi")
set_source_files_properties(engine/nn/cloud_kernels_mlp.cpp PROPERTIES COMPILE_OPTIONS "-Wno-psabi")
# The point sensor's projection kernel (engine/scene/point_sensor.cpp): the same pixels on every path.
set_source_files_properties(engine/scene/point_sensor.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-Wno-psabi")
reorient_module(render DEPS reorient_assets reorient_plot ${REORIENT_EGL_LIB} ${REORIENT_GLES_LIB})
reorient_module(sim DEPS reorient_assets ${REORIENT_BULLET_LIBS} ${TORCH_LIBRARIES})
get_target_property(_sim_type reorient_sim TYPE)
if(_sim_type STREQUAL "INTERFACE_LIBRARY")
  target_include_directories(reorient_sim INTERFACE ${REORIENT_BULLET_INCLUDE})
else()
  target_include_directories(reorient_sim PUBLIC ${REORIENT_BULLET_INCLUDE})
endif()
reorient_module(learn DEPS reorient_nn reorient_assets reorient_plot PkgConfig::MINIZIP)
reorient_module(eval DEPS reorient_learn reorient_sim)
reorient_module(diagnostics DEPS reorient_eval)
reorient_module(scene DEPS reorient_render reorient_sim)
reorient_module(jobs DEPS reorient_eval reorient_diagnostics reorient_scene reorient_perception)
# libtorch's headers, parsed once (engine/pch.h) for the modules whose files include them. The
# hand-vectorised kernels, compiled with their own floating-point options, parse theirs.
add_library(reorient_engine_pch OBJECT ${CMAKE_SOURCE_DIR}/engine/pch.cpp)
target_link_libraries(reorient_engine_pch PRIVATE reorient_core ${TORCH_LIBRARIES})
target_precompile_headers(reorient_engine_pch PRIVATE ${CMAKE_SOURCE_DIR}/engine/pch.h)
set_source_files_properties(engine/nn/cloud_kernels_points.cpp engine/nn/cloud_kernels_mlp.cpp
                            engine/scene/point_sensor.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
foreach(m nn learn eval diagnostics scene sim jobs)
  target_precompile_headers(reorient_${m} REUSE_FROM reorient_engine_pch)
  target_compile_options(reorient_${m} PRIVATE -Winvalid-pch)
endforeach()
add_library(reorient_engine INTERFACE)
target_link_libraries(reorient_engine INTERFACE reorient_jobs)

# --- server + CLI: the one binary ---------------------------------------------------------------
file(GLOB REORIENT_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/server/*.cpp)
list(FILTER REORIENT_SERVER_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(reorient_server STATIC ${REORIENT_SERVER_SOURCES})
target_link_libraries(reorient_server PUBLIC reorient_bench reorient_engine ${TORCH_LIBRARIES} PkgConfig::HTTPLIB SQLite::SQLite3)
target_compile_definitions(reorient_server PUBLIC
  REORIENT_WEB_DIR="${CMAKE_SOURCE_DIR}/web")

file(GLOB REORIENT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cpp)
add_library(reorient_bench STATIC ${REORIENT_BENCH_SOURCES})
target_link_libraries(reorient_bench PUBLIC reorient_engine ${TORCH_LIBRARIES})
target_compile_definitions(reorient_bench PRIVATE REORIENT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_precompile_headers(reorient_bench REUSE_FROM reorient_engine_pch)
target_compile_options(reorient_bench PRIVATE -Winvalid-pch)

add_executable(reorient server/main.cpp)
target_link_libraries(reorient PRIVATE reorient_server reorient_bench)

# --- tests --------------------------------------------------------------------------------------
if(REORIENT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(cmake/ReorientTest.cmake)
  file(GLOB REORIENT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/*/*_test.cpp)
  foreach(src ${REORIENT_TEST_SOURCES})
    reorient_add_test(${src})
  endforeach()
  # The dashboard: unit tests of its modules and browser tests (Debian's Chromium driven by
  # playwright-core) against a real `reorient serve`.
  find_program(REORIENT_NPM npm REQUIRED)
  add_test(NAME browser.dashboard
           COMMAND ${REORIENT_NPM} --prefix ${CMAKE_SOURCE_DIR}/web test)
  set_tests_properties(browser.dashboard PROPERTIES TIMEOUT 600
    ENVIRONMENT "REORIENT_BINARY=$<TARGET_FILE:reorient>")
  # The parsers of untrusted bytes under libFuzzer + ASan + UBSan (fuzz/CMakeLists.txt, built with
  # clang++ as its own project): each regression input replayed, then a short fuzz run from the
  # seed corpus (REORIENT_FUZZ_SECONDS per target; fuzz/run.sh runs longer ones by hand).
  find_program(REORIENT_CLANGXX NAMES clang++ clang++-14)
  set(REORIENT_FUZZ_SECONDS 10 CACHE STRING "seconds of fuzzing per parser in ctest")
  if(REORIENT_CLANGXX)
    include(ExternalProject)
    ExternalProject_Add(reorient_fuzzers
      SOURCE_DIR ${CMAKE_SOURCE_DIR}/fuzz
      BINARY_DIR ${CMAKE_BINARY_DIR}/fuzz
      CMAKE_ARGS -DCMAKE_CXX_COMPILER=${REORIENT_CLANGXX} -DREORIENT_SOURCE_DIR=${CMAKE_SOURCE_DIR}
      INSTALL_COMMAND ""
      BUILD_ALWAYS ON)
    foreach(t cloud_codec ply obj config checkpoint)
      add_test(NAME fuzz.${t} COMMAND ${CMAKE_SOURCE_DIR}/fuzz/run.sh
               ${CMAKE_BINARY_DIR}/fuzz/fuzz_${t} ${t} ${REORIENT_FUZZ_SECONDS})
      set_tests_properties(fuzz.${t} PROPERTIES TIMEOUT 300)
    endforeach()
  else()
    message(STATUS "clang++ not found: the fuzz tests (fuzz/) are not built")
  endif()
endif()
