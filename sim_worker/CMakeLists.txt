# fdp::sim: the MuJoCo task suite, environments, scripted demonstrators, episode runner,
# OSMesa rendering and video; fdp_sim: its CLI. No LibTorch here.
# Debian's mujocoConfig.cmake names /usr/include/libqhull_r (libqhull-dev) among its include
# directories, which MuJoCo's headers do not need; find the library directly instead.
find_path(FDP_MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(FDP_MUJOCO_LIBRARY NAMES mujoco REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
# OSMesa is dlopen()ed by the renderer on first use (its header is needed at build time).
find_path(FDP_OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)

fdp_library(sim
  SOURCES task.cc env.cc vec_env.cc omp_env.cc evaluate.cc scripted.cc chunking.cc runner.cc renderer.cc suite.cc video.cc collect.cc
  DEPS fdp::common fdp::proto fdp::data fdp::report ${FDP_MUJOCO_LIBRARY} OpenMP::OpenMP_CXX
  PRIVATE_DEPS ${CMAKE_DL_LIBS} ${OpenCV_LIBS})
target_include_directories(fdp_sim_lib PUBLIC ${FDP_MUJOCO_INCLUDE_DIR} PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(fdp_sim_lib PRIVATE
  FDP_SOURCE_TASKS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tasks")

# fdp::sim_remote: the router-backed policy (actions from fdp_router over DDS). Still no LibTorch.
if(TARGET fdp::transport)
  fdp_library(sim_remote
    SOURCES remote/router_policy.cc remote/router_eval.cc remote/episode_worker.cc
    DEPS fdp::sim fdp::transport)
endif()

fdp_executable(fdp_sim
  SOURCES main.cc cli/tasks.cc cli/collect.cc cli/replay.cc cli/eval.cc
  DEPS fdp::sim)
if(TARGET fdp::sim_remote)
  target_sources(fdp_sim PRIVATE cli/worker.cc)
  target_link_libraries(fdp_sim PRIVATE fdp::sim_remote)
  target_compile_definitions(fdp_sim PRIVATE FDP_SIM_HAS_ROUTER=1)
endif()
