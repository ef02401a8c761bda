# Shared CMake helpers: warnings, one library per component, tests.

# fdp_warnings(target): the warning set every fdp target compiles with.
function(fdp_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
endfunction()

# fdp_library(name SOURCES ... DEPS ...): builds library fdp_<name>_lib with alias fdp::<name>
# (the _lib suffix leaves fdp_<name> free for the executable of the same component).
# Headers are included as "<folder>/<file>.h" from the repository root.
function(fdp_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  set(target fdp_${name}_lib)
  add_library(${target} ${ARG_SOURCES})
  add_library(fdp::${name} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  target_link_libraries(${target} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  fdp_warnings(${target})
endfunction()

# fdp_executable(name SOURCES ... DEPS ...): a thin main linking libraries only.
function(fdp_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} fdp::version)
  fdp_warnings(${name})
endfunction()

# fdp_test(name SOURCES ... DEPS ... [LABELS ...] [TIMEOUT s] [SERIAL]): a GoogleTest
# executable, registered test by test with ctest. Runs with one OpenMP thread unless told
# otherwise. SERIAL: never alongside another test (tests that start a dozen processes would make
# the deadlines of the others miss on 2 cores).
function(fdp_test name)
  cmake_parse_arguments(ARG "SERIAL" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} fdp::test_main)
  fdp_warnings(${name})
  # Its own functions by name in the watchdog's stacks (-rdynamic).
  set_target_properties(${name} PROPERTIES ENABLE_EXPORTS ON)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  fdp_scaled_timeout(ARG_TIMEOUT ${ARG_TIMEOUT})
  fdp_watchdog_seconds(watchdog ${ARG_TIMEOUT})
  # An empty value would vanish from the list and shift the properties after it.
  # (A second ENVIRONMENT entry would need an escaped ';'; FDP_LOG_LEVEL=warn was meant here
  # but never applied, and some tests read info-level output.)
  set(props TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL ${ARG_SERIAL} ENVIRONMENT "OMP_NUM_THREADS=1"
    ENVIRONMENT_MODIFICATION "FDP_TEST_WATCHDOG_S=set:${watchdog}")
  if(ARG_LABELS)
    list(APPEND props LABELS "${ARG_LABELS}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${props})
endfunction()

# The test watchdog (tests/support/watchdog.h) fires a little before ctest's kill at `timeout`
# seconds, so a hung test fails with its threads' stacks in the log rather than a bare "Timeout":
# timeout - min(10 + timeout/20, timeout/4).
function(fdp_watchdog_seconds out timeout)
  math(EXPR margin "10 + ${timeout} / 20")
  math(EXPR quarter "${timeout} / 4")
  if(quarter LESS margin)
    set(margin ${quarter})
  endif()
  math(EXPR seconds "${timeout} - ${margin}")
  set(${out} ${seconds} PARENT_SCOPE)
endfunction()

# A sanitized build runs several times slower (tests/sanitize.sh): its test timeouts are
# FDP_TIMEOUT_SCALE times the plain ones (default 5 with FDP_SANITIZE, else 1).
function(fdp_scaled_timeout out seconds)
  if(FDP_SANITIZE)
    set(scale 5)
    if(DEFINED FDP_TIMEOUT_SCALE)
      set(scale ${FDP_TIMEOUT_SCALE})
    endif()
    math(EXPR seconds "${seconds} * ${scale}")
  endif()
  set(${out} ${seconds} PARENT_SCOPE)
endfunction()

# The same for the tests added with add_test (script tests set their own TIMEOUT) in the
# calling directory: the last line of every tests/ CMakeLists.txt that calls add_test.
function(fdp_scale_test_timeouts)
  if(NOT FDP_SANITIZE)
    return()
  endif()
  get_property(tests DIRECTORY PROPERTY TESTS)
  foreach(t IN LISTS tests)
    get_test_property(${t} TIMEOUT seconds)
    if(NOT seconds)
      set(seconds 1500)  # ctest's default
    endif()
    fdp_scaled_timeout(seconds ${seconds})
    set_tests_properties(${t} PROPERTIES TIMEOUT ${seconds})
  endforeach()
endfunction()
