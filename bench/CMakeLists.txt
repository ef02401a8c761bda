# Benchmarks: one folder per component; each prints its figures as ratios against a baseline
# measured in the same run. Latest outputs are committed under docs/. A folder is built when
# the component it measures is (see FDP_ONLY and the LibTorch check).
set(fdp_bench_needs_policy policy)
set(fdp_bench_needs_sim sim)
set(fdp_bench_needs_transport transport)
set(fdp_bench_needs_learner learner)
set(fdp_bench_needs_graph router_service)
set(fdp_bench_needs_multihost router_service)
set(fdp_bench_needs_soak launch_test_support)
foreach(dir policy sim transport learner graph multihost soak)
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    continue()
  endif()
  if(NOT TARGET fdp::${fdp_bench_needs_${dir}})
    continue()
  endif()
  add_subdirectory(${dir})
endforeach()
