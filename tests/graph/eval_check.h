#pragma once
// What every distributed-evaluation test checks: a checkpoint evaluated in process (the
// reference), and an `fdp_ctl eval --json` report compared with it seed by seed.
#include <cstdint>
#include <string>

#include "sim_worker/evaluate.h"

namespace fdp::testing {

// `episodes` episodes of `task` from `seed` with the checkpoint in this process (an image
// policy's observations rendered at its config's size and camera).
sim::EvalReport in_process_eval(const std::string& checkpoint, const std::string& task,
                                int episodes, uint64_t seed);

struct CtlReportCheck {
  size_t episodes = 0, rerun = 0;  // entries in the report, those marked re-run
};
// Expects (gtest) every episode of `reference` (one task) exactly once in the fdp_ctl report
// `json_text`, with the same success and steps (to the first success, else the length).
CtlReportCheck expect_ctl_report_matches(const std::string& json_text,
                                         const sim::EvalReport& reference);

}  // namespace fdp::testing
