#include "deploy/launcher/graph_file.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "common/error.h"
#include "deploy/launcher/substitute.h"
#include "fdp/graph.pb.h"
#include "transport/vendor.h"

namespace fdp::launch {
namespace gp = google::protobuf;

namespace {

constexpr const char* kBuiltins[] = {"index", "count", "process"};

class FirstError : public gp::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (message_.empty()) {
      line_ = line + 1;
      column_ = column + 1;
      message_ = message;
    }
  }
  int line_ = 0, column_ = 0;
  std::string message_;
};

// Lines of fields in the text, for errors; falls back to the enclosing block's line.
class Locator {
 public:
  Locator(const gp::TextFormat::ParseInfoTree* tree, const gp::Descriptor* type, int fallback)
      : tree_(tree), type_(type), fallback_(fallback) {}

  int line(const char* field, int index = -1) const {
    const gp::FieldDescriptor* fd = type_->FindFieldByName(field);
    if (!tree_ || !fd) return fallback_;
    if (fd->is_repeated() && index < 0) index = 0;
    auto loc = tree_->GetLocation(fd, fd->is_repeated() ? index : -1);
    return loc.line >= 0 ? loc.line + 1 : fallback_;
  }
  Locator nested(const char* field, int index = -1) const {
    const gp::FieldDescriptor* fd = type_->FindFieldByName(field);
    FDP_ASSERT(fd && fd->message_type(), "no message field {}", field);
    const int at = line(field, index);
    const auto* sub = tree_ ? tree_->GetTreeForNested(fd, fd->is_repeated() ? index : -1) : nullptr;
    return Locator(sub, fd->message_type(), at);
  }

 private:
  const gp::TextFormat::ParseInfoTree* tree_;
  const gp::Descriptor* type_;
  int fallback_;
};

std::chrono::milliseconds seconds(double s) {
  return std::chrono::milliseconds(static_cast<int64_t>(std::llround(s * 1000.0)));
}

Role role_of(pb::GraphProcess::Role r) {
  switch (r) {
    case pb::GraphProcess::ACTOR:
      return Role::kActor;
    case pb::GraphProcess::ROUTER:
      return Role::kRouter;
    case pb::GraphProcess::SIM:
      return Role::kSim;
    case pb::GraphProcess::LEARNER:
      return Role::kLearner;
    default:
      return Role::kOther;
  }
}

bool is_name(const std::string& s) {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

// Builds one GraphFile; holds what the checks need to name places in the text.
class Builder {
 public:
  Builder(const pb::Graph& g, const gp::TextFormat::ParseInfoTree& tree, std::string origin)
      : g_(g), top_(&tree, pb::Graph::descriptor(), 0), origin_(std::move(origin)) {}

  std::string at(int line) const {
    return line > 0 ? fmt::format("{}:{}", origin_, line) : origin_;
  }

  std::map<std::string, std::string> parameters(const Overrides& overrides) {
    std::map<std::string, std::string> values;
    for (int i = 0; i < g_.parameter_size(); ++i) {
      const auto& p = g_.parameter(i);
      const std::string where = at(top_.line("parameter", i));
      if (!is_identifier(p.name()))
        fail("{}: parameter name '{}' must be [A-Za-z_][A-Za-z0-9_]*", where, p.name());
      if (std::find(std::begin(kBuiltins), std::end(kBuiltins), p.name()) != std::end(kBuiltins))
        fail("{}: parameter name '{}' is built in (index, count, process)", where, p.name());
      if (values.count(p.name())) fail("{}: parameter '{}' declared twice", where, p.name());
      auto o = overrides.find(p.name());
      if (o != overrides.end()) {
        values[p.name()] = o->second;
      } else if (p.has_value()) {
        values[p.name()] = p.value();
      } else {
        fail("{}: parameter '{}' has no default; pass --set {}=VALUE", where, p.name(), p.name());
      }
    }
    for (const auto& [name, value] : overrides) {
      if (!values.count(name)) {
        std::string declared;
        for (const auto& [n, v] : values) declared += (declared.empty() ? "" : ", ") + n;
        fail("--set {}={}: graph {} declares no parameter '{}' (declared: {})", name, value,
             origin_, name, declared.empty() ? "none" : declared);
      }
    }
    return values;
  }

  ProcessSpec process(int i, const std::map<std::string, std::string>& params) {
    const pb::GraphProcess& p = g_.process(i);
    const Locator loc = top_.nested("process", i);
    ProcessSpec s;
    s.line = top_.line("process", i);
    s.name = p.name();
    if (!is_name(p.name()))
      fail("{}: process name '{}' must be non-empty [A-Za-z0-9_-]", at(loc.line("name")), p.name());
    const std::string who = fmt::format("process {}", p.name());
    if (!p.has_role() || p.role() == pb::GraphProcess::ROLE_UNSET)
      fail("{}: {}: role is required (ACTOR, ROUTER, SIM, LEARNER or OTHER)", at(s.line), who);
    s.role = role_of(p.role());
    if (s.role == Role::kOther && p.binary().empty())
      fail("{}: {}: role OTHER needs a binary", at(s.line), who);
    if (p.has_count_param()) {
      if (p.has_count())
        fail("{}: {}: set count or count_param, not both", at(loc.line("count_param")), who);
      s.count =
          int_param(params, p.count_param(), 1, at(loc.line("count_param")), who + ": count_param");
    } else {
      if (p.count() < 1)
        fail("{}: {}: count must be >= 1, got {}", at(loc.line("count")), who, p.count());
      s.count = p.count();
    }
    // Every instance is expanded (and later started): a count from a hostile or mistyped file
    // must not make the launcher expand millions of them.
    if (s.count > kMaxInstances) {
      fail("{}: {}: count {} is more than the {} instances a process may have",
           at(loc.line(p.has_count_param() ? "count_param" : "count")), who, s.count,
           kMaxInstances);
    }
    s.dds_flags = p.has_dds_flags() ? p.dds_flags() : s.role != Role::kOther;
    s.restart = restart(p.restart(), loc.nested("restart"), who);
    s.gate = gate(p.start_after(), loc.nested("start_after"), who, params);

    for (int index = 0; index < s.count; ++index) {
      Variables vars(params.begin(), params.end());
      vars["index"] = std::to_string(index);
      vars["count"] = std::to_string(s.count);
      vars["process"] = s.name;
      const auto sub = [&](const std::string& text, int line, const char* what) {
        return substitute(text, vars, fmt::format("{}: {}: {}", at(line), who, what));
      };
      Instance in;
      in.name = s.name;
      in.index = index;
      in.label = fmt::format("{}.{}", s.name, index);
      in.binary = p.binary().empty() ? default_binary_name(s.role)
                                     : sub(p.binary(), loc.line("binary"), "binary");
      for (int a = 0; a < p.arg_size(); ++a)
        in.args.push_back(sub(p.arg(a), loc.line("arg", a), "arg"));
      if (p.has_host()) {
        in.host = sub(p.host(), loc.line("host"), "host");
      } else if (g_.has_default_host()) {
        in.host = sub(g_.default_host(), top_.line("default_host"), "default_host");
      }
      in.dds = dds(p, loc, vars, who);
      for (int e = 0; e < g_.env_size(); ++e)
        in.env.push_back(env(g_.env(e), top_.line("env", e), vars, who));
      for (int e = 0; e < p.env_size(); ++e)
        in.env.push_back(env(p.env(e), loc.line("env", e), vars, who));
      if (s.dds_flags) {
        auto f = in.dds.flags();
        in.args.insert(in.args.end(), f.begin(), f.end());
      }
      s.instances.push_back(std::move(in));
    }
    return s;
  }

  static std::string default_binary_name(Role r) {
    switch (r) {
      case Role::kActor:
        return "fdp_actor";
      case Role::kRouter:
        return "fdp_router";
      case Role::kSim:
        return "fdp_sim";
      case Role::kLearner:
        return "fdp_learner";
      case Role::kOther:
        break;
    }
    return "";
  }

 private:
  Restart restart(const pb::GraphRestart& r, const Locator& loc, const std::string& who) const {
    const auto non_negative = [&](double v, const char* field) {
      if (!(v >= 0) || !std::isfinite(v))
        fail("{}: {}: restart.{} must be >= 0 seconds, got {}", at(loc.line(field)), who, field, v);
    };
    non_negative(r.initial_backoff_s(), "initial_backoff_s");
    non_negative(r.max_backoff_s(), "max_backoff_s");
    non_negative(r.reset_after_s(), "reset_after_s");
    if (r.max_backoff_s() < r.initial_backoff_s())
      fail("{}: {}: restart.max_backoff_s {} is below initial_backoff_s {}",
           at(loc.line("max_backoff_s")), who, r.max_backoff_s(), r.initial_backoff_s());
    if (!(r.multiplier() >= 1) || !std::isfinite(r.multiplier()))
      fail("{}: {}: restart.multiplier must be >= 1, got {}", at(loc.line("multiplier")), who,
           r.multiplier());
    if (r.has_max_restarts() && r.max_restarts() < 0)
      fail("{}: {}: restart.max_restarts must be >= 0 (unset: unlimited), got {}",
           at(loc.line("max_restarts")), who, r.max_restarts());
    Restart out;
    out.policy = r.policy() == pb::GraphRestart::ALWAYS       ? RestartPolicy::kAlways
                 : r.policy() == pb::GraphRestart::ON_FAILURE ? RestartPolicy::kOnFailure
                                                              : RestartPolicy::kNever;
    out.initial_backoff = seconds(r.initial_backoff_s());
    out.max_backoff = seconds(r.max_backoff_s());
    out.multiplier = r.multiplier();
    out.reset_after = seconds(r.reset_after_s());
    if (r.has_max_restarts()) out.max_restarts = r.max_restarts();
    return out;
  }

  // The integer value (>= min) of parameter `name`.
  static int int_param(const std::map<std::string, std::string>& params, const std::string& name,
                       int min, const std::string& where, const std::string& what) {
    auto it = params.find(name);
    if (it == params.end()) fail("{}: {} names unknown parameter '{}'", where, what, name);
    size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(it->second, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != it->second.size() || v < min)
      fail("{}: {}: parameter {} must be an integer >= {}, got '{}'", where, what, name, min,
           it->second);
    return v;
  }

  Gate gate(const pb::GraphGate& g, const Locator& loc, const std::string& who,
            const std::map<std::string, std::string>& params) {
    Gate out;
    out.ready.assign(g.ready().begin(), g.ready().end());
    out.exited.assign(g.exited().begin(), g.exited().end());
    for (int j = 0; j < g.ready_size(); ++j) gate_lines_[who].push_back(loc.line("ready", j));
    for (int j = 0; j < g.exited_size(); ++j) gate_lines_[who].push_back(loc.line("exited", j));
    if (g.live_components() < 0)
      fail("{}: {}: start_after.live_components must be >= 0, got {}",
           at(loc.line("live_components")), who, g.live_components());
    out.live_components = g.live_components();
    if (g.has_live_components_param()) {
      if (g.has_live_components())
        fail("{}: {}: set start_after.live_components or live_components_param, not both",
             at(loc.line("live_components_param")), who);
      out.live_components =
          int_param(params, g.live_components_param(), 0, at(loc.line("live_components_param")),
                    who + ": start_after.live_components_param");
    }
    out.router_source = g.router_source();
    if (!(g.timeout_s() >= 0) || !std::isfinite(g.timeout_s()))
      fail("{}: {}: start_after.timeout_s must be >= 0, got {}", at(loc.line("timeout_s")), who,
           g.timeout_s());
    out.timeout = seconds(g.timeout_s());
    return out;
  }

  DdsPlace dds(const pb::GraphProcess& p, const Locator& loc, const Variables& vars,
               const std::string& who) const {
    const pb::GraphDds& top = g_.dds();
    const pb::GraphDds& own = p.dds();
    const Locator top_loc = top_.nested("dds");
    const Locator own_loc = loc.nested("dds");
    // A process's field wins over the graph's; the line is of whichever was used.
    const auto pick = [&](bool own_has, const std::string& own_v, bool top_has,
                          const std::string& top_v, const char* field) -> std::string {
      if (own_has)
        return substitute(own_v, vars,
                          fmt::format("{}: {}: dds.{}", at(own_loc.line(field)), who, field));
      if (top_has)
        return substitute(top_v, vars,
                          fmt::format("{}: {}: dds.{}", at(top_loc.line(field)), who, field));
      return "";
    };
    DdsPlace d;
    d.vendor = pick(own.has_vendor(), own.vendor(), top.has_vendor(), top.vendor(), "vendor");
    if (d.vendor.empty()) {
      d.vendor = transport::to_string(transport::default_vendor());
    } else if (d.vendor != "fastdds" && d.vendor != "cyclonedds") {
      const int line = own.has_vendor() ? own_loc.line("vendor") : top_loc.line("vendor");
      fail("{}: {}: dds.vendor must be fastdds or cyclonedds, got '{}'", at(line), who, d.vendor);
    }
    if (own.has_domain() || top.has_domain()) {
      d.domain = own.has_domain() ? own.domain() : top.domain();
      if (d.domain < 0 || d.domain > 232) {
        const int line = own.has_domain() ? own_loc.line("domain") : top_loc.line("domain");
        fail("{}: {}: dds.domain must be 0..232, got {}", at(line), who, d.domain);
      }
    } else {
      d.domain = default_domain();
    }
    d.topic_prefix = pick(own.has_topic_prefix(), own.topic_prefix(), top.has_topic_prefix(),
                          top.topic_prefix(), "topic_prefix");
    d.partition = pick(own.has_partition(), own.partition(), top.has_partition(), top.partition(),
                       "partition");
    d.profile = pick(own.has_profile(), own.profile(), top.has_profile(), top.profile(), "profile");
    if (!d.profile.empty() && d.profile != "loopback" && d.profile != "multi-interface") {
      const int line = own.has_profile() ? own_loc.line("profile") : top_loc.line("profile");
      fail("{}: {}: dds.profile must be loopback or multi-interface, got '{}'", at(line), who,
           d.profile);
    }
    const auto list = [&](const gp::RepeatedPtrField<std::string>& own_v,
                          const gp::RepeatedPtrField<std::string>& top_v, const char* field) {
      const bool use_own = !own_v.empty();
      const auto& v = use_own ? own_v : top_v;
      const Locator& l = use_own ? own_loc : top_loc;
      std::vector<std::string> out;
      for (int k = 0; k < v.size(); ++k)
        out.push_back(substitute(v.Get(k), vars,
                                 fmt::format("{}: {}: dds.{}", at(l.line(field, k)), who, field)));
      return out;
    };
    d.secure = pick(own.has_secure(), own.secure(), top.has_secure(), top.secure(), "secure");
    d.interfaces = list(own.interface(), top.interface(), "interface");
    d.peers = list(own.peer(), top.peer(), "peer");
    return d;
  }

  static int default_domain() {
    if (const char* env = std::getenv("FDP_DDS_DOMAIN"); env && *env) {
      try {
        const int d = std::stoi(env);
        if (d >= 0 && d <= 232) return d;
      } catch (const std::exception&) {
      }
      fail("FDP_DDS_DOMAIN: expected a domain id 0..232, got '{}'", env);
    }
    return 0;
  }

  std::pair<std::string, std::string> env(const pb::GraphEnv& e, int line, const Variables& vars,
                                          const std::string& who) const {
    if (e.name().empty() || e.name().find('=') != std::string::npos)
      fail("{}: {}: env name must be non-empty and without '=', got '{}'", at(line), who, e.name());
    return {e.name(),
            substitute(e.value(), vars, fmt::format("{}: {}: env {}", at(line), who, e.name()))};
  }

 public:
  std::map<std::string, std::vector<int>> gate_lines_;  // "process NAME" -> lines of its refs

 private:
  const pb::Graph& g_;
  Locator top_;
  std::string origin_;
};

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("graph file {}: cannot open", path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

const char* to_string(Role role) {
  switch (role) {
    case Role::kActor:
      return "actor";
    case Role::kRouter:
      return "router";
    case Role::kSim:
      return "sim";
    case Role::kLearner:
      return "learner";
    case Role::kOther:
      return "other";
  }
  return "?";
}

const char* to_string(RestartPolicy policy) {
  switch (policy) {
    case RestartPolicy::kNever:
      return "never";
    case RestartPolicy::kOnFailure:
      return "on-failure";
    case RestartPolicy::kAlways:
      return "always";
  }
  return "?";
}

std::chrono::milliseconds Restart::backoff(int n) const {
  double ms = static_cast<double>(initial_backoff.count());
  for (int i = 1; i < n && ms < static_cast<double>(max_backoff.count()); ++i) ms *= multiplier;
  ms = std::min(ms, static_cast<double>(max_backoff.count()));
  return std::chrono::milliseconds(static_cast<int64_t>(ms));
}

std::vector<std::string> DdsPlace::flags() const {
  std::vector<std::string> f = {"--dds", vendor, "--domain", std::to_string(domain)};
  if (!topic_prefix.empty()) f.insert(f.end(), {"--topic-prefix", topic_prefix});
  if (!partition.empty()) f.insert(f.end(), {"--partition", partition});
  if (!profile.empty()) f.insert(f.end(), {"--dds-profile", profile});
  for (const auto& i : interfaces) f.insert(f.end(), {"--dds-interface", i});
  for (const auto& p : peers) f.insert(f.end(), {"--dds-peer", p});
  if (!secure.empty()) f.insert(f.end(), {"--secure", secure});
  return f;
}

bool DdsPlace::operator<(const DdsPlace& o) const {
  return std::tie(vendor, domain, topic_prefix, partition, profile, interfaces, peers, secure) <
         std::tie(o.vendor, o.domain, o.topic_prefix, o.partition, o.profile, o.interfaces, o.peers,
                  o.secure);
}

GraphFile GraphFile::load(const std::string& path, const Overrides& overrides) {
  return parse(read_text(path), path, overrides);
}

GraphFile GraphFile::parse(const std::string& text, const std::string& origin,
                           const Overrides& overrides) {
  pb::Graph g;
  gp::TextFormat::Parser parser;
  FirstError errors;
  gp::TextFormat::ParseInfoTree tree;
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(&tree);
  if (!parser.ParseFromString(text, &g)) {
    fail("{}:{}:{}: {}", origin, errors.line_, errors.column_, errors.message_);
  }
  Builder b(g, tree, origin);
  GraphFile out;
  out.origin_ = origin;
  out.name_ = g.name();
  out.parameters_ = b.parameters(overrides);
  if (g.process_size() == 0) fail("{}: the graph has no process", origin);

  std::map<std::string, int> lines;
  for (int i = 0; i < g.process_size(); ++i) {
    ProcessSpec s = b.process(i, out.parameters_);
    if (auto it = lines.find(s.name); it != lines.end())
      fail("{}: process name '{}' is used twice (first at line {})", b.at(s.line), s.name,
           it->second);
    lines[s.name] = s.line;
    out.processes_.push_back(std::move(s));
  }

  // Secure mode on one vendor: Fast DDS 2.9 and Cyclone DDS 0.10 fail each other's DDS-Security
  // handshake (key agreement encoding, eProsima/Fast-DDS#3802), so a mixed secure graph would
  // start and then never match.
  const Instance* first_secure = nullptr;
  for (const auto& s : out.processes_) {
    for (const auto& in : s.instances) {
      if (in.dds.secure.empty() || !s.dds_flags) continue;
      if (!first_secure) {
        first_secure = &in;
      } else if (in.dds.vendor != first_secure->dds.vendor) {
        fail(
            "{}: process {}: a secure graph must use one DDS vendor: {} uses {}, {} uses {} (Fast "
            "DDS 2.9 and Cyclone DDS 0.10 do not complete each other's DDS-Security handshake)",
            b.at(s.line), s.name, first_secure->label, first_secure->dds.vendor, in.label,
            in.dds.vendor);
      }
    }
  }

  // Gates: every name known, none of them the process itself, no cycle.
  for (const auto& s : out.processes_) {
    const auto& refs_lines = b.gate_lines_["process " + s.name];
    std::vector<std::string> refs = s.gate.ready;
    refs.insert(refs.end(), s.gate.exited.begin(), s.gate.exited.end());
    for (size_t j = 0; j < refs.size(); ++j) {
      const int line = j < refs_lines.size() ? refs_lines[j] : s.line;
      if (!lines.count(refs[j]))
        fail("{}: process {}: start_after names unknown process '{}'", b.at(line), s.name, refs[j]);
      if (refs[j] == s.name)
        fail("{}: process {}: start_after names the process itself", b.at(line), s.name);
    }
  }
  std::map<std::string, int> mark;  // 0 unvisited, 1 on the stack, 2 done
  std::vector<std::string> stack;
  std::function<void(const ProcessSpec&)> visit = [&](const ProcessSpec& s) {
    mark[s.name] = 1;
    stack.push_back(s.name);
    std::vector<std::string> deps = s.gate.ready;
    deps.insert(deps.end(), s.gate.exited.begin(), s.gate.exited.end());
    for (const auto& d : deps) {
      if (mark[d] == 1) {
        std::string cycle;
        auto from = std::find(stack.begin(), stack.end(), d);
        for (auto it = from; it != stack.end(); ++it) cycle += *it + " -> ";
        fail("{}: process {}: start_after makes a cycle: {}{}", b.at(lines[d]), d, cycle, d);
      }
      if (mark[d] == 0) visit(*out.find(d));
    }
    stack.pop_back();
    mark[s.name] = 2;
  };
  for (const auto& s : out.processes_) {
    if (mark[s.name] == 0) visit(s);
  }

  if (g.has_exit_with()) {
    out.exit_with_ = g.exit_with();
    out.exit_with_line_ = Locator(&tree, pb::Graph::descriptor(), 0).line("exit_with");
    if (!lines.count(out.exit_with_))
      fail("{}: exit_with names unknown process '{}'", b.at(out.exit_with_line_), out.exit_with_);
  }
  return out;
}

const ProcessSpec* GraphFile::find(const std::string& name) const {
  for (const auto& p : processes_) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

bool GraphFile::runs_on(const Instance& instance, const std::string& host) {
  return instance.host.empty() || instance.host == host;
}

void GraphFile::check_for_host(const std::string& host) const {
  for (const auto& p : processes_) {
    std::vector<std::string> deps = p.gate.ready;
    deps.insert(deps.end(), p.gate.exited.begin(), p.gate.exited.end());
    for (const auto& in : p.instances) {
      if (!runs_on(in, host)) continue;
      for (const auto& d : deps) {
        for (const auto& din : find(d)->instances) {
          if (!runs_on(din, host))
            fail(
                "{}:{}: process {}: start_after waits for {} on host '{}', but {} runs on host "
                "'{}' here; a launcher sees only its own children (gate on live_components "
                "instead)",
                origin_, p.line, p.name, din.label, din.host, in.label, host);
        }
      }
    }
  }
}

std::pair<std::string, std::string> parse_assignment(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0) fail("--set: expected name=value, got '{}'", text);
  return {text.substr(0, eq), text.substr(eq + 1)};
}

}  // namespace fdp::launch
