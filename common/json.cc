#include "common/json.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"

namespace fdp::json {

Json finite(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

std::string dump(const Json& j) {
  // Invalid UTF-8 in a string (a path, an error message) is replaced, not a throw.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

Json parse(std::string_view text, const std::string& where) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    fail("{}: not valid JSON (byte {}): {}", where, e.byte, e.what());
  }
}

Json read_file(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("{} {}: cannot open", what, path);
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), fmt::format("{} {}", what, path));
}

void write_atomically(const std::string& path, const Json& j, std::string_view what) {
  files::write_atomically(path, dump(j) + "\n", what);
}

namespace {

const Json& member(const Json& obj, const std::string& key, const std::string& where) {
  if (!obj.is_object())
    fail("{}: expected an object holding \"{}\", got {}", where, key, obj.type_name());
  auto it = obj.find(key);
  if (it == obj.end()) fail("{}: missing \"{}\"", where, key);
  return *it;
}

template <typename T>
T convert(const Json& v, const std::string& key, const std::string& where) {
  if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) fail("{}: \"{}\" must be true or false, got {}", where, key, dump(v));
    return v.get<bool>();
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) fail("{}: \"{}\" must be a string, got {}", where, key, dump(v));
    return v.get<std::string>();
  } else if constexpr (std::is_floating_point_v<T>) {
    if (v.is_null()) return std::numeric_limits<T>::quiet_NaN();
    if (!v.is_number()) fail("{}: \"{}\" must be a number, got {}", where, key, dump(v));
    return v.get<T>();
  } else {
    static_assert(std::is_integral_v<T>);
    if (!v.is_number_integer()) fail("{}: \"{}\" must be an integer, got {}", where, key, dump(v));
    // Range-checked: a file's 1e12 must not wrap into an int.
    if (v.is_number_unsigned()) {
      const auto u = v.get<uint64_t>();
      if (u > static_cast<uint64_t>(std::numeric_limits<T>::max()))
        fail("{}: \"{}\" = {} is out of range", where, key, u);
      return static_cast<T>(u);
    }
    const auto s = v.get<int64_t>();
    if (s < static_cast<int64_t>(std::numeric_limits<T>::min()) ||
        (s > 0 && static_cast<uint64_t>(s) > static_cast<uint64_t>(std::numeric_limits<T>::max())))
      fail("{}: \"{}\" = {} is out of range", where, key, s);
    return static_cast<T>(s);
  }
}

}  // namespace

template <typename T>
T get(const Json& obj, const std::string& key, const std::string& where) {
  return convert<T>(member(obj, key, where), key, where);
}

template <typename T>
T get_or(const Json& obj, const std::string& key, const T& fallback, const std::string& where) {
  if (!obj.is_object())
    fail("{}: expected an object holding \"{}\", got {}", where, key, obj.type_name());
  auto it = obj.find(key);
  return it == obj.end() ? fallback : convert<T>(*it, key, where);
}

const Json& array(const Json& obj, const std::string& key, const std::string& where,
                  bool optional) {
  static const Json empty = Json::array();
  if (optional && obj.is_object() && !obj.contains(key)) return empty;
  const Json& v = member(obj, key, where);
  if (!v.is_array()) fail("{}: \"{}\" must be an array, got {}", where, key, v.type_name());
  return v;
}

#define FDP_JSON_GET(T)                                                   \
  template T get<T>(const Json&, const std::string&, const std::string&); \
  template T get_or<T>(const Json&, const std::string&, const T&, const std::string&);
FDP_JSON_GET(bool)
FDP_JSON_GET(int)
FDP_JSON_GET(long)
FDP_JSON_GET(long long)
FDP_JSON_GET(unsigned)
FDP_JSON_GET(unsigned long)
FDP_JSON_GET(unsigned long long)
FDP_JSON_GET(double)
FDP_JSON_GET(std::string)
#undef FDP_JSON_GET

}  // namespace fdp::json
