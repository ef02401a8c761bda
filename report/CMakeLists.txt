# fdp::report: the evaluation report schema (JSON), written by every evaluator and read by the
# plots, so all of them agree on one shape.
fdp_library(report SOURCES eval_report.cc DEPS fdp::common fdp::data)
