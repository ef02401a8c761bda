#pragma once
// ${name} references in graph-file strings: parameters, and the per-instance built-ins
// ${index}, ${count}, ${process}. "$$" stands for a literal "$".
#include <map>
#include <string>

namespace fdp::launch {

using Variables = std::map<std::string, std::string>;

// `text` with every ${name} replaced by vars[name]. Throws fdp::InputError starting with `where`
// and naming the value, for an unknown name, an empty or unterminated reference, or a lone '$'.
std::string substitute(const std::string& text, const Variables& vars, const std::string& where);

// `s` as one sh word: unchanged when it is plain, else single-quoted (dry-run output, fdp_ctl).
std::string shell_quote(const std::string& s);

// True if `name` can be a parameter: [A-Za-z_][A-Za-z0-9_]*.
bool is_identifier(const std::string& name);

}  // namespace fdp::launch
