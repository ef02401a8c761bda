#pragma once
// PNG plots of what the learner produces, drawn with OpenCV (no plotting package needed):
//   - training loss and validation MSE against the step (from a --metrics JSON-lines log);
//   - the router weight of each component over one episode;
//   - per-task success rates with 95% Wilson intervals, one bar per report (FDP vs DP...);
//   - one row of experiment tables (bench/experiments/results.py) across their columns;
//   - a task x component heatmap of mean router weights (from evaluation reports);
//   - distributions (benchmarks' latencies) as percentile curves.
// Files are written atomically (temporary file, then rename).
#include <string>
#include <utility>
#include <vector>

namespace fdp::learner::plot {

struct Series {
  std::string label;
  std::vector<double> x, y;
};

struct LineChart {
  std::string title, x_label, y_label;
  bool log_y = false;
  std::vector<Series> series;
};

struct BarChart {
  std::string title, y_label;
  std::vector<std::string> categories;  // x axis (tasks)
  std::vector<std::string> groups;      // one bar per group and category (reports)
  // [group][category]; error bars from lower to upper (empty: none).
  std::vector<std::vector<double>> values, lower, upper;
  double y_max = 1.0;
};

// Cells shaded by value in [0, 1] and labelled with it: [row][column].
struct Heatmap {
  std::string title;
  std::vector<std::string> rows, columns;
  std::vector<std::vector<double>> values;
};

// Image geometry: a data value's pixel, shared by drawing and by tests.
struct Frame {
  int width = 960, height = 540;
  int left = 90, right = 190, top = 50, bottom = 70;  // right: legend
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;              // data range (log10 when log_y)
  bool log_y = false;
  int px(double x) const;
  int py(double y) const;
};
// The frame a chart is drawn in (data range padded to round tick values).
Frame frame_for(const LineChart& chart);

void write_line_chart(const std::string& png, const LineChart& chart);
void write_bar_chart(const std::string& png, const BarChart& chart);
void write_heatmap(const std::string& png, const Heatmap& map);

// Colour of the i-th series or group (BGR), so tests can find it in the image.
std::vector<unsigned char> series_colour(size_t i);

// "loss" and "val_mse" of a metrics log (fdp_learner train/adapt --metrics) against "step".
LineChart loss_chart(const std::string& metrics_jsonl);
// Per-task success of evaluation reports (fdp_learner eval / fdp_sim eval --json).
BarChart success_chart(const std::vector<std::string>& report_json,
                       const std::vector<std::string>& labels);
// One row ("mean": the mean over tasks, or a task) of experiment tables written by
// bench/experiments/results.py (JSON: "groups" {column: {row: {"mean", "se"}}}), one bar per
// column and table, error bars ± one standard error over training seeds. A column without the
// row (a task not yet seen at that stage) has no bar.
BarChart results_chart(const std::vector<std::string>& table_json,
                       const std::vector<std::string>& labels, const std::string& row);
// Distributions (latencies): each set's sorted samples against their percentile, the Hazen
// position 100 (i + 0.5) / n of the i-th smallest; log y. An empty set (not measured) is left out.
LineChart quantile_chart(std::string title, std::string y_label,
                         const std::vector<std::pair<std::string, std::vector<double>>>& sets);
// Mean router weight of each (task, component) in the reports' "router_weight.TASK.I" metrics
// (fdp_learner eval), averaged over the reports (training seeds).
Heatmap router_heatmap(const std::vector<std::string>& report_json);

}  // namespace fdp::learner::plot
