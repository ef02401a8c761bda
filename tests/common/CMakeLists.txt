fdp_test(common_progress_test SOURCES progress_test.cc DEPS fdp::common TIMEOUT 60)
