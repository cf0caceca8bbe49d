# The fuzz targets: the parsers that read untrusted bytes (the cloud codec, PLY and OBJ readers,
# the typed-config path of a job spec, the checkpoint reader), built with clang's libFuzzer, AddressSanitizer and
# UndefinedBehaviorSanitizer (every report aborts). The main build is g++; this is its own
# project, which the main CMakeLists.txt builds as an external project when clang++ is there.
# Run: fuzz/run.sh BUILD/fuzz/fuzz_<target> <target> SECONDS (what `make test` does, briefly).
cmake_minimum_required(VERSION 3.25)
project(reorient_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
if(NOT REORIENT_SOURCE_DIR)
  get_filename_component(REORIENT_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR} DIRECTORY)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Torch REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MINIZIP REQUIRED IMPORTED_TARGET minizip)

set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
set(E ${REORIENT_SOURCE_DIR}/engine)
add_library(reorient_fuzz_engine STATIC
  ${E}/core/config.cpp ${E}/core/error.cpp ${E}/core/fs.cpp ${E}/core/rng.cpp
  ${E}/geometry/point_cloud.cpp ${E}/geometry/mesh.cpp ${E}/geometry/so3.cpp
  ${E}/geometry/ply.cpp ${E}/geometry/cloud_codec.cpp ${E}/assets/obj_loader.cpp)
target_include_directories(reorient_fuzz_engine PUBLIC ${REORIENT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(reorient_fuzz_engine PUBLIC REORIENT_VERSION="fuzz")
target_compile_options(reorient_fuzz_engine PUBLIC ${SANITIZE} -fsanitize=fuzzer-no-link)
target_link_libraries(reorient_fuzz_engine PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                      ${OpenCV_LIBS})
target_link_options(reorient_fuzz_engine PUBLIC ${SANITIZE})

foreach(t cloud_codec ply obj config)
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE reorient_fuzz_engine)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()

# The checkpoint reader with libtorch's archive beneath it (libtorch is not instrumented: its
# crashes show, its silent memory errors do not).
add_executable(fuzz_checkpoint ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_checkpoint.cpp
               ${E}/learn/checkpoint.cpp)
target_link_libraries(fuzz_checkpoint PRIVATE reorient_fuzz_engine ${TORCH_LIBRARIES}
                      PkgConfig::MINIZIP)
target_link_options(fuzz_checkpoint PRIVATE -fsanitize=fuzzer)
