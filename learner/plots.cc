#include "learner/plots.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "common/confidence.h"
#include "common/error.h"
#include "common/json.h"
#include "report/eval_report.h"

namespace fdp::learner::plot {
namespace {

const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kWhite(255, 255, 255);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

cv::Scalar colour(size_t i) {
  auto c = series_colour(i);
  return {double(c[0]), double(c[1]), double(c[2])};
}

// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `n` ticks over `span`.
double tick_step(double span, int n) {
  if (!(span > 0)) return 1;
  const double raw = span / n, mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (raw <= m * mag) return m * mag;
  }
  return 10 * mag;
}

std::string tick_label(double v) {
  if (v == 0) return "0";
  const double a = std::abs(v);
  if (a >= 1e5 || a < 1e-3) return fmt::format("{:.0e}", v);
  return fmt::format("{:g}", v);
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45,
          const cv::Scalar& c = kInk, bool centred = false) {
  int base = 0;
  const auto size = cv::getTextSize(s, kFont, scale, 1, &base);
  if (centred) at.x -= size.width / 2;
  cv::putText(img, s, at, kFont, scale, c, 1, cv::LINE_AA);
}

void write_png(const std::string& path, const cv::Mat& img) {
  // The temporary name keeps the .png extension: imwrite picks the format from it.
  const std::string tmp = path + ".tmp.png";
  if (!cv::imwrite(tmp, img)) fail("plot: cannot write {}", tmp);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("plot: cannot rename {} to {}", tmp, path);
}

void frame_axes(cv::Mat& img, const Frame& f, const std::string& title, const std::string& xl,
                const std::string& yl) {
  text(img, title, {f.left, f.top - 20}, 0.6);
  text(img, xl, {(f.left + f.width - f.right) / 2, f.height - 18}, 0.45, kInk, true);
  text(img, yl, {f.left + 4, f.top - 6}, 0.45);  // above the plot area, clear of tick labels
  cv::rectangle(img, {f.left, f.top}, {f.width - f.right, f.height - f.bottom}, kInk, 1);
}

void legend(cv::Mat& img, const Frame& f, const std::vector<std::string>& labels) {
  for (size_t i = 0; i < labels.size(); ++i) {
    const int y = f.top + 14 + int(i) * 22;
    cv::rectangle(img, {f.width - f.right + 12, y - 9}, {f.width - f.right + 30, y + 3}, colour(i),
                  cv::FILLED);
    // Shrunk to fit the legend column.
    int base = 0;
    const int room = f.right - 40, w = cv::getTextSize(labels[i], kFont, 0.45, 1, &base).width;
    text(img, labels[i], {f.width - f.right + 36, y + 2}, w > room ? 0.45 * room / w : 0.45);
  }
}

}  // namespace

std::vector<unsigned char> series_colour(size_t i) {
  // BGR of a colour-blind-safe palette (Okabe-Ito), then greys.
  static const std::vector<std::vector<unsigned char>> palette = {
      {178, 114, 0},   {0, 159, 230},  {115, 158, 0},  {0, 94, 213},
      {167, 121, 204}, {233, 180, 86}, {66, 228, 240}, {0, 0, 0}};
  if (i < palette.size()) return palette[i];
  const unsigned char g = static_cast<unsigned char>(60 + (i * 37) % 150);
  return {g, g, g};
}

int Frame::px(double x) const {
  const double t = x1 > x0 ? (x - x0) / (x1 - x0) : 0.5;
  return left + int(std::lround(t * (width - left - right)));
}

int Frame::py(double y) const {
  const double v = log_y ? std::log10(std::max(y, 1e-300)) : y;
  const double t = y1 > y0 ? (v - y0) / (y1 - y0) : 0.5;
  return height - bottom - int(std::lround(t * (height - top - bottom)));
}

Frame frame_for(const LineChart& chart) {
  Frame f;
  f.log_y = chart.log_y;
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (const auto& s : chart.series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      if (chart.log_y && s.y[i] <= 0) continue;
      const double y = chart.log_y ? std::log10(s.y[i]) : s.y[i];
      xmin = std::min(xmin, s.x[i]);
      xmax = std::max(xmax, s.x[i]);
      ymin = std::min(ymin, y);
      ymax = std::max(ymax, y);
    }
  }
  if (!std::isfinite(xmin)) fail("plot '{}': no finite data to draw", chart.title);
  if (xmax == xmin) xmax = xmin + 1;
  if (ymax == ymin) ymax = ymin + 1;
  f.x0 = xmin;
  f.x1 = xmax;
  if (chart.log_y) {
    f.y0 = std::floor(ymin);
    f.y1 = std::ceil(ymax);
  } else {
    const double step = tick_step(ymax - ymin, 5);
    f.y0 = std::floor(ymin / step) * step;
    f.y1 = std::ceil(ymax / step) * step;
  }
  return f;
}

void write_line_chart(const std::string& png, const LineChart& chart) {
  const Frame f = frame_for(chart);
  cv::Mat img(f.height, f.width, CV_8UC3, kWhite);
  // Grid and tick labels.
  const double xs = tick_step(f.x1 - f.x0, 6);
  for (double x = std::ceil(f.x0 / xs) * xs; x <= f.x1 + 1e-9 * xs; x += xs) {
    cv::line(img, {f.px(x), f.top}, {f.px(x), f.height - f.bottom}, kGrid, 1);
    text(img, tick_label(x), {f.px(x), f.height - f.bottom + 18}, 0.4, kInk, true);
  }
  if (f.log_y) {
    for (double e = f.y0; e <= f.y1 + 1e-9; e += 1) {
      const double y = std::pow(10.0, e);
      cv::line(img, {f.left, f.py(y)}, {f.width - f.right, f.py(y)}, kGrid, 1);
      text(img, tick_label(y), {6, f.py(y) + 4}, 0.4);
    }
  } else {
    const double ys = tick_step(f.y1 - f.y0, 5);
    for (double y = f.y0; y <= f.y1 + 1e-9 * ys; y += ys) {
      cv::line(img, {f.left, f.py(y)}, {f.width - f.right, f.py(y)}, kGrid, 1);
      text(img, tick_label(y), {6, f.py(y) + 4}, 0.4);
    }
  }
  frame_axes(img, f, chart.title, chart.x_label, chart.y_label);
  std::vector<std::string> labels;
  for (size_t si = 0; si < chart.series.size(); ++si) {
    const auto& s = chart.series[si];
    labels.push_back(s.label);
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (f.log_y && s.y[i] <= 0)) continue;
      pts.emplace_back(f.px(s.x[i]), f.py(s.y[i]));
    }
    if (pts.size() > 1) cv::polylines(img, pts, false, colour(si), 2, cv::LINE_AA);
    for (const auto& p : pts) cv::circle(img, p, 3, colour(si), cv::FILLED, cv::LINE_AA);
  }
  legend(img, f, labels);
  write_png(png, img);
}

void write_bar_chart(const std::string& png, const BarChart& chart) {
  if (chart.categories.empty() || chart.values.empty())
    fail("plot '{}': nothing to draw (no categories or no groups)", chart.title);
  Frame f;
  f.bottom = 110;  // room for slanted task names
  f.x0 = 0;
  f.x1 = double(chart.categories.size());
  f.y0 = 0;
  f.y1 = chart.y_max;
  cv::Mat img(f.height, f.width, CV_8UC3, kWhite);
  const double ys = tick_step(f.y1 - f.y0, 5);
  for (double y = f.y0; y <= f.y1 + 1e-9; y += ys) {
    cv::line(img, {f.left, f.py(y)}, {f.width - f.right, f.py(y)}, kGrid, 1);
    text(img, tick_label(y), {6, f.py(y) + 4}, 0.4);
  }
  frame_axes(img, f, chart.title, "", chart.y_label);
  const size_t groups = chart.values.size();
  const double slot = 0.8 / double(groups);
  for (size_t c = 0; c < chart.categories.size(); ++c) {
    for (size_t g = 0; g < groups; ++g) {
      const double v = c < chart.values[g].size() ? chart.values[g][c] : NAN;
      const double a = double(c) + 0.1 + slot * double(g);
      if (!std::isfinite(v)) {  // not measured: no bar (a 0 would read as a measured failure)
        text(img, "n/a", {f.px(a + slot / 2), f.py(0) - 6}, 0.35, kInk, true);
        continue;
      }
      cv::rectangle(img, {f.px(a), f.py(v)}, {f.px(a + slot) - 1, f.py(0)}, colour(g), cv::FILLED);
      if (g < chart.lower.size() && c < chart.lower[g].size() && std::isfinite(chart.lower[g][c]) &&
          std::isfinite(chart.upper[g][c])) {
        const int mid = f.px(a + slot / 2);
        const int lo = f.py(chart.lower[g][c]), hi = f.py(chart.upper[g][c]);
        cv::line(img, {mid, lo}, {mid, hi}, kInk, 1);
        cv::line(img, {mid - 4, lo}, {mid + 4, lo}, kInk, 1);
        cv::line(img, {mid - 4, hi}, {mid + 4, hi}, kInk, 1);
      }
    }
    // Category name, rotated 30 degrees: drawn on its own canvas, then blended in.
    const std::string& name = chart.categories[c];
    int base = 0;
    const auto size = cv::getTextSize(name, kFont, 0.4, 1, &base);
    cv::Mat label(size.height + base + 4, size.width + 4, CV_8UC3, kWhite);
    cv::putText(label, name, {2, size.height + 1}, kFont, 0.4, kInk, 1, cv::LINE_AA);
    const cv::Point2f centre(label.cols / 2.0f, label.rows / 2.0f);
    cv::Mat rot = cv::getRotationMatrix2D(centre, 30, 1.0);
    const cv::Rect2f box = cv::RotatedRect(centre, label.size(), 30).boundingRect2f();
    rot.at<double>(0, 2) += box.width / 2.0 - centre.x;
    rot.at<double>(1, 2) += box.height / 2.0 - centre.y;
    cv::Mat turned;
    cv::warpAffine(label, turned, rot, box.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, kWhite);
    const int x = f.px(double(c) + 0.5) - turned.cols, y = f.height - f.bottom + 6;
    cv::Rect roi(std::max(0, x), y, std::min(turned.cols, f.width - std::max(0, x)),
                 std::min(turned.rows, f.height - y));
    if (roi.width > 0 && roi.height > 0) {
      cv::Mat dst = img(roi);
      cv::min(dst, turned(cv::Rect(turned.cols - roi.width, 0, roi.width, roi.height)), dst);
    }
  }
  legend(img, f, chart.groups);
  write_png(png, img);
}

void write_heatmap(const std::string& png, const Heatmap& map) {
  const int cell_w = 72, cell_h = 34, left = 170, top = 78, pad = 20;
  const int cols = int(map.columns.size()), rows = int(map.rows.size());
  int base = 0;
  const int title_w = cv::getTextSize(map.title, kFont, 0.6, 1, &base).width;
  cv::Mat img(top + rows * cell_h + pad, std::max(left + cols * cell_w, title_w + pad) + pad,
              CV_8UC3, kWhite);
  text(img, map.title, {pad, 28}, 0.6);
  const auto full = colour(0);
  for (int c = 0; c < cols; ++c)
    text(img, map.columns[c], {left + c * cell_w + cell_w / 2, top - 10}, 0.45, kInk, true);
  for (int r = 0; r < rows; ++r) {
    text(img, map.rows[r], {pad, top + r * cell_h + cell_h / 2 + 5});
    for (int c = 0; c < cols; ++c) {
      const double v = std::clamp(map.values[r][c], 0.0, 1.0);
      const cv::Scalar shade(255 - v * (255 - full[0]), 255 - v * (255 - full[1]),
                             255 - v * (255 - full[2]));
      const cv::Point a(left + c * cell_w, top + r * cell_h);
      cv::rectangle(img, a, a + cv::Point(cell_w, cell_h), shade, cv::FILLED);
      cv::rectangle(img, a, a + cv::Point(cell_w, cell_h), kGrid, 1);
      text(img, fmt::format("{:.2f}", map.values[r][c]), a + cv::Point(cell_w / 2, cell_h / 2 + 5),
           0.45, v > 0.55 ? kWhite : kInk, true);
    }
  }
  write_png(png, img);
}

LineChart quantile_chart(std::string title, std::string y_label,
                         const std::vector<std::pair<std::string, std::vector<double>>>& sets) {
  LineChart chart;
  chart.title = std::move(title);
  chart.x_label = "percentile";
  chart.y_label = std::move(y_label);
  chart.log_y = true;
  for (const auto& [label, samples] : sets) {
    if (samples.empty()) continue;
    Series s{label, {}, samples};
    std::sort(s.y.begin(), s.y.end());
    const double n = double(s.y.size());
    for (size_t i = 0; i < s.y.size(); ++i) s.x.push_back(100.0 * (double(i) + 0.5) / n);
    chart.series.push_back(std::move(s));
  }
  if (chart.series.empty()) fail("{}: no samples to plot", chart.title);
  return chart;
}

LineChart loss_chart(const std::string& metrics_jsonl) {
  std::ifstream in(metrics_jsonl);
  if (!in) fail("metrics log {}: cannot open", metrics_jsonl);
  LineChart chart;
  chart.title = "training loss and validation MSE (" + metrics_jsonl + ")";
  chart.x_label = "step";
  chart.y_label = "MSE (log scale)";
  chart.log_y = true;
  Series loss{"train loss", {}, {}}, val{"validation MSE", {}, {}};
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = fmt::format("metrics log {}, line {}", metrics_jsonl, n);
    const auto j = json::parse(line, where);
    const auto step = json::get<double>(j, "step", where);
    // A diverged step's loss is null: a gap in the line, not a point.
    loss.x.push_back(step);
    loss.y.push_back(json::get<double>(j, "loss", where));
    if (j.contains("val_mse")) {
      val.x.push_back(step);
      val.y.push_back(json::get<double>(j, "val_mse", where));
    }
  }
  if (loss.x.empty()) fail("metrics log {}: no entries", metrics_jsonl);
  chart.series.push_back(std::move(loss));
  if (!val.x.empty()) chart.series.push_back(std::move(val));
  return chart;
}

namespace {
// One legend entry per input file: its label, or its path when no labels are given.
std::vector<std::string> group_names(const char* command, const std::vector<std::string>& inputs,
                                     const std::vector<std::string>& labels, const char* what) {
  if (!labels.empty() && labels.size() != inputs.size()) {
    fail("{}: {} labels for {} {} (give one label per {}, or none)", command, labels.size(),
         inputs.size(), what, what);
  }
  return labels.empty() ? inputs : labels;
}
void add_category(BarChart& chart, const std::string& name) {
  if (std::find(chart.categories.begin(), chart.categories.end(), name) == chart.categories.end())
    chart.categories.push_back(name);
}
}  // namespace

BarChart success_chart(const std::vector<std::string>& reports,
                       const std::vector<std::string>& labels) {
  if (reports.empty()) fail("plot-success: no evaluation reports given");
  BarChart chart;
  chart.groups = group_names("plot-success", reports, labels, "reports");
  chart.title = "success rate per task (95% Wilson intervals)";
  chart.y_label = "success rate";
  std::vector<std::map<std::string, std::pair<long, long>>> per_report;
  for (size_t r = 0; r < reports.size(); ++r) {
    std::map<std::string, std::pair<long, long>> tasks;
    const auto file = report::read(reports[r]);
    if (file.tasks.empty()) fail("evaluation report {}: no tasks", reports[r]);
    for (const auto& t : file.tasks) {
      tasks[t.task] = {long(t.successes), long(t.episodes)};
      add_category(chart, t.task);
    }
    per_report.push_back(std::move(tasks));
  }
  // A task a report did not evaluate (or whose episodes all failed to run) has no bar: NaN.
  const double none = std::numeric_limits<double>::quiet_NaN();
  for (const auto& tasks : per_report) {
    std::vector<double> v, lo, hi;
    for (const auto& name : chart.categories) {
      auto it = tasks.find(name);
      const long s = it == tasks.end() ? 0 : it->second.first;
      const long n = it == tasks.end() ? 0 : it->second.second;
      const auto [a, b] = wilson_interval(s, n);
      v.push_back(n ? double(s) / double(n) : none);
      lo.push_back(n ? a : none);
      hi.push_back(n ? b : none);
    }
    chart.values.push_back(v);
    chart.lower.push_back(lo);
    chart.upper.push_back(hi);
  }
  return chart;
}

BarChart results_chart(const std::vector<std::string>& tables,
                       const std::vector<std::string>& labels, const std::string& row) {
  constexpr size_t kMaxColumns = 256;  // a table is a file: bound what it sizes
  constexpr size_t kMaxName = 200;     // a column name is drawn on a canvas its length sizes
  if (tables.empty()) fail("plot-results: no results tables given");
  BarChart chart;
  chart.groups = group_names("plot-results", tables, labels, "tables");
  chart.y_label = row == "mean" ? "success rate, mean over tasks (+- s.e. over seeds)"
                                : fmt::format("success rate on {} (+- s.e. over seeds)", row);
  const double none = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::map<std::string, std::pair<double, double>>> per_table;
  for (size_t i = 0; i < tables.size(); ++i) {
    const auto& path = tables[i];
    const auto j = json::read_file(path, "results table");
    if (!j.is_object() || !j.contains("groups") || !j["groups"].is_object()) {
      fail(
          "results table {}: no \"groups\" object (tables come from "
          "bench/experiments/results.py table)",
          path);
    }
    const auto& groups = j["groups"];
    if (groups.size() > kMaxColumns)
      fail("results table {}: {} columns, more than {}", path, groups.size(), kMaxColumns);
    if (i == 0) chart.title = json::get_or<std::string>(j, "title", path, "results table " + path);
    std::map<std::string, std::pair<double, double>> cells;
    for (const auto& [column, g] : groups.items()) {
      if (column.size() > kMaxName) {
        fail("results table {}: a column name of {} bytes, more than {}", path, column.size(),
             kMaxName);
      }
      const std::string where = fmt::format("results table {}: column '{}'", path, column);
      if (!g.is_object()) fail("{}: not an object", where);
      add_category(chart, column);
      if (!g.contains(row)) continue;
      const std::string cell = fmt::format("{}, row '{}'", where, row);
      const double mean = json::get<double>(g[row], "mean", cell);
      const double se = json::get_or<double>(g[row], "se", none, cell);
      if (std::isfinite(mean) && (mean < 0 || mean > 1))
        fail("{}: mean {} is not a success rate in [0, 1]", cell, mean);
      if (std::isfinite(se) && (se < 0 || se > 1))
        fail("{}: standard error {} is not in [0, 1]", cell, se);
      cells[column] = {mean, se};
    }
    per_table.push_back(std::move(cells));
  }
  if (std::all_of(per_table.begin(), per_table.end(), [](const auto& t) { return t.empty(); }))
    fail("plot-results: no column of {} has a row '{}'", fmt::join(tables, ", "), row);
  for (const auto& cells : per_table) {
    std::vector<double> v, lo, hi;
    for (const auto& column : chart.categories) {
      auto it = cells.find(column);
      const auto [mean, se] = it == cells.end() ? std::pair{none, none} : it->second;
      v.push_back(mean);
      lo.push_back(std::isfinite(se) ? std::max(0.0, mean - se) : none);
      hi.push_back(std::isfinite(se) ? std::min(1.0, mean + se) : none);
    }
    chart.values.push_back(v);
    chart.lower.push_back(lo);
    chart.upper.push_back(hi);
  }
  return chart;
}

Heatmap router_heatmap(const std::vector<std::string>& reports) {
  constexpr int kMaxHeatmapComponents = 1024;
  static const std::string kPrefix = "router_weight.";
  if (reports.empty()) fail("plot-router: no evaluation reports given");
  std::map<std::string, std::map<int, std::pair<double, int>>> sums;  // task: component: sum, n
  std::vector<std::string> order;
  int components = 0;
  for (const auto& path : reports) {
    bool any = false;
    for (const auto& [name, value] : report::read(path).metrics) {
      // "router_weight.TASK.I": the task name may hold dots, the index is after the last one.
      if (name.rfind(kPrefix, 0) != 0) continue;
      const auto dot = name.rfind('.');
      const std::string task = name.substr(kPrefix.size(), dot - kPrefix.size()),
                        index = name.substr(dot + 1);
      // A report is a file: bound the index before it sizes the columns.
      if (dot < kPrefix.size() || task.empty() || index.empty() || index.size() > 4 ||
          index.find_first_not_of("0123456789") != std::string::npos ||
          std::stoi(index) >= kMaxHeatmapComponents) {
        fail("evaluation report {}: metric {}: expected router_weight.TASK.I with I below {}", path,
             name, kMaxHeatmapComponents);
      }
      if (!std::isfinite(value))
        fail("evaluation report {}: metric {} is not a finite number", path, name);
      const int c = std::stoi(index);
      if (!sums.count(task)) order.push_back(task);
      auto& [sum, n] = sums[task][c];
      sum += value;
      ++n;
      components = std::max(components, c + 1);
      any = true;
    }
    if (!any) {
      fail("evaluation report {}: no router_weight metrics (written by fdp_learner eval)", path);
    }
  }
  Heatmap map;
  map.title = fmt::format("mean router weight per task and component ({} report{})", reports.size(),
                          reports.size() == 1 ? "" : "s");
  map.rows = order;
  for (int c = 0; c < components; ++c) map.columns.push_back(fmt::format("comp. {}", c));
  for (const auto& task : order) {
    std::vector<double> row;
    for (int c = 0; c < components; ++c) {
      auto it = sums[task].find(c);
      row.push_back(it == sums[task].end() ? 0.0 : it->second.first / it->second.second);
    }
    map.values.push_back(std::move(row));
  }
  return map;
}

}  // namespace fdp::learner::plot
