// Task specs: the suite loads, and bad specs / MJCF fail with file, line and name.
#include <gtest/gtest.h>

#include <set>

#include "common/error.h"
#include "common/json.h"
#include "sim_worker/layout.h"
#include "sim_worker/suite.h"
#include "sim_worker/task.h"
#include "test_util.h"

namespace fdp::sim {
namespace {

using ::fdp::sim::testing::temp_task_dir;
using ::fdp::sim::testing::write_file;

const char* kMjcf = R"(<mujoco model="t">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="goal" mocap="true" pos="0 0.7 0.1"><site name="goal" size="0.02"/></body>
  </worldbody>
</mujoco>
)";

// Expects load(spec) to throw an InputError whose message contains every fragment.
void expect_error(const std::string& spec_path, const std::vector<std::string>& fragments) {
  try {
    Task::load(spec_path);
    FAIL() << "expected an error loading " << spec_path;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& f : fragments)
      EXPECT_NE(msg.find(f), std::string::npos) << msg << "\n  missing: " << f;
  }
}

TEST(sim_suite, LoadsAtLeastTwelveTasksWithUniqueIdsAndTwoStrategiesEach) {
  auto tasks = load_suite();
  ASSERT_GE(tasks.size(), 12u);
  std::set<int> ids;
  std::set<std::string> names;
  for (const auto& t : tasks) {
    EXPECT_TRUE(ids.insert(t->task_id()).second) << t->name();
    EXPECT_TRUE(names.insert(t->name()).second);
    EXPECT_GE(t->spec().strategy_size(), 2) << t->name();
    EXPECT_DOUBLE_EQ(t->model()->opt.timestep, kTimestep) << t->name();
    EXPECT_EQ(t->model()->opt.cone, mjCONE_ELLIPTIC) << t->name();
    EXPECT_EQ(t->model()->opt.solver, mjSOL_NEWTON) << t->name();
    EXPECT_GE(t->finger_act[0], 0);
    EXPECT_FALSE(t->success.empty());
  }
  for (const char* n :
       {"reach", "push", "pick-place", "drawer-open", "drawer-close", "door-open", "door-close",
        "window-open", "window-close", "button-press", "peg-insert-side", "reach-wall"})
    EXPECT_TRUE(names.count(n)) << n;
  EXPECT_EQ(mujoco_warning_count(), 0);
}

TEST(sim_suite, UnknownTaskNameListsKnownOnes) {
  try {
    load_task("no-such-task");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-task"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("pick-place"), std::string::npos) << e.what();
  }
}

// Names from the network: a path (absolute, relative, or a name climbing out of the tasks
// directory) is refused before any file is opened, while the same spec loads by name.
TEST(sim_suite, NamesFromPeersAreNamesNotPaths) {
  const auto dir = default_tasks_dir();
  EXPECT_EQ(load_named_task("reach", dir)->name(), "reach");
  for (const std::string bad :
       {dir + "/reach.pbtxt", std::string("../tasks/reach"), std::string("reach/../reach"),
        std::string("/etc/passwd"), std::string(""), std::string(65, 'a')}) {
    try {
      load_named_task(bad, dir);
      ADD_FAILURE() << "'" << bad << "' was loaded";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("is not a task name"), std::string::npos) << e.what();
    }
  }
  // The local CLI still takes a spec path.
  EXPECT_EQ(load_task(dir + "/reach.pbtxt", dir)->name(), "reach");
}

TEST(sim_task_spec, MissingSiteNamesFileLineAndName) {
  const auto dir = temp_task_dir("missing_site");
  write_file(dir, "t.xml", kMjcf);
  const auto spec = write_file(dir, "t.pbtxt", R"(name: "t"
task_id: 0
mjcf: "t.xml"
goal_site: "goal"
obj0 {
  site: "handel"
}
success { site_distance { site_a: "tcp" site_b: "goal" below: 0.05 } }
strategy { name: "a" waypoint { ref: GOAL } }
)");
  expect_error(spec, {spec + ":6", "obj0.site", "'handel'", "t.xml"});
}

TEST(sim_task_spec, MissingJointInPredicateNamesLine) {
  const auto dir = temp_task_dir("missing_joint");
  write_file(dir, "t.xml", kMjcf);
  const auto spec = write_file(dir, "t.pbtxt", R"(name: "t"
mjcf: "t.xml"
goal_site: "goal"
success { site_distance { site_a: "tcp" site_b: "goal" below: 0.05 } }
success {
  joint_above { joint: "hinge" value: 0.3 }
}
strategy { name: "a" waypoint { ref: GOAL } }
)");
  expect_error(spec, {spec + ":6", "success[1].joint_above.joint", "joint 'hinge'"});
}

TEST(sim_task_spec, MissingBodyInResetNamesLine) {
  const auto dir = temp_task_dir("missing_body");
  write_file(dir, "t.xml", kMjcf);
  const auto spec = write_file(dir, "t.pbtxt", R"(name: "t"
mjcf: "t.xml"
goal_site: "goal"
reset { mocap_body: "goal" lo: [0, 0.6, 0.1] hi: [0, 0.7, 0.2] }
reset {
  free_body: "puck" lo: [0, 0, 0] hi: [0, 0, 0]
}
success { site_distance { site_a: "tcp" site_b: "goal" below: 0.05 } }
strategy { name: "a" waypoint { ref: GOAL } }
)");
  expect_error(spec, {spec + ":6", "reset[1].free_body", "body 'puck'"});
}

TEST(sim_task_spec, ResetRangeWithWrongArityOrInvertedBoundsFails) {
  const auto dir = temp_task_dir("reset_arity");
  write_file(dir, "t.xml", kMjcf);
  const std::string head = "name: \"t\"\nmjcf: \"t.xml\"\ngoal_site: \"goal\"\n";
  const std::string tail =
      "success { site_distance { site_a: \"tcp\" site_b: \"goal\" below: 0.05 } }\n"
      "strategy { name: \"a\" waypoint { ref: GOAL } }\n";
  auto spec =
      write_file(dir, "a.pbtxt",
                 head + "reset { mocap_body: \"goal\" lo: [0, 0.6] hi: [0, 0.7, 0.2] }\n" + tail);
  expect_error(spec, {"needs 3 values", "got 2 and 3"});
  spec = write_file(
      dir, "b.pbtxt",
      head + "reset { mocap_body: \"goal\" lo: [0, 0.8, 0.1] hi: [0, 0.7, 0.2] }\n" + tail);
  expect_error(spec, {"lo[1] = 0.8 > hi[1] = 0.7"});
}

TEST(sim_task_spec, TextFormatErrorHasLineAndColumn) {
  const auto dir = temp_task_dir("syntax");
  write_file(dir, "t.xml", kMjcf);
  const auto spec = write_file(dir, "t.pbtxt", "name: \"t\"\nmjcf: \"t.xml\"\nmax_stepz: 3\n");
  expect_error(spec, {spec + ":3:", "max_stepz"});
}

TEST(sim_task_spec, MjcfRejectedByMujocoNamesTheFile) {
  const auto dir = temp_task_dir("bad_mjcf");
  write_file(dir, "t.xml", R"(<mujoco model="t">
  <include file="common/scene_assets.xml"/>
  <worldbody>
    <include file="common/scene_world.xml"/>
    <body name="b"><joint name="j" type="hinge"/><geom size="0.1" colour="red"/></body>
  </worldbody>
</mujoco>
)");
  const auto spec = write_file(dir, "t.pbtxt", R"(name: "t"
mjcf: "t.xml"
success { joint_above { joint: "j" value: 0.3 } }
strategy { name: "a" waypoint { } }
)");
  // MuJoCo's message carries the element and line; ours adds the MJCF file and the spec line.
  expect_error(spec, {"MuJoCo rejected MJCF", dir + "/t.xml", spec + ":2", "colour", "line 5"});
}

TEST(sim_task_spec, WaypointReferringToUnobservedSlotFails) {
  const auto dir = temp_task_dir("slot");
  write_file(dir, "t.xml", kMjcf);
  const auto spec = write_file(dir, "t.pbtxt", R"(name: "t"
mjcf: "t.xml"
goal_site: "goal"
success { site_distance { site_a: "tcp" site_b: "goal" below: 0.05 } }
strategy {
  name: "a"
  waypoint {
    ref: OBJ1
  }
}
)");
  expect_error(spec, {spec + ":8", "OBJ1", "does not observe"});
}

TEST(sim_task_spec, UserTaskLoadsWithoutRecompiling) {
  const auto dir = temp_task_dir("user");
  write_file(dir, "t.xml", kMjcf);
  write_file(dir, "mine.pbtxt", R"(name: "mine"
task_id: 42
mjcf: "t.xml"
max_steps: 80
goal_site: "goal"
reset { mocap_body: "goal" lo: [-0.1, 0.6, 0.1] hi: [0.1, 0.7, 0.2] }
success { site_distance { site_a: "tcp" site_b: "goal" below: 0.05 } }
strategy { name: "a" waypoint { ref: GOAL } }
strategy { name: "b" waypoint { ref: HAND offset: [0, 0, 0.1] freeze: true } waypoint { ref: GOAL } }
)");
  auto suite = load_suite(dir);
  ASSERT_EQ(suite.size(), 1u);
  EXPECT_EQ(suite[0]->name(), "mine");
  EXPECT_EQ(suite[0]->task_id(), 42);
  EXPECT_EQ(suite[0]->strategy_index("b"), 1);
  EXPECT_THROW(suite[0]->strategy_index("c"), InputError);
  const std::string args = suite[0]->env_args_json();
  const auto j = json::parse(args, "env_args");
  EXPECT_EQ(j["env_name"], "mine") << args;
  EXPECT_EQ(j["env_kwargs"]["task_id"], 42);
  // The spec's text is embedded (escaped in the JSON, whole once parsed).
  EXPECT_NE(j["env_kwargs"]["task_spec"].get<std::string>().find("goal_site: \"goal\""),
            std::string::npos)
      << args;
}

}  // namespace
}  // namespace fdp::sim
