#include "sim_worker/task.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <atomic>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>

#include "common/error.h"
#include "common/json.h"
#include "common/log.h"
#include "sim_worker/layout.h"

namespace fdp::sim {
namespace {

namespace gp = google::protobuf;

std::atomic<int> g_warnings{0};

void on_mujoco_warning(const char* msg) {
  g_warnings++;
  fdp::log::get("sim")->warn("MuJoCo: {}", msg);
}

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] { mju_user_warning = on_mujoco_warning; });
}

class CollectFirstError : public gp::io::ErrorCollector {
 public:
  void AddError(int line, gp::io::ColumnNumber column, const std::string& message) override {
    if (line_ < 0) {
      line_ = line + 1;
      column_ = column + 1;
      message_ = message;
    }
  }
  int line_ = -1, column_ = -1;
  std::string message_;
};

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("task spec {}: cannot open file", path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string dirname_of(const std::string& path) {
  auto pos = path.find_last_of('/');
  return pos == std::string::npos ? std::string(".") : path.substr(0, pos);
}

// Line (1-based) of `field` (optionally element `index`) in the message `tree` describes, or 0.
int line_of(const gp::TextFormat::ParseInfoTree* tree, const gp::Message& msg, const char* field,
            int index = -1) {
  if (!tree) return 0;
  const auto* fd = msg.GetDescriptor()->FindFieldByName(field);
  if (!fd) return 0;
  auto loc = tree->GetLocation(fd, index);
  return loc.line >= 0 ? loc.line + 1 : 0;
}

const gp::TextFormat::ParseInfoTree* nested(const gp::TextFormat::ParseInfoTree* tree,
                                            const gp::Message& msg, const char* field,
                                            int index = -1) {
  if (!tree) return nullptr;
  const auto* fd = msg.GetDescriptor()->FindFieldByName(field);
  return fd ? tree->GetTreeForNested(fd, index) : nullptr;
}

// "spec.pbtxt:7", or the path alone when the line is unknown (0).
std::string at_line(const std::string& path, int line) {
  return line > 0 ? fmt::format("{}:{}", path, line) : path;
}

// Resolves the names a parsed spec uses against its compiled model; every error names the
// spec file and line, the task and the MJCF.
class SpecNames {
 public:
  SpecNames(const pb::TaskSpec& spec, const gp::TextFormat::ParseInfoTree* tree,
            const std::string& spec_path, const mjModel* model, const std::string& mjcf)
      : s(spec), tree_(tree), spec_path_(spec_path), m(model), mjcf_(mjcf) {}

  // The shared gripper (common/scene_world.xml) and the task's camera.
  void gripper(Task& t) const {
    t.hand_body = need(mjOBJ_BODY, "hand", "the scene (gripper)", 0);
    t.tcp_site = need(mjOBJ_SITE, "tcp", "the scene (gripper)", 0);
    int mocap_body = need(mjOBJ_BODY, "mocap", "the scene (gripper)", 0);
    t.mocap_id = m->body_mocapid[mocap_body];
    if (t.mocap_id < 0) fail("task {}: body 'mocap' in {} is not a mocap body", s.name(), mjcf_);
    const char* fingers[2] = {"finger_l", "finger_r"};
    for (int i = 0; i < 2; ++i) {
      int j = need(mjOBJ_JOINT, fingers[i], "the scene (gripper)", 0);
      t.finger_qpos[i] = m->jnt_qposadr[j];
      t.finger_act[i] = mj_name2id(m, mjOBJ_ACTUATOR, fingers[i]);
      if (t.finger_act[i] < 0)
        fail("task {}: MJCF {} has no actuator '{}'", s.name(), mjcf_, fingers[i]);
    }
    t.hand_subtree_mass = m->body_subtreemass[t.hand_body];
    t.camera_id = mj_name2id(m, mjOBJ_CAMERA, s.camera().c_str());
    if (t.camera_id < 0)
      fail("{}: task {}: camera names missing camera '{}' (MJCF {})",
           where(line_of(tree_, s, "camera")), s.name(), s.camera(), mjcf_);
  }

  // Observation slots and the goal.
  void slots(Task& t) const {
    const char* slots[2] = {"obj0", "obj1"};
    const pb::ObjectSlot* slot_msgs[2] = {&s.obj0(), &s.obj1()};
    bool has[2] = {s.has_obj0(), s.has_obj1()};
    for (int i = 0; i < 2; ++i) {
      if (!has[i]) continue;
      auto* sub = nested(tree_, s, slots[i]);
      t.obj_site[i] = need(mjOBJ_SITE, slot_msgs[i]->site(), std::string(slots[i]) + ".site",
                           line_of(sub, *slot_msgs[i], "site"));
    }
    if (s.has_goal_site())
      t.goal_site = need(mjOBJ_SITE, s.goal_site(), "goal_site", line_of(tree_, s, "goal_site"));
  }

  std::vector<ResolvedReset> resets() const {
    std::vector<ResolvedReset> out;
    for (int i = 0; i < s.reset_size(); ++i) {
      const auto& r = s.reset(i);
      auto* sub = nested(tree_, s, "reset", i);
      ResolvedReset rr;
      int line = 0;
      switch (r.target_case()) {
        case pb::ResetRange::kFreeBody: {
          line = line_of(sub, r, "free_body");
          int b = need(mjOBJ_BODY, r.free_body(), fmt::format("reset[{}].free_body", i), line);
          int j = m->body_jntadr[b];
          if (m->body_jntnum[b] < 1 || m->jnt_type[j] != mjJNT_FREE)
            fail("{}: task {}: reset[{}].free_body '{}' has no free joint", where(line), s.name(),
                 i, r.free_body());
          rr.kind = ResolvedReset::Kind::kFreeBody;
          rr.name = r.free_body();
          rr.qpos_adr = m->jnt_qposadr[j];
          break;
        }
        case pb::ResetRange::kMocapBody: {
          line = line_of(sub, r, "mocap_body");
          int b = need(mjOBJ_BODY, r.mocap_body(), fmt::format("reset[{}].mocap_body", i), line);
          if (m->body_mocapid[b] < 0)
            fail("{}: task {}: reset[{}].mocap_body '{}' is not a mocap body", where(line),
                 s.name(), i, r.mocap_body());
          rr.kind = ResolvedReset::Kind::kMocapBody;
          rr.name = r.mocap_body();
          rr.mocap_id = m->body_mocapid[b];
          break;
        }
        case pb::ResetRange::kJoint: {
          line = line_of(sub, r, "joint");
          int j = need(mjOBJ_JOINT, r.joint(), fmt::format("reset[{}].joint", i), line);
          if (m->jnt_type[j] != mjJNT_HINGE && m->jnt_type[j] != mjJNT_SLIDE)
            fail("{}: task {}: reset[{}].joint '{}' must be a hinge or slide joint", where(line),
                 s.name(), i, r.joint());
          rr.kind = ResolvedReset::Kind::kJoint;
          rr.name = r.joint();
          rr.qpos_adr = m->jnt_qposadr[j];
          rr.dim = 1;
          break;
        }
        default:
          fail("{}: task {}: reset[{}] names no free_body, mocap_body or joint",
               where(sub ? line_of(tree_, s, "reset", i) : 0), s.name(), i);
      }
      if (r.lo_size() != rr.dim || r.hi_size() != rr.dim)
        fail("{}: task {}: reset[{}] ('{}') needs {} values in lo and hi, got {} and {}",
             where(line), s.name(), i, rr.name, rr.dim, r.lo_size(), r.hi_size());
      for (int k = 0; k < rr.dim; ++k) {
        rr.lo.push_back(r.lo(k));
        rr.hi.push_back(r.hi(k));
        if (r.lo(k) > r.hi(k))
          fail("{}: task {}: reset[{}] ('{}') has lo[{}] = {} > hi[{}] = {}", where(line), s.name(),
               i, rr.name, k, r.lo(k), k, r.hi(k));
      }
      if (r.has_relative_to()) {
        for (int k = 0; k < i; ++k)
          if (out[k].name == r.relative_to() && out[k].dim == 3) rr.relative_to = k;
        if (rr.relative_to < 0 || rr.dim != 3)
          fail("{}: task {}: reset[{}].relative_to '{}' is not an earlier 3-D reset entry",
               where(line_of(sub, r, "relative_to")), s.name(), i, r.relative_to());
      }
      out.push_back(rr);
    }

    return out;
  }

  std::vector<ResolvedPredicate> success() const {
    if (s.success_size() == 0)
      fail("task spec {}: task {} has no success predicate", spec_path_, s.name());
    std::vector<ResolvedPredicate> out;
    for (int i = 0; i < s.success_size(); ++i) {
      const auto& p = s.success(i);
      auto* sub = nested(tree_, s, "success", i);
      ResolvedPredicate rp;
      const auto site_pair = [&](const gp::Message& msg, const std::string& a, const std::string& b,
                                 const char* kind) {
        auto* sub2 = nested(sub, p, kind);
        rp.site_a = need(mjOBJ_SITE, a, fmt::format("success[{}].{}.site_a", i, kind),
                         line_of(sub2, msg, "site_a"));
        rp.site_b = need(mjOBJ_SITE, b, fmt::format("success[{}].{}.site_b", i, kind),
                         line_of(sub2, msg, "site_b"));
      };
      switch (p.kind_case()) {
        case pb::Predicate::kSiteDistance:
          rp.kind = ResolvedPredicate::Kind::kSiteDistance;
          site_pair(p.site_distance(), p.site_distance().site_a(), p.site_distance().site_b(),
                    "site_distance");
          rp.value = p.site_distance().below();
          break;
        case pb::Predicate::kAxisDistance: {
          rp.kind = ResolvedPredicate::Kind::kAxisDistance;
          const auto& a = p.axis_distance();
          site_pair(a, a.site_a(), a.site_b(), "axis_distance");
          rp.axis = a.axis() == "x" ? 0 : a.axis() == "y" ? 1 : a.axis() == "z" ? 2 : -1;
          if (rp.axis < 0)
            fail("{}: task {}: success[{}].axis_distance.axis must be x, y or z, got '{}'",
                 where(line_of(nested(sub, p, "axis_distance"), a, "axis")), s.name(), i, a.axis());
          rp.value = a.below();
          break;
        }
        case pb::Predicate::kJointAbove:
        case pb::Predicate::kJointBelow: {
          bool above = p.kind_case() == pb::Predicate::kJointAbove;
          const auto& jb = above ? p.joint_above() : p.joint_below();
          const char* kind = above ? "joint_above" : "joint_below";
          int j = need(mjOBJ_JOINT, jb.joint(), fmt::format("success[{}].{}.joint", i, kind),
                       line_of(nested(sub, p, kind), jb, "joint"));
          rp.kind =
              above ? ResolvedPredicate::Kind::kJointAbove : ResolvedPredicate::Kind::kJointBelow;
          rp.qpos_adr = m->jnt_qposadr[j];
          rp.value = jb.value();
          break;
        }
        default:
          fail("{}: task {}: success[{}] is empty", where(line_of(tree_, s, "success", i)),
               s.name(), i);
      }
      out.push_back(rp);
    }

    return out;
  }

  // Unique names, waypoints that only refer to what the task observes.
  void check_strategies(const Task& t) const {
    if (s.strategy_size() < 1)
      fail("task spec {}: task {} has no scripted strategy", spec_path_, s.name());
    std::set<std::string> names;
    for (int i = 0; i < s.strategy_size(); ++i) {
      const auto& st = s.strategy(i);
      auto* sub = nested(tree_, s, "strategy", i);
      if (st.name().empty() || !names.insert(st.name()).second)
        fail("{}: task {}: strategy[{}] needs a unique name, got '{}'",
             where(line_of(sub, st, "name")), s.name(), i, st.name());
      if (st.waypoint_size() == 0)
        fail("{}: task {}: strategy '{}' has no waypoints", where(line_of(sub, st, "name")),
             s.name(), st.name());
      for (int w = 0; w < st.waypoint_size(); ++w) {
        const auto& wp = st.waypoint(w);
        int line = line_of(nested(sub, st, "waypoint", w), wp, "offset", 0);
        if (wp.offset_size() != 0 && wp.offset_size() != 3)
          fail("{}: task {}: strategy '{}' waypoint {} needs 3 offset values, got {}", where(line),
               s.name(), st.name(), w, wp.offset_size());
        const bool needs_slot[] = {false, false, wp.ref() == pb::Waypoint::OBJ0,
                                   wp.ref() == pb::Waypoint::OBJ1, wp.ref() == pb::Waypoint::GOAL};
        if ((needs_slot[2] && t.obj_site[0] < 0) || (needs_slot[3] && t.obj_site[1] < 0) ||
            (needs_slot[4] && t.goal_site < 0) ||
            (wp.frame() == pb::Waypoint::FRAME_TOWARD_GOAL && t.goal_site < 0))
          fail(
              "{}: task {}: strategy '{}' waypoint {} refers to {} which the task does not observe",
              where(line_of(nested(sub, st, "waypoint", w), wp, "ref")), s.name(), st.name(), w,
              pb::Waypoint::Ref_Name(wp.ref()));
      }
    }
  }

 private:
  std::string where(int line) const { return at_line(spec_path_, line); }
  int need(int type, const std::string& name, const std::string& what, int line) const {
    const int id = mj_name2id(m, type, name.c_str());
    if (id < 0)
      fail("{}: task {}: {} names missing {} '{}' (MJCF {})", where(line), s.name(), what,
           type == mjOBJ_SITE    ? "site"
           : type == mjOBJ_BODY  ? "body"
           : type == mjOBJ_JOINT ? "joint"
                                 : "object",
           name, mjcf_);
    return id;
  }

  const pb::TaskSpec& s;
  const gp::TextFormat::ParseInfoTree* tree_;
  const std::string& spec_path_;
  const mjModel* m;
  const std::string& mjcf_;
};

// Parses the spec text and checks the fields everything else needs.
void parse_spec(const std::string& text, const std::string& spec_path, pb::TaskSpec* spec,
                gp::TextFormat::ParseInfoTree* tree) {
  gp::TextFormat::Parser parser;
  CollectFirstError errors;
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(tree);
  if (!parser.ParseFromString(text, spec))
    fail("task spec {}:{}:{}: {}", spec_path, errors.line_, errors.column_, errors.message_);
  const pb::TaskSpec& s = *spec;
  if (s.name().empty()) fail("task spec {}: field 'name' is required", spec_path);
  if (s.mjcf().empty())
    fail("task spec {}: field 'mjcf' is required (task {})", spec_path, s.name());
  if (s.max_steps() <= 0)
    fail("{}: task {}: max_steps must be positive, got {}",
         at_line(spec_path, line_of(tree, s, "max_steps")), s.name(), s.max_steps());
}

// Compiles the MJCF.
mjModel* load_model(const pb::TaskSpec& s, const std::string& mjcf_path, const std::string& where) {
  char err[1024] = {0};
  mjModel* m = mj_loadXML(mjcf_path.c_str(), nullptr, err, sizeof(err));
  if (!m) fail("{}: task {}: MuJoCo rejected MJCF {}: {}", where, s.name(), mjcf_path, err);
  if (err[0]) fdp::log::get("sim")->warn("task {}: MJCF {}: {}", s.name(), mjcf_path, err);
  return m;
}

// The model's timestep must be the suite's.
void check_timestep(const mjModel* m, const pb::TaskSpec& s, const std::string& mjcf_path) {
  if (std::abs(m->opt.timestep - kTimestep) > 1e-12) {
    fail("task {}: MJCF {} has timestep {}, expected {} (include common/scene_assets.xml)",
         s.name(), mjcf_path, m->opt.timestep, kTimestep);
  }
}

}  // namespace

int mujoco_warning_count() { return g_warnings.load(); }

Task::~Task() {
  if (model_) mj_deleteModel(model_);
}

std::shared_ptr<const Task> Task::load(const std::string& spec_path) {
  return parse(read_file(spec_path), spec_path);
}

std::shared_ptr<const Task> Task::parse(std::string spec_text, const std::string& spec_path,
                                        const ModelSource& source) {
  install_mujoco_handlers();
  std::shared_ptr<Task> t(new Task());
  t->spec_path_ = spec_path;
  t->spec_text_ = std::move(spec_text);
  gp::TextFormat::ParseInfoTree tree;
  parse_spec(t->spec_text_, spec_path, &t->spec_, &tree);
  const pb::TaskSpec& s = t->spec_;
  t->mjcf_path_ = s.mjcf()[0] == '/' ? s.mjcf() : dirname_of(spec_path) + "/" + s.mjcf();
  // From here on the Task owns the model: an error below deletes it with the Task.
  t->model_ = source ? source(t->mjcf_path_)
                     : load_model(s, t->mjcf_path_, at_line(spec_path, line_of(&tree, s, "mjcf")));
  if (!t->model_) fail("task {}: no model for MJCF {}", s.name(), t->mjcf_path_);
  check_timestep(t->model_, s, t->mjcf_path_);
  const SpecNames names(s, &tree, spec_path, t->model_, t->mjcf_path_);
  names.gripper(*t);
  names.slots(*t);
  t->resets = names.resets();
  t->success = names.success();
  names.check_strategies(*t);
  const mjModel* m = t->model_;
  fdp::log::get("sim")->debug("loaded task {} (id {}) from {}: nq {} nv {} nbody {}", s.name(),
                              s.task_id(), spec_path, m->nq, m->nv, m->nbody);
  return t;
}

int Task::camera(const std::string& name) const {
  if (name.empty()) return camera_id;
  const int id = mj_name2id(model_, mjOBJ_CAMERA, name.c_str());
  if (id >= 0) return id;
  std::string known;
  for (int i = 0; i < model_->ncam; ++i)
    known += std::string(known.empty() ? "" : ", ") + mj_id2name(model_, mjOBJ_CAMERA, i);
  fail("task {}: no camera '{}' (cameras: {})", spec_.name(), name, known);
}

int Task::strategy_index(const std::string& name) const {
  for (int i = 0; i < spec_.strategy_size(); ++i)
    if (spec_.strategy(i).name() == name) return i;
  std::string known;
  for (auto& n : strategy_names()) known += (known.empty() ? "" : ", ") + n;
  fail("task {}: no strategy '{}' (known: {})", spec_.name(), name, known);
}

std::vector<std::string> Task::strategy_names() const {
  std::vector<std::string> out;
  for (const auto& s : spec_.strategy()) out.push_back(s.name());
  return out;
}

std::string Task::env_args_json() const {
  json::Json obs = json::Json::array(), act = json::Json::array();
  for (const auto& f : kObsLayout)
    obs.push_back({{"key", f.name}, {"offset", f.offset}, {"size", f.size}, {"doc", f.doc}});
  for (const auto& f : kActionLayout)
    act.push_back({{"name", f.name}, {"lo", f.lo}, {"hi", f.hi}, {"doc", f.doc}});
  const json::Json kwargs = {{"task_spec", spec_text_},  {"task_spec_path", spec_path_},
                             {"mjcf_path", mjcf_path_},  {"task_id", task_id()},
                             {"max_steps", max_steps()}, {"frame_skip", kFrameSkip},
                             {"timestep", kTimestep},    {"max_motion_per_step", kMaxMotionPerStep},
                             {"camera", spec_.camera()}, {"obs_layout", obs},
                             {"action_layout", act}};
  return json::dump({{"env_name", name()}, {"type", "fdp_mujoco"}, {"env_kwargs", kwargs}});
}

}  // namespace fdp::sim
