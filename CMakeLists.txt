cmake_minimum_required(VERSION 3.25)
project(fdp VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# FDP_SANITIZE=ON: everything under AddressSanitizer and UndefinedBehaviorSanitizer
# (tests/sanitize.sh); undefined behaviour is not recovered from, so it fails the test.
option(FDP_SANITIZE "build with -fsanitize=address,undefined" OFF)
if(FDP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(FdpHelpers)
include(GoogleTest)
enable_testing()

find_package(Threads REQUIRED)
find_package(spdlog REQUIRED)
find_package(Protobuf REQUIRED)
find_package(GTest REQUIRED)

# Components that need LibTorch build only when it is found, so a robot-side host
# (simulation worker only) can build without it.
find_package(Torch QUIET)

add_subdirectory(common)
add_subdirectory(proto)
# Component folders in dependency order; each is a library plus (for processes) a thin main.
set(FDP_TORCH_DIRS policy learner actor router_service)
# FDP_ONLY (optional, a ;-list of folders) restricts the build to those components.
set(FDP_ONLY "" CACHE STRING "build only these component folders (empty: all)")
foreach(dir data report idl transport sim_worker policy learner actor router_service deploy)
  if(NOT EXISTS ${PROJECT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    continue()
  endif()
  if(FDP_ONLY AND NOT dir IN_LIST FDP_ONLY)
    continue()
  endif()
  if(dir IN_LIST FDP_TORCH_DIRS AND NOT Torch_FOUND)
    message(STATUS "fdp: LibTorch not found, skipping ${dir}/")
    continue()
  endif()
  add_subdirectory(${dir})
endforeach()
# cmake --install BUILD --prefix P: the programs in P/bin, the data they read in P/share/fdp
# (task specs, DDS profiles: found there relative to the program, common/paths.h), the configs
# and graph files beside them.
foreach(program fdp_sim fdp_learner fdp_actor fdp_router fdp_ctl fdp_launch)
  if(TARGET ${program})
    install(TARGETS ${program} RUNTIME DESTINATION bin)
  endif()
endforeach()
install(DIRECTORY sim_worker/tasks/ DESTINATION share/fdp/tasks)
install(DIRECTORY deploy/dds/ DESTINATION share/fdp/dds FILES_MATCHING PATTERN "*.xml")
install(DIRECTORY learner/configs/ DESTINATION share/fdp/configs)
install(DIRECTORY deploy/graphs/ DESTINATION share/fdp/graphs)
install(FILES LICENSE README.md DESTINATION share/doc/fdp)

add_subdirectory(tests)
if(EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
