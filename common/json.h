#pragma once
// Minimal JSON writer (objects, arrays, escaped strings): env_args, evaluation reports, seed
// checks.
#include <fmt/format.h>

#include <cmath>
#include <string>

namespace fdp::json {

inline std::string quote(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (c < 0x20)
          out += fmt::format("\\u{:04x}", c);
        else
          out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

inline std::string number(double v) {
  if (!std::isfinite(v)) return "null";
  return fmt::format("{}", v);
}

class Object {
 public:
  void add_raw(const std::string& k, const std::string& raw) {
    body_ += (body_.empty() ? "" : ", ") + quote(k) + ": " + raw;
  }
  void add_string(const std::string& k, const std::string& v) { add_raw(k, quote(v)); }
  void add_int(const std::string& k, long long v) { add_raw(k, std::to_string(v)); }
  void add_double(const std::string& k, double v) { add_raw(k, number(v)); }
  void add_bool(const std::string& k, bool v) { add_raw(k, v ? "true" : "false"); }
  std::string str() const { return "{" + body_ + "}"; }

 private:
  std::string body_;
};

class Array {
 public:
  void add_raw(const std::string& raw) { body_ += (body_.empty() ? "" : ", ") + raw; }
  std::string str() const { return "[" + body_ + "]"; }

 private:
  std::string body_;
};

}  // namespace fdp::json
