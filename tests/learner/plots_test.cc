// PNG plots (learner/plots.h) and the Wilson interval: drawn pixels where the data put them,
// parsing of the learner's own metrics logs and evaluation reports, errors naming the line.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "common/confidence.h"
#include "common/error.h"
#include "learner/plots.h"
#include "learner/train_job.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "report/eval_report.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/suite.h"

namespace fdp::learner::plot {
namespace {

namespace fs = std::filesystem;

fs::path temp(const std::string& name) {
  return fs::temp_directory_path() / fmt::format("fdp_plots_{}_{}", getpid(), name);
}

bool has_colour_near(const cv::Mat& img, int x, int y, size_t series, int radius = 1) {
  const auto c = series_colour(series);
  for (int dy = -radius; dy <= radius; ++dy) {
    for (int dx = -radius; dx <= radius; ++dx) {
      if (y + dy < 0 || y + dy >= img.rows || x + dx < 0 || x + dx >= img.cols) continue;
      const auto p = img.at<cv::Vec3b>(y + dy, x + dx);
      if (p[0] == c[0] && p[1] == c[1] && p[2] == c[2]) return true;
    }
  }
  return false;
}

// A bar chart drawn to a PNG and read back, and the frame write_bar_chart draws it in.
cv::Mat drawn(const BarChart& chart, const fs::path& png) {
  write_bar_chart(png.string(), chart);
  return cv::imread(png.string());
}
Frame bar_frame(const BarChart& chart) {
  Frame f;
  f.bottom = 110;
  f.x1 = double(chart.categories.size());
  return f;
}

TEST(Confidence, WilsonIntervalMatchesTheClosedForm) {
  // (p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), z = 1.96.
  auto [lo, hi] = wilson_interval(5, 10);
  EXPECT_NEAR(lo, 0.2366, 1e-4);
  EXPECT_NEAR(hi, 0.7634, 1e-4);
  std::tie(lo, hi) = wilson_interval(0, 10);
  EXPECT_NEAR(lo, 0.0, 1e-12);
  EXPECT_NEAR(hi, 0.2775, 1e-4);
  std::tie(lo, hi) = wilson_interval(10, 10);
  EXPECT_NEAR(lo, 0.7225, 1e-4);
  EXPECT_NEAR(hi, 1.0, 1e-12);
  std::tie(lo, hi) = wilson_interval(0, 0);
  EXPECT_EQ(lo, 0.0);
  EXPECT_EQ(hi, 1.0);
}

TEST(Plots, LineChartDrawsEachPointWhereTheFrameMapsIt) {
  LineChart chart;
  chart.title = "test";
  for (int s = 0; s < 3; ++s) {
    Series series{fmt::format("s{}", s), {}, {}};
    for (int i = 0; i <= 10; ++i) {
      series.x.push_back(100.0 * i);
      series.y.push_back(0.1 * (s + 1) * i + 0.5 * s + 0.05);  // curves apart
    }
    chart.series.push_back(series);
  }
  const auto path = temp("line.png").string();
  write_line_chart(path, chart);
  const cv::Mat img = cv::imread(path);
  ASSERT_FALSE(img.empty());
  const Frame f = frame_for(chart);
  EXPECT_EQ(img.cols, f.width);
  EXPECT_EQ(img.rows, f.height);
  EXPECT_LE(f.y0, 0.05);
  EXPECT_GE(f.y1, 4.05);
  for (int s = 0; s < 3; ++s) {
    for (int i = 0; i <= 10; i += 5) {
      const auto& ser = chart.series[s];
      EXPECT_TRUE(has_colour_near(img, f.px(ser.x[i]), f.py(ser.y[i]), s))
          << "series " << s << " point " << i;
    }
  }
  // The frame maps the data range onto the plot area.
  EXPECT_EQ(f.px(f.x0), f.left);
  EXPECT_EQ(f.px(f.x1), f.width - f.right);
  EXPECT_EQ(f.py(f.y0), f.height - f.bottom);
  fs::remove(path);
}

// Percentile curves: the i-th smallest of n samples sits at 100 (i + 0.5) / n; a set that was
// not measured is left out, not drawn as zeros; nothing at all is refused.
TEST(Plots, QuantileChartPlacesEachSampleAtItsHazenPercentile) {
  const auto chart =
      quantile_chart("latency", "us", {{"a", {40, 10, 30, 20}}, {"not measured", {}}, {"b", {7}}});
  ASSERT_EQ(chart.series.size(), 2u);
  EXPECT_TRUE(chart.log_y);
  EXPECT_EQ(chart.series[0].label, "a");
  EXPECT_EQ(chart.series[0].x, (std::vector<double>{12.5, 37.5, 62.5, 87.5}));
  EXPECT_EQ(chart.series[0].y, (std::vector<double>{10, 20, 30, 40}));
  EXPECT_EQ(chart.series[1].label, "b");
  EXPECT_EQ(chart.series[1].x, (std::vector<double>{50}));
  const auto path = temp("quantiles.png").string();
  write_line_chart(path, chart);
  const cv::Mat img = cv::imread(path);
  ASSERT_FALSE(img.empty());
  const Frame f = frame_for(chart);
  EXPECT_TRUE(has_colour_near(img, f.px(37.5), f.py(20.0), 0));
  fs::remove(path);
  EXPECT_THROW(quantile_chart("empty", "us", {{"a", {}}}), fdp::InputError);
}

// A diverged run's loss is NaN: the log holds null there (it used to hold `nan`, which is not
// JSON and which the reader refused), and the chart leaves a gap.
TEST(Plots, ADivergedStepIsNullInTheLogAndAGapInTheChart) {
  policy::TrainStats diverged;
  diverged.loss = std::nan("");
  diverged.lr = 1e-3;
  diverged.grad_norm = INFINITY;
  policy::TrainStats fine;
  fine.loss = 0.5;
  fine.lr = 1e-3;
  fine.grad_norm = 1;
  EXPECT_EQ(metrics_line(100, diverged, -1),
            R"({"step":100,"loss":null,"lr":0.001,"grad_norm":null})");
  const auto log = temp("diverged.jsonl").string();
  {
    std::ofstream out(log);
    out << metrics_line(50, fine, 0.6) << "\n" << metrics_line(100, diverged, std::nan("")) << "\n";
  }
  auto chart = loss_chart(log);
  ASSERT_EQ(chart.series[0].x, (std::vector<double>{50, 100}));
  EXPECT_EQ(chart.series[0].y[0], 0.5);
  EXPECT_TRUE(std::isnan(chart.series[0].y[1]));
  EXPECT_TRUE(std::isnan(chart.series[1].y[1]));
  const auto png = temp("diverged.png").string();
  write_line_chart(png, chart);
  EXPECT_FALSE(cv::imread(png).empty());
  fs::remove(log);
  fs::remove(png);
}

TEST(Plots, LossChartReadsTheMetricsLogAndNamesABadLine) {
  const auto log = temp("metrics.jsonl").string();
  {
    std::ofstream out(log);
    out << "{\"step\": 50, \"loss\": 0.9, \"lr\": 1e-3, \"grad_norm\": 1.0}\n"
        << "{\"step\": 100, \"loss\": 0.5, \"lr\": 1e-3, \"grad_norm\": 1.0, \"val_mse\": 0.6}\n"
        << "{\"step\": 150, \"loss\": 2.5e-1, \"lr\": 1e-3, \"grad_norm\": 1.0}\n";
  }
  auto chart = loss_chart(log);
  ASSERT_EQ(chart.series.size(), 2u);
  EXPECT_EQ(chart.series[0].x, (std::vector<double>{50, 100, 150}));
  EXPECT_EQ(chart.series[0].y, (std::vector<double>{0.9, 0.5, 0.25}));
  EXPECT_EQ(chart.series[1].x, std::vector<double>{100});
  EXPECT_TRUE(chart.log_y);
  const auto png = temp("loss.png").string();
  write_line_chart(png, chart);
  const cv::Mat img = cv::imread(png);
  const Frame f = frame_for(chart);
  EXPECT_TRUE(has_colour_near(img, f.px(150), f.py(0.25), 0));
  EXPECT_TRUE(has_colour_near(img, f.px(100), f.py(0.6), 1));
  {
    std::ofstream out(log, std::ios::app);
    out << "{\"steps\": 200}\n";
  }
  try {
    loss_chart(log);
    FAIL() << "a line without step and loss was accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("line 4"), std::string::npos) << e.what();
  }
  fs::remove(log);
  fs::remove(png);
}

TEST(Plots, SuccessChartCountsEveryTaskOfEveryReport) {
  auto report = [](std::vector<std::pair<std::string, std::pair<int, int>>> tasks) {
    sim::EvalReport r;
    for (const auto& [name, counts] : tasks) {
      sim::TaskReport t;
      t.task = name;
      for (int i = 0; i < counts.second; ++i) {
        sim::EpisodeResult e;
        e.task = name;
        e.success = i < counts.first;
        e.length = 100;
        e.first_success_step = e.success ? 50 : -1;
        t.episodes.push_back(e);
      }
      r.tasks.push_back(t);
    }
    return r;
  };
  const auto a = temp("a.json").string(), b = temp("b.json").string();
  sim::write_report_json(a, report({{"reach", {8, 10}}, {"door-open", {2, 10}}}));
  sim::write_report_json(b, report({{"door-open", {5, 10}}}));
  auto chart = success_chart({a, b}, {"FDP", "DP"});
  EXPECT_EQ(chart.categories, (std::vector<std::string>{"reach", "door-open"}));
  EXPECT_EQ(chart.groups, (std::vector<std::string>{"FDP", "DP"}));
  EXPECT_EQ(chart.values[0], (std::vector<double>{0.8, 0.2}));
  EXPECT_TRUE(std::isnan(chart.values[1][0]));  // b has no reach: not measured, not 0
  EXPECT_EQ(chart.values[1][1], 0.5);
  EXPECT_NEAR(chart.lower[1][1], 0.2366, 1e-4);
  EXPECT_NEAR(chart.upper[1][1], 0.7634, 1e-4);
  const auto png = temp("success.png");
  const cv::Mat img = drawn(chart, png);
  ASSERT_FALSE(img.empty());
  // Bars: group g of category c spans [c + 0.1 + 0.4 g, c + 0.1 + 0.4 (g + 1)) in data units.
  const Frame f = bar_frame(chart);
  EXPECT_TRUE(has_colour_near(img, f.px(0.2), f.py(0.4), 0, 0));    // reach, FDP: 0.8 high
  EXPECT_TRUE(has_colour_near(img, f.px(1.6), f.py(0.25), 1, 0));   // door-open, DP: 0.5
  EXPECT_FALSE(has_colour_near(img, f.px(1.25), f.py(0.3), 0, 0));  // door-open FDP ends at 0.2
  EXPECT_FALSE(has_colour_near(img, f.px(0.7), f.py(0.02), 1, 0));  // no DP bar for reach
  // Labels are optional; when given, one per report.
  EXPECT_EQ(success_chart({a, b}, {}).groups, (std::vector<std::string>{a, b}));
  EXPECT_THROW(success_chart({a, b}, {"FDP"}), Error);
  fs::remove(a);
  fs::remove(b);
  fs::remove(png);
}

// An experiment table's row across its columns: the values and ± s.e. the JSON holds, clipped
// to [0, 1]; a column or table without the row has no bar (a row no table has is refused); a
// malformed table is refused by name.
TEST(Plots, ResultsChartDrawsOneRowOfExperimentTables) {
  const auto a = temp("continual.json").string(), b = temp("continual.replay.json").string();
  std::ofstream(a) << R"({"title": "Continual", "groups": {
    "stage 0": {"reach": {"mean": 0.9, "se": 0.2}, "mean": {"mean": 0.6, "se": 0.02}},
    "stage 1": {"reach": {"mean": 0.0, "se": 0.0}, "mean": {"mean": 0.25, "se": null}}}})";
  std::ofstream(b) << R"({"title": "Continual, replay", "groups": {
    "stage 0": {"mean": {"mean": 0.6, "se": 0.02}},
    "stage 1": {"mean": {"mean": 0.55, "se": 0.04}}}})";
  auto chart = results_chart({a, b}, {"no replay", "replay"}, "mean");
  EXPECT_EQ(chart.title, "Continual");
  EXPECT_EQ(chart.categories, (std::vector<std::string>{"stage 0", "stage 1"}));
  EXPECT_EQ(chart.groups, (std::vector<std::string>{"no replay", "replay"}));
  EXPECT_EQ(chart.values[0], (std::vector<double>{0.6, 0.25}));
  EXPECT_EQ(chart.values[1], (std::vector<double>{0.6, 0.55}));
  EXPECT_NEAR(chart.lower[1][1], 0.51, 1e-12);
  EXPECT_NEAR(chart.upper[1][1], 0.59, 1e-12);
  EXPECT_TRUE(std::isnan(chart.lower[0][1])) << "no standard error: no error bar";
  auto reach = results_chart({a, b}, {}, "reach");
  EXPECT_EQ(reach.groups, (std::vector<std::string>{a, b}));
  EXPECT_NEAR(reach.upper[0][0], 1.0, 1e-12) << "0.9 + 0.2 clipped to a rate";
  EXPECT_NEAR(reach.lower[0][0], 0.7, 1e-12);
  EXPECT_TRUE(std::isnan(reach.values[1][0])) << "b has no reach row: not measured, not 0";
  const auto png = temp("results.png");
  const cv::Mat img = drawn(chart, png);
  ASSERT_FALSE(img.empty());
  const Frame f = bar_frame(chart);
  EXPECT_TRUE(has_colour_near(img, f.px(1.6), f.py(0.5), 1, 0));   // stage 1, replay: 0.55
  EXPECT_FALSE(has_colour_near(img, f.px(1.2), f.py(0.3), 0, 0));  // stage 1, no replay: 0.25
  EXPECT_TRUE(has_colour_near(img, f.px(1.2), f.py(0.2), 0, 0));

  auto refused = [&](const std::string& text, const std::string& row, const std::string& says) {
    const auto bad = temp("bad.json").string();
    std::ofstream(bad) << text;
    try {
      results_chart({bad}, {}, row);
      ADD_FAILURE() << "accepted " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
    fs::remove(bad);
  };
  refused(R"({"title": "x"})", "mean", "no \"groups\"");
  refused(R"({"groups": {"K=2": {"mean": {"mean": 1.5}}}})", "mean", "column 'K=2', row 'mean'");
  refused(R"({"groups": {"K=2": {"mean": {"mean": "high"}}}})", "mean", "column 'K=2'");
  refused(R"({"groups": {"K=2": {"mean": {"mean": 0.5, "se": -1}}}})", "mean", "standard error");
  refused(R"({"groups": {"K=2": {"mean": {"mean": 0.5}}}})", "push", "has a row 'push'");
  refused(R"({"groups": {"K=2": )", "mean", "results table");
  refused(fmt::format(R"({{"groups": {{"{}": {{}}}}}})", std::string(201, 'k')), "mean",
          "a column name of 201 bytes");
  EXPECT_THROW(results_chart({a, b}, {"one"}, "mean"), Error);
  fs::remove(a);
  fs::remove(b);
  fs::remove(png);
}

TEST(Plots, RouterWeightsOfAnEpisodeFromTheCli) {
  auto config =
      policy::load_config(std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt");
  const auto ckpt = temp("k4.pb").string(), png = temp("weights.png").string();
  policy::Policy::from_config(config).save(ckpt);
  const std::string cmd =
      fmt::format("{} plot-weights --checkpoint {} --task reach --out {} > /dev/null",
                  FDP_LEARNER_BIN, ckpt, png);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  // Every component's colour appears (its curve and legend entry).
  for (size_t i = 0; i < 4; ++i) {
    const auto c = series_colour(i);
    cv::Mat mask;
    cv::inRange(img, cv::Scalar(c[0], c[1], c[2]), cv::Scalar(c[0], c[1], c[2]), mask);
    EXPECT_GT(cv::countNonZero(mask), 200) << "component " << i;
  }
  fs::remove(ckpt);
  fs::remove(png);
}

TEST(Plots, RouterHeatmapAveragesTheReportsWeights) {
  auto report = [](std::vector<std::pair<std::string, double>> metrics) {
    sim::EvalReport r;
    r.metrics = std::move(metrics);
    return r;
  };
  const auto a = temp("ha.json").string(), b = temp("hb.json").string();
  sim::write_report_json(a, report({{"act_ms_p50", 2.0},
                                    {"router_weight.reach.0", 0.2},
                                    {"router_weight.reach.1", 0.8},
                                    {"router_weight.pick-place.0", 1.0},
                                    {"router_weight.pick-place.1", 0.0}}));
  sim::write_report_json(b,
                         report({{"router_weight.reach.0", 0.4}, {"router_weight.reach.1", 0.6}}));
  const auto map = router_heatmap({a, b});
  EXPECT_EQ(map.rows, (std::vector<std::string>{"reach", "pick-place"}));
  ASSERT_EQ(map.columns.size(), 2u);
  EXPECT_NEAR(map.values[0][0], 0.3, 1e-12);  // (0.2 + 0.4) / 2
  EXPECT_NEAR(map.values[0][1], 0.7, 1e-12);
  EXPECT_NEAR(map.values[1][0], 1.0, 1e-12);  // one report only
  EXPECT_NEAR(map.values[1][1], 0.0, 1e-12);
  const auto png = temp("heat.png").string();
  write_heatmap(png, map);
  const cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  // Only the cell of weight 1 is filled with the full colour (72 x 34 px, less its label).
  const auto c = series_colour(0);
  cv::Mat mask;
  cv::inRange(img, cv::Scalar(c[0], c[1], c[2]), cv::Scalar(c[0], c[1], c[2]), mask);
  EXPECT_GT(cv::countNonZero(mask), 1500);
  EXPECT_LE(cv::countNonZero(mask), 72 * 34);
  // A report without router weights is refused, by name.
  const auto none = temp("none.json").string();
  sim::write_report_json(none, report({{"act_ms_p50", 1.0}}));
  try {
    router_heatmap({a, none});
    ADD_FAILURE() << "a report without router weights was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(none), std::string::npos) << e.what();
  }
  // A hostile component index is refused before it sizes anything.
  const auto huge = temp("huge.json").string();
  sim::write_report_json(huge, report({{"router_weight.reach.99999999999", 0.5}}));
  EXPECT_THROW(router_heatmap({huge}), Error);
  for (const auto& f : {a, b, png, none, huge}) fs::remove(f);
}

TEST(Plots, EvalReportsCarryRouterWeightsForPlotRouter) {
  auto config =
      policy::load_config(std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt");
  const auto ckpt = temp("k4h.pb").string(), json = temp("eval.json").string(),
             png = temp("router.png").string();
  policy::Policy::from_config(config).save(ckpt);
  const std::string cmd = fmt::format(
      "{0} eval --checkpoint {1} --task reach,button-press --episodes 1 --json {2} > /dev/null && "
      "{0} plot-router --json {2} --out {3} > /dev/null",
      FDP_LEARNER_BIN, ckpt, json, png);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const auto map = router_heatmap({json});
  EXPECT_EQ(map.rows, (std::vector<std::string>{"reach", "button-press"}));  // eval order
  ASSERT_EQ(map.columns.size(), 4u);
  for (const auto& row : map.values) {
    double sum = 0;
    for (double v : row) sum += v;
    EXPECT_NEAR(sum, 1.0, 1e-6);  // a mean of weight vectors that each sum to 1
  }
  EXPECT_FALSE(cv::imread(png).empty());
  for (const auto& f : {ckpt, json, png}) fs::remove(f);
}

// fdp_learner eval --video/--sheet films the first evaluated episode of a learned policy: one
// frame per state (the reset state and one after each of the task's 150 steps) at the size asked.
TEST(Videos, EvalFilmsTheFirstEpisodeOfALearnedPolicy) {
  auto config =
      policy::load_config(std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt");
  const auto ckpt = temp("film.pb").string(), mp4 = temp("film.mp4").string(),
             sheet = temp("film.png").string(), json = temp("film.json").string();
  policy::Policy::from_config(config).save(ckpt);
  const std::string cmd = fmt::format(
      "{} eval --checkpoint {} --task reach --episodes 1 --json {} --video {} --sheet {} "
      "--video-size 96x64 > /dev/null 2>&1",
      FDP_LEARNER_BIN, ckpt, json, mp4, sheet);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  cv::VideoCapture video(mp4);
  ASSERT_TRUE(video.isOpened()) << mp4;
  int frames = 0;
  cv::Mat frame;
  while (video.read(frame)) {
    EXPECT_EQ(frame.cols, 96);
    EXPECT_EQ(frame.rows, 64);
    ++frames;
  }
  // Episodes run the task's whole length (150 steps), success or not.
  EXPECT_EQ(frames, sim::load_task("reach")->max_steps() + 1);
  EXPECT_EQ(report::read(json).tasks.at(0).detail.size(), 1u);
  EXPECT_FALSE(cv::imread(sheet).empty());
  for (const auto& f : {ckpt, mp4, sheet, json}) fs::remove(f);
}

}  // namespace
}  // namespace fdp::learner::plot
