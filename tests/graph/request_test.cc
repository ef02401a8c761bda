// parse_request in process: what a router accepts from a client before anything is computed.
#include <gtest/gtest.h>

#include "common/error.h"
#include "policy/config.h"
#include "router_service/request.h"

namespace fdp::router {
namespace {

pb::PolicyConfig config() {
  auto c = policy::default_low_dim_config(3, 2, 2);
  c.set_n_obs_steps(2);
  return c;
}

transport::ActionRequest batch_of(uint32_t rows) {
  transport::ActionRequest r;
  r.observation_dims = {rows, 2, 3};
  r.observation.assign(size_t{rows} * 6, 0.5f);
  return r;
}

TEST(ParseRequest, ABatchIsTakenUpToTheBoundAndRefusedBeyondIt) {
  auto p = parse_request(batch_of(kMaxRequestRows), config());
  EXPECT_EQ(p.rows, kMaxRequestRows);
  EXPECT_EQ(p.obs.low_dim.sizes(), torch::IntArrayRef({kMaxRequestRows, 2, 3}));
  try {
    parse_request(batch_of(kMaxRequestRows + 1), config());
    FAIL() << "a batch of " << kMaxRequestRows + 1 << " observations was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a batch of 1025 observations, at most 1024"),
              std::string::npos)
        << e.what();
  }
}

TEST(ParseRequest, ShapesCountsAndValuesAreNamed) {
  auto r = batch_of(2);
  r.observation.pop_back();
  EXPECT_THROW(
      {
        try {
          parse_request(r, config());
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find("observation has 11 values"), std::string::npos)
              << e.what();
          throw;
        }
      },
      InputError);
  r = batch_of(2);
  r.observation[7] = NAN;
  EXPECT_THROW(parse_request(r, config()), InputError);
  r = batch_of(2);
  r.observation_dims = {2, 3};
  EXPECT_THROW(parse_request(r, config()), InputError);
}

}  // namespace
}  // namespace fdp::router
