#pragma once
// JSON for every file and line fdp writes or reads (evaluation reports, metrics logs, layouts),
// through nlohmann-json: keys keep the order they are written in, a non-finite number becomes
// null (NaN is not JSON), and reading names the file and field that are wrong.
//
//   fdp::json::Json j = {{"step", 3}, {"loss", fdp::json::finite(loss)}};
//   fdp::json::write_atomically("r.json", j, "evaluation report");
//   auto r = fdp::json::read_file("r.json", "evaluation report");
//   int n = fdp::json::get<int>(r, "episodes", "evaluation report r.json");
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace fdp::json {

using Json = nlohmann::ordered_json;

// v, or null when it is NaN or infinite.
Json finite(double v);
// One line of JSON (no newline).
std::string dump(const Json& j);

// Parses `text`; a syntax error names `where` and the byte offset.
Json parse(std::string_view text, const std::string& where);
// Reads and parses a whole file; `what` names it in errors ("evaluation report").
Json read_file(const std::string& path, const std::string& what);
// Writes dump(j) and a newline atomically (common/atomic_file.h).
void write_atomically(const std::string& path, const Json& j, std::string_view what);

// obj[key] as T: a missing key or a value of another type is an InputError naming `where`,
// the key and what was found. A null number reads as NaN.
template <typename T>
T get(const Json& obj, const std::string& key, const std::string& where);
// The same, or `fallback` when the key is absent.
template <typename T>
T get_or(const Json& obj, const std::string& key, const T& fallback, const std::string& where);
// obj[key] when it is an array (else an InputError naming `where`); empty when absent and
// `optional`.
const Json& array(const Json& obj, const std::string& key, const std::string& where,
                  bool optional = false);

}  // namespace fdp::json
