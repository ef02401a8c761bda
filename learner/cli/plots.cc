#include <cstdio>

#include "common/strings.h"
#include "learner/cli/commands.h"
#include "learner/plots.h"
#include "learner/sim_policy.h"
#include "sim_worker/suite.h"

namespace fdp::learner::cli {
namespace {
int wrote(const PlotArgs& a) {
  std::printf("wrote %s\n", a.out.c_str());
  return 0;
}
}  // namespace

int plot_loss(const PlotArgs& a) {
  plot::write_line_chart(a.out, plot::loss_chart(a.metrics));
  return wrote(a);
}

int plot_success(const PlotArgs& a) {
  plot::write_bar_chart(a.out, plot::success_chart(split_list(a.reports), split_list(a.labels)));
  return wrote(a);
}

int plot_results(const PlotArgs& a) {
  auto chart = plot::results_chart(split_list(a.reports), split_list(a.labels), a.row);
  if (!a.title.empty()) chart.title = a.title;
  plot::write_bar_chart(a.out, chart);
  return wrote(a);
}

int plot_weights(const PlotArgs& a) {
  write_router_weights_plot(a.checkpoint, sim::load_task(a.task), a.seed, a.out);
  return wrote(a);
}

int plot_router(const PlotArgs& a) {
  plot::write_heatmap(a.out, plot::router_heatmap(split_list(a.reports)));
  return wrote(a);
}

}  // namespace fdp::learner::cli
