#include "deploy/launcher/substitute.h"

#include <cctype>

#include "common/error.h"

namespace fdp::launch {
namespace {

std::string names_of(const Variables& vars) {
  std::string out;
  for (const auto& [name, value] : vars) out += (out.empty() ? "" : ", ") + name;
  return out.empty() ? "none" : out;
}

}  // namespace

bool is_identifier(const std::string& name) {
  if (name.empty() || std::isdigit(static_cast<unsigned char>(name[0]))) return false;
  for (char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') return false;
  }
  return true;
}

std::string substitute(const std::string& text, const Variables& vars, const std::string& where) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '$') {
      out += text[i];
      continue;
    }
    if (i + 1 < text.size() && text[i + 1] == '$') {
      out += '$';
      ++i;
      continue;
    }
    if (i + 1 >= text.size() || text[i + 1] != '{') {
      fail("{} '{}': a '$' must start ${{name}} (write $$ for a literal $)", where, text);
    }
    const size_t close = text.find('}', i + 2);
    if (close == std::string::npos) fail("{} '{}': unterminated ${{", where, text);
    const std::string name = text.substr(i + 2, close - i - 2);
    auto it = vars.find(name);
    if (it == vars.end()) {
      fail("{} '{}': unknown parameter ${{{}}} (known: {})", where, text, name, names_of(vars));
    }
    out += it->second;
    i = close;
  }
  return out;
}

std::string shell_quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789_./:=,+@%-") == std::string::npos)
    return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace fdp::launch
