// The evaluation report schema: what is written reads back the same, non-finite numbers are
// null, reports of the version-less schema still read, and hostile files are refused by name.
#include "report/eval_report.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "common/error.h"

namespace fdp::report {
namespace {

EvalReport sample() {
  EvalReport r;
  r.evaluator = "fdp_ctl eval";
  r.policy = "router";
  r.policy_detail = "top-2";
  r.seed = 1000000;
  r.episodes_per_task = 3;
  r.execute = 4;
  r.seed_check.known = true;
  r.seed_check.sources = {"reach.hdf5"};
  r.seed_check.overlap["reach"] = {1000001};
  r.metrics = {{"act_ms_p50", 2.5}, {"router_weight.reach.0", 0.75}};
  r.distributed = Distributed{"e1", 12.5, {"w1", "w2"}, 1, 2};
  r.tasks.push_back(TaskResult::from("reach", 0,
                                     {{0, 1000000, "direct", true, 40, 3.5, "w1", 1, false, ""},
                                      {1, 1000001, "over-top", false, 150, 0.25, "w2", 2, true, ""},
                                      {2, 1000002, "direct", true, 60, 2.0, "w1", 1, false, ""}}));
  r.tasks.push_back(
      TaskResult::from("push", 1, {{0, 1000000, "", false, 0, 0, "", 3, true, "worker lost"}}));
  return r;
}

std::string temp(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (std::to_string(getpid()) + "_" + name))
      .string();
}

TEST(EvalReport, SummariesAreTheEpisodes) {
  const auto r = sample();
  const auto& reach = r.tasks[0];
  EXPECT_EQ(reach.episodes, 3);
  EXPECT_EQ(reach.successes, 2);
  EXPECT_DOUBLE_EQ(reach.mean_steps, (40 + 150 + 60) / 3.0);
  EXPECT_EQ(reach.per_tag.at("direct"), (std::pair<int64_t, int64_t>{2, 2}));
  EXPECT_EQ(reach.per_tag.at("over-top"), (std::pair<int64_t, int64_t>{1, 0}));
  // An episode that never ran is not counted, and says so.
  EXPECT_EQ(r.tasks[1].episodes, 0);
  EXPECT_EQ(r.tasks[1].not_run, 1);
  EXPECT_EQ(r.episodes(), 3);
  EXPECT_EQ(r.successes(), 2);
  // Wilson interval of 2/3, computed independently: centre (p + z^2/2n) / (1 + z^2/n).
  const double z = 1.959964, n = 3, p = 2.0 / 3, d = 1 + z * z / n;
  const double c = (p + z * z / (2 * n)) / d,
               h = z * std::sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d;
  EXPECT_NEAR(reach.ci95().first, c - h, 1e-12);
  EXPECT_NEAR(reach.ci95().second, c + h, 1e-12);
}

TEST(EvalReport, RoundTripsThroughAFile) {
  const auto r = sample();
  const auto path = temp("round.json");
  write(path, r);
  const auto back = read(path);
  EXPECT_EQ(back.evaluator, r.evaluator);
  EXPECT_EQ(back.policy, r.policy);
  EXPECT_EQ(back.policy_detail, r.policy_detail);
  EXPECT_EQ(back.seed, r.seed);
  EXPECT_EQ(back.episodes_per_task, r.episodes_per_task);
  EXPECT_EQ(back.execute, r.execute);
  EXPECT_EQ(back.seed_check.known, true);
  EXPECT_EQ(back.seed_check.sources, r.seed_check.sources);
  EXPECT_EQ(back.seed_check.overlap, r.seed_check.overlap);
  EXPECT_EQ(back.metrics, r.metrics);
  EXPECT_EQ(back.distributed, r.distributed);
  EXPECT_EQ(back.tasks, r.tasks);
  // The written keys: one schema, versioned.
  const auto j = json::read_file(path, "report");
  EXPECT_EQ(j["schema"], kSchema);
  EXPECT_EQ(j["schema_version"], kSchemaVersion);
  EXPECT_EQ(j["held_out"], false);
  EXPECT_EQ(j["tasks"][0]["episodes_detail"][1]["steps"], 150);
  EXPECT_EQ(j["tasks"][1]["not_run"], 1);
  std::filesystem::remove(path);
}

// A report write that cannot finish (a file-size limit, as a full disk would) leaves the previous
// report byte for byte and no temporary beside it, and names the report and the reason.
// test_main ignores SIGXFSZ, so the limit is an EFBIG error rather than the end of the process.
TEST(EvalReport, AFailedWriteLeavesTheOldReportAndNoTemporary) {
  const auto dir = std::filesystem::path(temp("fsize"));
  std::filesystem::create_directories(dir);
  const auto path = (dir / "report.json").string();
  auto small = sample();
  small.tasks.resize(1);
  write(path, small);
  std::ifstream in(path, std::ios::binary);
  const std::string before((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto big = sample();
  for (int i = 0; i < 200; ++i) big.tasks.push_back(big.tasks[0]);
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  rlimit limit = old_limit;
  limit.rlim_cur = before.size() + 64;  // the old report fits, the new one does not
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  std::string err;
  try {
    write(path, big);
  } catch (const Error& e) {
    err = e.what();
  }
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &old_limit), 0);
  EXPECT_NE(err.find("evaluation report " + path), std::string::npos) << err;
  EXPECT_NE(err.find("File too large"), std::string::npos) << err;
  EXPECT_NE(err.find("the old file is untouched"), std::string::npos) << err;
  std::ifstream again(path, std::ios::binary);
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(again)), std::istreambuf_iterator<char>()),
            before)
      << "the old report changed";
  for (const auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().filename(), "report.json") << "left behind: " << e.path();
  write(path, big);  // without the limit the same write succeeds
  EXPECT_EQ(read(path).tasks.size(), big.tasks.size());
  std::filesystem::remove_all(dir);
}

TEST(EvalReport, NonFiniteNumbersAreNullAndReadBackAsNaN) {
  auto r = sample();
  r.metrics.emplace_back("loss", std::nan(""));
  r.metrics.emplace_back("inf", INFINITY);
  const auto text = json::dump(to_json(r));
  EXPECT_EQ(text.find("nan"), std::string::npos) << text;
  EXPECT_EQ(text.find("inf\":i"), std::string::npos) << text;
  EXPECT_NE(text.find("\"loss\":null"), std::string::npos) << text;
  const auto back = from_json(json::parse(text, "text"), "text");
  EXPECT_TRUE(std::isnan(back.metrics.at(2).second));
  EXPECT_TRUE(std::isnan(back.metrics.at(3).second));
}

TEST(EvalReport, ReadsTheVersionlessReportsOfEarlierBuilds) {
  // fdp_sim eval before the schema: "length" per episode, "mean_length" per task.
  const auto sim = from_json(json::parse(R"({"policy": "checkpoint", "policy_detail": "a.pb",
      "seed": 1000000, "episodes_per_task": 2, "execute": 0, "successes": 1, "episodes": 2,
      "success_rate": 0.5, "held_out": true, "training_sources": ["d.hdf5"],
      "overlapping_seeds": {}, "metrics": {"act_ms_p50": 1.5}, "tasks": [{"task": "reach",
      "task_id": 0, "episodes": 2, "successes": 1, "success_rate": 0.5, "ci95_low": 0.09,
      "ci95_high": 0.9, "mean_length": 95, "per_tag": {"": {"episodes": 2, "successes": 1}},
      "episodes_detail": [{"seed": 1000000, "tag": "", "success": true, "length": 40},
                          {"seed": 1000001, "tag": "", "success": false, "length": 150}]}]})",
                                         "v0"),
                             "v0");
  ASSERT_EQ(sim.tasks.size(), 1u);
  EXPECT_EQ(sim.tasks[0].successes, 1);
  EXPECT_EQ(sim.tasks[0].detail[1].steps, 150);
  EXPECT_TRUE(sim.seed_check.known);
  EXPECT_FALSE(sim.distributed.has_value());
  // fdp_ctl eval before the schema: distributed figures at the top level, "steps".
  const auto ctl = from_json(json::parse(R"({"eval_id": "e7", "seconds": 3.5, "reassigned": 1,
      "duplicates": 0, "held_out": null, "training_sources": [], "overlapping_seeds": {},
      "tasks": [{"task": "push", "task_id": 1, "episodes": 1, "successes": 0,
      "mean_steps": 200, "episodes_detail": [{"index": 0, "seed": 5, "success": false,
      "steps": 200, "total_reward": 0.5, "worker": "w", "attempts": 2, "rerun": true,
      "error": ""}]}]})",
                                         "v0 ctl"),
                             "v0 ctl");
  ASSERT_TRUE(ctl.distributed.has_value());
  EXPECT_EQ(ctl.distributed->eval_id, "e7");
  EXPECT_EQ(ctl.distributed->reassigned, 1u);
  EXPECT_FALSE(ctl.seed_check.known);
  EXPECT_TRUE(ctl.tasks[0].detail[0].rerun);
}

void expect_refused(const std::string& text, const std::string& needle) {
  try {
    from_json(json::parse(text, "hostile.json"), "hostile.json");
    ADD_FAILURE() << "accepted: " << text;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("hostile.json"), std::string::npos) << e.what();
  }
}

TEST(EvalReport, HostileReportsAreRefusedByName) {
  const std::string v1 = R"("schema": "fdp.eval_report", "schema_version": 1, )";
  expect_refused(R"({"schema": "fdp.eval_report", "schema_version": 9, "tasks": []})",
                 "schema_version 9");
  expect_refused(R"({"schema": "other", "schema_version": 1, "tasks": []})", "other");
  expect_refused("{" + v1 + R"("tasks": [{"task": "reach", "episodes": 2, "successes": 3}]})",
                 "3 successes of 2 episodes");
  expect_refused("{" + v1 + R"("tasks": [{"task": "reach", "episodes": 5, "successes": 1,
      "episodes_detail": [{"seed": 1, "success": true, "steps": 3}]}]})",
                 "its episodes_detail 1 of 1");
  expect_refused("{" + v1 + R"("tasks": [{"task": "reach", "episodes": "many", "successes": 1}]})",
                 "\"episodes\" must be an integer");
  expect_refused("{" + v1 + R"("tasks": [{"task": "reach", "task_id": 99999999999,
      "episodes": 1, "successes": 1}]})",
                 "\"task_id\" = 99999999999 is out of range");
  expect_refused("{" + v1 + R"("tasks": [{"episodes": 1, "successes": 1}]})", "missing \"task\"");
  expect_refused("{" + v1 + R"("tasks": {}})", "\"tasks\" must be an array");
  expect_refused("{" + v1 + R"("metrics": {"x": "y"}, "tasks": []})", "\"x\" must be a number");
  expect_refused("{" + v1 + R"("overlapping_seeds": {"reach": [-1]}, "held_out": false,
      "tasks": []})",
                 "-1 is not a seed");
  expect_refused("[1, 2]", "expected a JSON object");
  try {
    json::parse("{\"tasks\": [", "truncated.json");
    ADD_FAILURE() << "truncated JSON parsed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated.json"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read(temp("missing.json")), InputError);
}

}  // namespace
}  // namespace fdp::report
