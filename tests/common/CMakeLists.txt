fdp_test(common_progress_test SOURCES progress_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_stats_test SOURCES stats_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_temp_dir_test SOURCES temp_dir_test.cc DEPS fdp::common TIMEOUT 60)
fdp_test(common_process_info_test SOURCES process_info_test.cc DEPS fdp::common TIMEOUT 60)
