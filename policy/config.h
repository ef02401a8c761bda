#pragma once
// Policy configs: protobuf text format files, defaults, validation.
#include <string>

#include "fdp/policy_config.pb.h"

namespace fdp::policy {

// Parses a PolicyConfig in text format; an unknown field or bad value is an error naming
// the file, line and column. Validates the result.
pb::PolicyConfig load_config(const std::string& path);
pb::PolicyConfig parse_config(const std::string& text, const std::string& origin);

// FDP with K residual-MLP components for low-dim observations (the default).
pb::PolicyConfig default_low_dim_config(int64_t obs_dim, int64_t action_dim, int64_t k = 4);

// Checks dimensions and ranges; errors name the field and value.
void validate(const pb::PolicyConfig& config);

}  // namespace fdp::policy
