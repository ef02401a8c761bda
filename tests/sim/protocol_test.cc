// The evaluation protocol: collections and evaluations draw disjoint seeds by default, a
// dataset's demo seeds are what the seed check compares with, an evaluation that replays
// training seeds says so (report and JSON), and the chunk-execution knobs (ExecuteFirst,
// OpenLoopScripted) do what they claim.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "common/error.h"
#include "data/provenance.h"
#include "sim_worker/chunking.h"
#include "sim_worker/collect.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"

namespace fdp::sim {
namespace {
namespace fs = std::filesystem;

class ProtocolTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("fdp_protocol_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    CollectOptions o;  // the defaults every collection uses
    o.episodes = 4;
    o.threads = 1;
    summary_ = collect(load_task("reach"), data(), o);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static std::string data() { return (dir_ / "reach.hdf5").string(); }
  static EvalReport scripted_eval(EvalOptions o) {
    o.threads = 1;
    return evaluate(
        {load_task("reach")}, [] { return std::make_unique<ScriptedPolicy>(); }, o);
  }
  static fs::path dir_;
  static CollectSummary summary_;
};
fs::path ProtocolTest::dir_;
CollectSummary ProtocolTest::summary_;

TEST_F(ProtocolTest, DefaultSeedRangesAreDisjoint) {
  EXPECT_EQ(CollectOptions{}.seed, data::kFirstCollectSeed);
  EXPECT_EQ(EvalOptions{}.seed, data::kFirstEvalSeed);
  // The dataset records the seeds its demos came from: kFirstCollectSeed + k.
  auto seen = data::TrainingSeeds::of_datasets({data()});
  EXPECT_EQ(seen.demos(), 4u);
  EXPECT_EQ(seen.unrecorded(), 0u);
  std::vector<uint64_t> first;
  for (int k = 0; k < summary_.attempts; ++k) first.push_back(data::kFirstCollectSeed + k);
  EXPECT_EQ(seen.overlap("reach", first).size(), 4u);
  EXPECT_TRUE(seen.overlap("push", first).empty());  // another task's seeds are other episodes

  EvalOptions o;
  o.episodes = 3;
  o.trained_on = seen;
  auto report = scripted_eval(o);
  EXPECT_TRUE(report.seed_check.known);
  EXPECT_EQ(report.seed_check.overlapping(), 0u);
  EXPECT_EQ(report.tasks.at(0).episodes.at(0).seed, data::kFirstEvalSeed);
  const auto json = report::to_json(to_report(report));
  EXPECT_EQ(json["held_out"], true) << json;
  EXPECT_EQ(json["training_sources"], json::Json::array({data()})) << json;
  EXPECT_TRUE(json["tasks"][0].contains("ci95_low")) << json;
}

TEST_F(ProtocolTest, ReplayedTrainingSeedsAreReported) {
  EvalOptions o;
  o.episodes = 6;
  o.seed = 2;  // seeds 2..7 overlap the demos' 0..3 at 2 and 3 (all four collected succeed)
  ASSERT_EQ(summary_.attempts, 4) << "a reach demo failed; the seeds below assume 0..3";
  o.trained_on = data::TrainingSeeds::of_datasets({data()});
  auto report = scripted_eval(o);
  ASSERT_EQ(report.seed_check.overlap.count("reach"), 1u);
  EXPECT_EQ(report.seed_check.overlap.at("reach"), (std::vector<uint64_t>{2, 3}));
  EXPECT_NE(report.seed_check.summary().find("OVERLAP: 2 evaluated episodes"), std::string::npos)
      << report.seed_check.summary();
  const auto json = report::to_json(to_report(report));
  EXPECT_EQ(json["held_out"], false) << json;
  EXPECT_EQ(json["overlapping_seeds"], json::Json({{"reach", {2, 3}}})) << json;
  std::FILE* f = std::tmpfile();
  print_report(f, report);
  std::rewind(f);
  char buf[4096] = {};
  buf[std::fread(buf, 1, sizeof buf - 1, f)] = 0;
  std::fclose(f);
  EXPECT_NE(std::string(buf).find("initial states OVERLAP"), std::string::npos) << buf;
}

TEST_F(ProtocolTest, WithoutProvenanceTheReportSaysUnchecked) {
  EvalOptions o;
  o.episodes = 1;
  auto report = scripted_eval(o);
  EXPECT_FALSE(report.seed_check.known);
  EXPECT_TRUE(report::to_json(to_report(report))["held_out"].is_null());
  EXPECT_EQ(report.seed_check.summary().rfind("unchecked", 0), 0u);
}

// Returns chunks of 8 numbered "stay" actions and counts its calls.
class CountingPolicy : public Policy {
 public:
  explicit CountingPolicy(int* calls) : calls_(calls) {}
  std::string name() const override { return "counting"; }
  void reset(const Task&, uint64_t) override {}
  std::vector<Action> act(const std::vector<const Observation*>& h) override {
    ++*calls_;
    const auto& o = *h.back();
    return std::vector<Action>(8, Action{o.low_dim[0], o.low_dim[1], o.low_dim[2], -1});
  }

 private:
  int* calls_;
};

TEST(sim_chunking, ExecuteFirstReplansEveryNSteps) {
  auto task = load_task("reach");
  for (const int n : {1, 3, 8, 20}) {
    int calls = 0;
    ExecuteFirst p(std::make_unique<CountingPolicy>(&calls), n);
    Env env(task);
    EpisodeOptions eo;
    eo.max_steps = 40;
    run_episode(env, p, eo);
    const int per_chunk = std::min(n, 8);
    EXPECT_EQ(calls, (40 + per_chunk - 1) / per_chunk) << "n = " << n;
  }
  EXPECT_THROW(ExecuteFirst(std::make_unique<CountingPolicy>(nullptr), 0), Error);
}

TEST(sim_chunking, OpenLoopOfOneStepIsTheClosedLoopDemonstrator) {
  auto task = load_task("push");
  for (uint64_t seed : {1000000u, 1000001u, 1000002u}) {
    Env a(task), b(task);
    ScriptedPolicy closed;
    OpenLoopScripted open("mixed", 1);
    EpisodeOptions eo;
    eo.seed = seed;
    EpisodeRecord ra, rb;
    auto x = run_episode(a, closed, eo, &ra);
    auto y = run_episode(b, open, eo, &rb);
    EXPECT_EQ(x.success, y.success);
    EXPECT_EQ(x.tag, y.tag);
    ASSERT_EQ(ra.actions.size(), rb.actions.size());
    EXPECT_EQ(ra.actions, rb.actions) << "seed " << seed;
  }
}

TEST(sim_chunking, OpenLoopPlansFollowTheImaginedHand) {
  // From one observation the plan's targets move on as the imagined hand does (a far waypoint:
  // the hand advances kMaxMotionPerStep a step), instead of repeating the first action.
  auto task = load_task("reach");
  Env env(task);
  auto obs = env.reset(1000000);
  OpenLoopScripted open("direct", 8);
  open.reset(*task, 1000000);
  auto plan = open.act({&obs});
  ASSERT_EQ(plan.size(), 8u);
  for (size_t i = 1; i < plan.size(); ++i) {
    double d = 0;
    for (int k = 0; k < 3; ++k) d += (plan[i][k] - plan[i - 1][k]) * (plan[i][k] - plan[i - 1][k]);
    EXPECT_GT(std::sqrt(d), 1e-6) << "step " << i << ": the plan stood still";
    EXPECT_LE(std::sqrt(d), 0.03 + 1e-9) << "step " << i;
  }
}

}  // namespace
}  // namespace fdp::sim
