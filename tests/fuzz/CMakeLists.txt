# Fuzz targets (see fuzz_target.h). FDP_FUZZ=ON (clang, tests/fuzz/run.sh) builds them as
# libFuzzer binaries; otherwise each links a replay driver and ctest runs it over its corpus.
option(FDP_FUZZ "build the fuzz targets as libFuzzer binaries (clang)" OFF)

function(fdp_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  if(FDP_FUZZ)
    add_executable(fuzz_${name} ${ARG_SOURCES})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${name} ${ARG_SOURCES} replay_main.cc)
    add_test(NAME fuzz.${name}
             COMMAND fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set_tests_properties(fuzz.${name} PROPERTIES TIMEOUT 300 ENVIRONMENT "OMP_NUM_THREADS=1")
  endif()
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  fdp_warnings(fuzz_${name})
endfunction()

# The assembler's source is compiled in directly: the target needs none of the DDS vendors.
find_package(OpenSSL REQUIRED)
fdp_fuzz_target(chunk_assembler
  SOURCES chunk_assembler_fuzz.cc ${PROJECT_SOURCE_DIR}/transport/parameter_stream.cc
          ${PROJECT_SOURCE_DIR}/transport/module_signature.cc
  DEPS fdp::common OpenSSL::Crypto)
# The same with a verifier: versions signed by another key, tampered, moved or replayed.
fdp_fuzz_target(signed_chunks
  SOURCES signed_chunks_fuzz.cc ${PROJECT_SOURCE_DIR}/transport/parameter_stream.cc
          ${PROJECT_SOURCE_DIR}/transport/module_signature.cc
  DEPS fdp::common OpenSSL::Crypto)
fdp_fuzz_target(checkpoint_module SOURCES checkpoint_module_fuzz.cc DEPS fdp::policy)
fdp_fuzz_target(policy_config SOURCES policy_config_fuzz.cc DEPS fdp::policy)
# The request parser's source is compiled in: the target needs no DDS either.
fdp_fuzz_target(action_request
  SOURCES action_request_fuzz.cc ${PROJECT_SOURCE_DIR}/router_service/request.cc
  DEPS fdp::policy)
# The actor's computation, compiled in: no DDS.
fdp_fuzz_target(score_request
  SOURCES score_request_fuzz.cc ${PROJECT_SOURCE_DIR}/actor/score_server.cc
  DEPS fdp::policy)
# Score replies against a step in flight, through the router's reply check: no DDS.
fdp_fuzz_target(score_reply
  SOURCES score_reply_fuzz.cc ${PROJECT_SOURCE_DIR}/router_service/reply_check.cc
  DEPS fdp::common)
# A graph file through the launcher's parser; its sources (and the vendor names it checks
# against) compiled in: no DDS.
fdp_fuzz_target(graph_file
  SOURCES graph_file_fuzz.cc ${PROJECT_SOURCE_DIR}/deploy/launcher/graph_file.cc
          ${PROJECT_SOURCE_DIR}/deploy/launcher/substitute.cc
          ${PROJECT_SOURCE_DIR}/transport/vendor.cc
  DEPS fdp::proto fdp::common)
target_compile_definitions(fuzz_graph_file PRIVATE FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# A dataset from an HDF5 file image in memory (the fuzz build needs data/ for it).
if(TARGET fdp::data)
  fdp_fuzz_target(dataset_reader SOURCES dataset_reader_fuzz.cc DEPS fdp::data)
  # Its corpus holds files that make libhdf5 ask malloc for more than ASan allows (the request
  # fails, libhdf5 reports it): under FDP_SANITIZE that must return null, not abort.
  if(NOT FDP_FUZZ)
    set_tests_properties(fuzz.dataset_reader PROPERTIES ENVIRONMENT
      "OMP_NUM_THREADS=1;ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=1")
  endif()
endif()
# A task spec against the suite's compiled MJCFs (the fuzz build needs sim_worker/ for it).
if(TARGET fdp::sim)
  fdp_fuzz_target(task_spec SOURCES task_spec_fuzz.cc DEPS fdp::sim)
  target_compile_definitions(fuzz_task_spec PRIVATE FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The ledger that sums campaigns by the code they ran (run.sh), on a small real ninja build.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND AND NOT FDP_FUZZ)
  add_test(NAME fuzz.ledger COMMAND Python3::Interpreter
           ${CMAKE_CURRENT_SOURCE_DIR}/ledger.py --self-test)
  set_tests_properties(fuzz.ledger PROPERTIES PASS_REGULAR_EXPRESSION "ledger self-test ok"
    TIMEOUT 60)
endif()

fdp_scale_test_timeouts()  # FDP_SANITIZE: cmake/FdpHelpers.cmake
