#include "sim_worker/env.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/log.h"

namespace fdp::sim {

Action clip_action(const Action& a) {
  Action out;
  for (int i = 0; i < kActionDim; ++i) {
    double v = std::isfinite(a[i]) ? a[i] : 0.0;
    out[i] = std::clamp(v, kActionLayout[i].lo, kActionLayout[i].hi);
  }
  return out;
}

Env::Env(std::shared_ptr<const Task> task) : task_(std::move(task)) {
  data_ = mj_makeData(task_->model());
  FDP_ASSERT(data_ != nullptr, "mj_makeData failed for task {}", task_->name());
  reset(0);
}

Env::~Env() {
  if (data_) mj_deleteData(data_);
}

double Env::uniform(double lo, double hi) {
  // Portable mapping (std::uniform_real_distribution is implementation-defined).
  const double u = static_cast<double>(rng_() >> 11) * 0x1.0p-53;
  return lo + (hi - lo) * u;
}

void Env::apply_gravity_compensation() {
  const mjModel* m = task_->model();
  double* f = data_->xfrc_applied + 6 * task_->hand_body;
  f[2] = -m->opt.gravity[2] * task_->hand_subtree_mass;
}

Observation Env::reset(uint64_t seed) {
  const mjModel* m = task_->model();
  rng_.seed(seed);
  mj_resetData(m, data_);
  std::vector<std::array<double, 3>> sampled(task_->resets.size());
  for (size_t i = 0; i < task_->resets.size(); ++i) {
    const auto& r = task_->resets[i];
    std::array<double, 3> v{};
    for (int k = 0; k < r.dim; ++k) v[k] = uniform(r.lo[k], r.hi[k]);
    if (r.relative_to >= 0)
      for (int k = 0; k < 3; ++k) v[k] += sampled[r.relative_to][k];
    sampled[i] = v;
    switch (r.kind) {
      case ResolvedReset::Kind::kFreeBody:
        for (int k = 0; k < 3; ++k) data_->qpos[r.qpos_adr + k] = v[k];
        break;
      case ResolvedReset::Kind::kMocapBody:
        for (int k = 0; k < 3; ++k) data_->mocap_pos[3 * r.mocap_id + k] = v[k];
        break;
      case ResolvedReset::Kind::kJoint:
        data_->qpos[r.qpos_adr] = v[0];
        break;
    }
  }
  for (int i = 0; i < 2; ++i) {
    data_->qpos[task_->finger_qpos[i]] = kMaxFingerOpening;
    data_->ctrl[task_->finger_act[i]] = kMaxFingerOpening;
  }
  apply_gravity_compensation();
  mj_forward(m, data_);
  steps_ = 0;
  succeeded_ = false;
  first_success_ = -1;
  return observe();
}

StepResult Env::step(const Action& raw) {
  const mjModel* m = task_->model();
  const Action a = clip_action(raw);
  double* mp = data_->mocap_pos + 3 * task_->mocap_id;
  double d[3] = {a[0] - mp[0], a[1] - mp[1], a[2] - mp[2]};
  const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  const double scale = n > kMaxMotionPerStep ? kMaxMotionPerStep / n : 1.0;
  for (int k = 0; k < 3; ++k) mp[k] += d[k] * scale;
  const double finger = kMaxFingerOpening * (1.0 - a[3]) / 2.0;
  for (int i = 0; i < 2; ++i) data_->ctrl[task_->finger_act[i]] = finger;
  apply_gravity_compensation();
  for (int i = 0; i < kFrameSkip; ++i) mj_step(m, data_);
  ++steps_;
  StepResult r;
  r.success = success_now();
  r.reward = r.success ? 1.0 : 0.0;
  if (r.success && !succeeded_) {
    succeeded_ = true;
    first_success_ = steps_;
  }
  r.done = done();
  r.obs = observe();
  return r;
}

bool Env::success_now() const {
  for (const auto& p : task_->success) {
    bool ok = false;
    switch (p.kind) {
      case ResolvedPredicate::Kind::kSiteDistance: {
        const double* a = data_->site_xpos + 3 * p.site_a;
        const double* b = data_->site_xpos + 3 * p.site_b;
        double s = 0;
        for (int k = 0; k < 3; ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
        ok = std::sqrt(s) < p.value;
        break;
      }
      case ResolvedPredicate::Kind::kAxisDistance:
        ok = std::abs(data_->site_xpos[3 * p.site_a + p.axis] -
                      data_->site_xpos[3 * p.site_b + p.axis]) < p.value;
        break;
      case ResolvedPredicate::Kind::kJointAbove:
        ok = data_->qpos[p.qpos_adr] > p.value;
        break;
      case ResolvedPredicate::Kind::kJointBelow:
        ok = data_->qpos[p.qpos_adr] < p.value;
        break;
    }
    if (!ok) return false;
  }
  return true;
}

Observation Env::observe() const {
  Observation o;
  o.task_id = task_->task_id();
  o.step = steps_;
  auto& v = o.low_dim;
  const double* tcp = data_->site_xpos + 3 * task_->tcp_site;
  std::copy(tcp, tcp + 3, v.begin());
  v[3] = data_->qpos[task_->finger_qpos[0]] + data_->qpos[task_->finger_qpos[1]];
  const int pos_off[2] = {4, 11};
  for (int i = 0; i < 2; ++i) {
    const int s = task_->obj_site[i];
    double* pos = v.data() + pos_off[i];
    double* quat = pos + 3;
    if (s < 0) {
      quat[0] = 1;
      continue;
    }
    std::copy(data_->site_xpos + 3 * s, data_->site_xpos + 3 * s + 3, pos);
    mju_mat2Quat(quat, data_->site_xmat + 9 * s);
  }
  if (task_->goal_site >= 0)
    std::copy(data_->site_xpos + 3 * task_->goal_site, data_->site_xpos + 3 * task_->goal_site + 3,
              v.begin() + 18);
  v[21] = static_cast<double>(steps_) / task_->max_steps();
  return o;
}

int Env::state_size(const mjModel* m) { return 1 + m->nq + 2 * m->nv + 7 * m->nmocap + m->nu; }

std::vector<double> Env::state() const {
  const mjModel* m = task_->model();
  std::vector<double> s;
  s.reserve(state_size(m));
  s.push_back(data_->time);
  s.insert(s.end(), data_->qpos, data_->qpos + m->nq);
  s.insert(s.end(), data_->qvel, data_->qvel + m->nv);
  s.insert(s.end(), data_->qacc_warmstart, data_->qacc_warmstart + m->nv);
  s.insert(s.end(), data_->mocap_pos, data_->mocap_pos + 3 * m->nmocap);
  s.insert(s.end(), data_->mocap_quat, data_->mocap_quat + 4 * m->nmocap);
  s.insert(s.end(), data_->ctrl, data_->ctrl + m->nu);
  return s;
}

void Env::set_state(const std::vector<double>& s) {
  const mjModel* m = task_->model();
  if (static_cast<int>(s.size()) != state_size(m))
    fail("task {}: state has {} values, expected {} (1 + nq {} + 2 nv {} + 7 nmocap {} + nu {})",
         task_->name(), s.size(), state_size(m), m->nq, m->nv, m->nmocap, m->nu);
  const double* p = s.data();
  data_->time = *p++;
  std::copy(p, p + m->nq, data_->qpos), p += m->nq;
  std::copy(p, p + m->nv, data_->qvel), p += m->nv;
  std::copy(p, p + m->nv, data_->qacc_warmstart), p += m->nv;
  std::copy(p, p + 3 * m->nmocap, data_->mocap_pos), p += 3 * m->nmocap;
  std::copy(p, p + 4 * m->nmocap, data_->mocap_quat), p += 4 * m->nmocap;
  std::copy(p, p + m->nu, data_->ctrl);
  apply_gravity_compensation();
  mj_forward(m, data_);
  // mj_forward's constraint solve overwrites qacc_warmstart; put the saved one back so the next
  // mj_step starts from exactly the warm start the recorded episode had.
  std::copy(s.data() + 1 + m->nq + m->nv, s.data() + 1 + m->nq + 2 * m->nv, data_->qacc_warmstart);
  steps_ = static_cast<int>(std::lround(data_->time / (kTimestep * kFrameSkip)));
}

}  // namespace fdp::sim
