fdp_test(common_progress_test SOURCES progress_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_stats_test SOURCES stats_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_temp_dir_test SOURCES temp_dir_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_process_info_test SOURCES process_info_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_bounded_test SOURCES bounded_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_log_limit_test SOURCES log_limit_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_isolated_test SOURCES isolated_test.cc DEPS fdp::common TIMEOUT 60)

# The test watchdog (tests/support/watchdog.h) against a probe binary on the same test_main.
add_executable(fdp_watchdog_probe watchdog_probe.cc)
target_link_libraries(fdp_watchdog_probe PRIVATE fdp::test_main)
set_target_properties(fdp_watchdog_probe PROPERTIES ENABLE_EXPORTS ON)
fdp_test(common_watchdog_test SOURCES watchdog_test.cc DEPS fdp::common TIMEOUT 60)
fdp_scaled_timeout(watchdog_timeout 60)
fdp_watchdog_seconds(watchdog_expected ${watchdog_timeout})
target_compile_definitions(common_watchdog_test PRIVATE
  FDP_WATCHDOG_PROBE="$<TARGET_FILE:fdp_watchdog_probe>"
  FDP_WATCHDOG_EXPECTED="${watchdog_expected}")
add_dependencies(common_watchdog_test fdp_watchdog_probe)
