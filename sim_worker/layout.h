#pragma once
// The observation and action layouts, identical for every task so that one policy serves all.
//
// Low-dim observation (kObsDim = 22 doubles, world frame, metres):
//   [0:3]   hand_pos     tool-centre point between the fingertips
//   [3:4]   gripper      finger opening (sum of both finger joints), 0 (closed) .. 0.08
//   [4:7]   obj0_pos     object slot 0: position of the site the task names (zeros if unused)
//   [7:11]  obj0_quat    object slot 0: orientation (w, x, y, z) (1 0 0 0 if unused)
//   [11:14] obj1_pos     object slot 1
//   [14:18] obj1_quat
//   [18:21] goal_pos     goal position (zeros if the task has no goal site)
//   [21:22] progress     step / max_steps, in [0, 1]
// plus an integer task id (TaskSpec.task_id), kept apart from the vector.
//
// Action (kActionDim = 4): absolute target for the hand (x, y, z) and a gripper command.
//   x in [-0.45, 0.45], y in [0.2, 1.0], z in [-0.01, 0.5]; gripper in [-1 (open), +1 (closed)].
//   Values outside are clipped. Each step the hand's mocap target moves towards the commanded
//   position by at most kMaxMotionPerStep metres (Euclidean), so a far target is approached at
//   0.8 m/s rather than jumped to.
#include <array>
#include <cstddef>

namespace fdp::sim {

constexpr int kObsDim = 22;
constexpr int kActionDim = 4;
constexpr int kFrameSkip = 5;         // mj_step calls per action
constexpr double kTimestep = 0.0025;  // seconds, checked against the model at load
constexpr double kMaxMotionPerStep = 0.01;
constexpr double kMaxFingerOpening = 0.04;  // per finger joint

struct ObsField {
  const char* name;  // also the HDF5 key under data/demo_<i>/obs/
  int offset;
  int size;
  const char* doc;
};

constexpr std::array<ObsField, 8> kObsLayout = {{
    {"hand_pos", 0, 3, "tool-centre point position (m)"},
    {"gripper", 3, 1, "finger opening, 0 closed .. 0.08 (m)"},
    {"obj0_pos", 4, 3, "object slot 0 site position (m)"},
    {"obj0_quat", 7, 4, "object slot 0 site orientation (w x y z)"},
    {"obj1_pos", 11, 3, "object slot 1 site position (m)"},
    {"obj1_quat", 14, 4, "object slot 1 site orientation (w x y z)"},
    {"goal_pos", 18, 3, "goal position (m)"},
    {"progress", 21, 1, "step / max_steps"},
}};

struct ActionField {
  const char* name;
  double lo, hi;
  const char* doc;
};

constexpr std::array<ActionField, kActionDim> kActionLayout = {{
    {"target_x", -0.45, 0.45, "absolute hand target x (m)"},
    {"target_y", 0.2, 1.0, "absolute hand target y (m)"},
    {"target_z", -0.01, 0.5, "absolute hand target z (m)"},
    {"gripper", -1.0, 1.0, "-1 open .. +1 closed"},
}};

}  // namespace fdp::sim
