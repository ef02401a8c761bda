// A graph file as fdp_launch reads it (text format, proto/fdp/graph.proto): parsed, substituted,
// expanded into instances and checked (GraphFile::parse, then the per-host check). Anything but
// a named fdp::Error is a finding.
#include <fstream>
#include <sstream>

#include "common/error.h"
#include "deploy/launcher/graph_file.h"
#include "tests/fuzz/fuzz_target.h"

#ifndef FDP_SOURCE_DIR
#error "FDP_SOURCE_DIR must name the source tree (the shipped graphs are the seeds)"
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto g = fdp::launch::GraphFile::parse(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz.pbtxt");
    for (const char* host : {"", "h1", "h2"}) g.check_for_host(host);
    for (const auto& p : g.processes()) {
      for (const auto& in : p.instances) {
        if (in.args.size() > 100000) std::abort();  // expansion must stay bounded
      }
    }
  } catch (const fdp::Error&) {
    // Malformed or inconsistent: refused with a named error.
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  std::vector<std::string> out;
  for (const char* name : {"one_host", "mixed_vendors", "three_hosts"}) {
    std::ifstream in(std::string(FDP_SOURCE_DIR) + "/deploy/graphs/" + name + ".pbtxt");
    std::stringstream s;
    s << in.rdbuf();
    out.push_back(s.str());
  }
  out.push_back(R"(parameter { name: "n" value: "3" }
dds { vendor: "cyclonedds" secure: "/pki" }
process { name: "a" role: ROUTER count_param: "n" arg: "${index}" }
process { name: "b" role: ACTOR dds { vendor: "fastdds" } start_after { ready: "a" } }
)");
  return out;
}
}  // namespace fdp::fuzz
