#pragma once
// A task: the immutable description of one manipulation task (task spec + compiled mjModel), with
// every name the spec uses resolved to a MuJoCo id. Shared read-only by all environments of the
// task; episode state lives in Env (env.h).
//
//   auto task = fdp::sim::Task::load("sim_worker/tasks/reach.pbtxt");
//
// Errors (fdp::InputError) carry the spec file, the line and the offending name:
//   "reach.pbtxt:7: obj0.site names missing site 'handel' (MJCF reach.xml)".
#include <mujoco/mujoco.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fdp/task_spec.pb.h"

namespace fdp::sim {

struct ResolvedReset {
  enum class Kind { kFreeBody, kMocapBody, kJoint };
  Kind kind;
  std::string name;
  int qpos_adr = -1;     // free body: its free joint's qpos; joint: the joint's qpos
  int mocap_id = -1;     // mocap body index into mjData::mocap_pos
  int dim = 3;           // 3 for positions, 1 for joints
  int relative_to = -1;  // index of an earlier reset entry, or -1
  std::vector<double> lo, hi;
};

struct ResolvedPredicate {
  enum class Kind { kSiteDistance, kAxisDistance, kJointAbove, kJointBelow };
  Kind kind;
  int site_a = -1, site_b = -1, axis = -1, qpos_adr = -1;
  double value = 0;
};

class Task {
 public:
  // Parses the spec (text format), loads its MJCF and resolves every name. Throws InputError.
  static std::shared_ptr<const Task> load(const std::string& spec_path);
  // Hands over a model for the MJCF path a spec resolves to (the Task owns and deletes it),
  // or throws fdp::Error: how a caller that holds compiled models (the spec fuzzer) parses many
  // specs without compiling an MJCF for each.
  using ModelSource = std::function<mjModel*(const std::string& mjcf_path)>;
  // Task::load on spec text already read; `spec_path` names it in errors and anchors the MJCF
  // path. Without a source the MJCF is compiled from its file.
  static std::shared_ptr<const Task> parse(std::string spec_text, const std::string& spec_path,
                                           const ModelSource& source = nullptr);
  ~Task();
  Task(const Task&) = delete;
  Task& operator=(const Task&) = delete;

  const pb::TaskSpec& spec() const { return spec_; }
  const std::string& name() const { return spec_.name(); }
  int task_id() const { return spec_.task_id(); }
  int max_steps() const { return spec_.max_steps(); }
  const mjModel* model() const { return model_; }
  const std::string& spec_path() const { return spec_path_; }
  const std::string& mjcf_path() const { return mjcf_path_; }
  const std::string& spec_text() const { return spec_text_; }
  // robomimic-style env_args JSON: env_name, type, env_kwargs (spec text, layouts, timing).
  std::string env_args_json() const;

  // Id of the named camera ("" = the spec's camera); throws InputError listing the cameras.
  int camera(const std::string& name) const;

  // Index of the strategy with this name; throws InputError listing the known names.
  int strategy_index(const std::string& name) const;
  std::vector<std::string> strategy_names() const;

  // Resolved ids.
  int hand_body = -1, tcp_site = -1, mocap_id = -1, camera_id = -1;
  int finger_qpos[2] = {-1, -1};
  int finger_act[2] = {-1, -1};
  int obj_site[2] = {-1, -1};
  int goal_site = -1;
  double hand_subtree_mass = 0;
  std::vector<ResolvedReset> resets;
  std::vector<ResolvedPredicate> success;

 private:
  Task() = default;
  pb::TaskSpec spec_;
  std::string spec_path_, mjcf_path_, spec_text_;
  mjModel* model_ = nullptr;
};

// Number of MuJoCo warnings reported (through the fdp "sim" logger) since start-up. Tests assert
// it stays zero, as MuJoCo's own test fixture does.
int mujoco_warning_count();

}  // namespace fdp::sim
