#include "sim_worker/cli/commands.h"

#include <algorithm>
#include <cstdio>
#include <vector>

#include "common/error.h"
#include "common/strings.h"
#include "data/dataset.h"
#include "sim_worker/env.h"
#include "sim_worker/layout.h"
#include "sim_worker/renderer.h"
#include "sim_worker/runner.h"
#include "sim_worker/suite.h"
#include "sim_worker/video.h"

namespace fdp::sim::cli {

VideoRequest FilmArgs::request() const {
  VideoRequest r{video, sheet, 0, 0, camera};
  parse_image_size(size, &r.width, &r.height);
  return r;
}

int replay(const ReplayArgs& a, const std::string& tasks_dir) {
  fdp::data::DatasetReader r(a.file);
  const std::string name = "demo_" + std::to_string(a.demo);
  fdp::data::Demo d = r.read(name, {});
  if (d.task.empty()) fdp::fail("dataset {}, group data/{}: no 'task' attribute", a.file, name);
  if (d.states.shape.size() != 2)
    fdp::fail("dataset {}, group data/{}: no 2-D states to replay from", a.file, name);
  auto task = load_task(d.task, tasks_dir);
  Env env(task);
  std::vector<std::vector<double>> states;
  std::vector<Action> actions;
  const size_t S = d.states.row_size(), T = d.num_samples();
  if (d.actions.row_size() != kActionDim)
    fdp::fail("dataset {}, group data/{}: actions have {} columns, expected {}", a.file, name,
              d.actions.row_size(), kActionDim);
  for (size_t t = 0; t < T; ++t) {
    states.emplace_back(d.states.f.begin() + t * S, d.states.f.begin() + (t + 1) * S);
    Action action;
    std::copy_n(d.actions.f.begin() + t * kActionDim, kActionDim, action.begin());
    actions.push_back(action);
  }
  auto rep = replay_episode(env, states, actions);
  std::printf(
      "%s %s (task %s, strategy %s, seed %lld): %d steps, %s, max state error %.3g, "
      "success %s\n",
      a.file.c_str(), name.c_str(), d.task.c_str(), d.strategy.c_str(),
      static_cast<long long>(d.seed), rep.steps,
      rep.bitwise_equal ? "reproduced bit for bit" : "DIFFERS", rep.max_state_error,
      rep.success ? "yes" : "no");
  if (const auto film = a.film.request(); film.wanted()) {
    const int w = film.width, h = film.height;
    Renderer renderer(task->model(), w, h);
    std::vector<uint8_t> frames, frame;
    env.reset(0);
    env.set_state(states[0]);
    renderer.render(env.data(), task->camera(film.camera), frame);
    frames.insert(frames.end(), frame.begin(), frame.end());
    for (const auto& action : actions) {
      env.step(action);
      renderer.render(env.data(), task->camera(film.camera), frame);
      frames.insert(frames.end(), frame.begin(), frame.end());
    }
    if (!film.video.empty()) write_video(film.video, frames, w, h, film_fps());
    if (!film.sheet.empty()) write_contact_sheet(film.sheet, frames, w, h);
  }
  return rep.bitwise_equal ? 0 : 2;
}

}  // namespace fdp::sim::cli
