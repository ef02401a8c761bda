fdp_test(report_test SOURCES report_test.cc DEPS fdp::report TIMEOUT 60)
