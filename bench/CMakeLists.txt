# Benchmarks: one folder per component; each prints its figures as ratios against a baseline
# measured in the same run. Latest outputs are committed under docs/.
set(FDP_BENCH_TORCH_DIRS policy learner graph)
foreach(dir policy sim transport learner graph)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    continue()
  endif()
  if(dir IN_LIST FDP_BENCH_TORCH_DIRS AND NOT Torch_FOUND)
    continue()
  endif()
  add_subdirectory(${dir})
endforeach()
