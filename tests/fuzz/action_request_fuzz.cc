// An ActionRequest as a hostile client could send it to a router: any dims, counts, values
// (NaN, infinities), task ids and images, against a low-dim policy with a task table and an
// image policy. parse_request must refuse with a named fdp::Error or return tensors of exactly
// the announced shape.

#include "common/error.h"
#include "policy/config.h"
#include "router_service/request.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

// Mostly small dims, sometimes any 32-bit value.
uint32_t dim(fdp::fuzz::Bytes& in) {
  if (in.byte() % 4 != 0) return in.byte() % 8;
  return static_cast<uint32_t>(in.wide(4));
}

const fdp::pb::PolicyConfig& config(bool image) {
  static const auto low_dim = [] {
    auto c = fdp::policy::default_low_dim_config(3, 2, 2);
    c.set_n_obs_steps(2);
    c.mutable_encoder()->mutable_low_dim()->set_num_tasks(3);
    return c;
  }();
  static const auto with_image = [] {
    auto c = low_dim;
    c.mutable_encoder()->mutable_image()->set_height(4);
    c.mutable_encoder()->mutable_image()->set_width(4);
    return c;
  }();
  return image ? with_image : low_dim;
}

void check(bool ok, const char* what) { fdp::fuzz::require(ok, "action_request", what); }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fdp::fuzz::Bytes in{data, size};
  const bool image = in.byte() % 2;
  fdp::transport::ActionRequest r;
  for (int i = in.byte() % 6; i > 0; --i) r.observation_dims.push_back(dim(in));
  for (int i = in.byte() % 64; i > 0 && in.n > 0; --i) r.observation.push_back(in.value());
  r.task_id = in.byte() % 8 == 0 ? static_cast<uint32_t>(in.wide(4)) : in.byte() % 5;
  for (int i = in.byte() % 7; i > 0; --i) r.image_dims.push_back(dim(in));
  for (int i = in.byte(); i > 0 && in.n > 0; --i) r.image.push_back(in.byte());
  try {
    auto p = fdp::router::parse_request(r, config(image));
    const auto& c = config(image);
    check(p.rows >= 1 && p.rows <= fdp::router::kMaxRequestRows, "rows out of bounds");
    check(p.obs.low_dim.sizes() == torch::IntArrayRef({p.rows, c.n_obs_steps(), c.obs_dim()}),
          "observation shape differs from the announced dims");
    check(torch::isfinite(p.obs.low_dim).all().item<bool>(), "a non-finite value was accepted");
    check(!image || p.obs.image.size(0) == p.rows, "image batch differs from the observation's");
  } catch (const fdp::Error&) {
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  // A valid low-dim request ([2, 3] with task 1) and a valid image one ([2, 4, 4, 3]).
  std::string low(1, '\0');
  low += '\x02';
  low += std::string("\x01\x02\x01\x03", 4);
  low += '\x06';
  for (int i = 0; i < 6; ++i) low += std::string("\x3f\x80\x00\x00", 4);
  low += std::string("\x01\x01\x00\x00", 4);
  std::string img(1, '\x01');
  img += low.substr(1, low.size() - 5);
  img += std::string("\x01\x01", 2);
  img += '\x04';
  img += std::string("\x01\x02\x01\x04\x01\x04\x01\x03", 8);
  img += '\x60';
  img += std::string(96, '\x7f');
  return {low, img};
}
}  // namespace fdp::fuzz
