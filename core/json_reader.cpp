#include "core/json_reader.h"

#include <cmath>

namespace rttloc::core {
namespace {

const char* TypeName(const Json& value) {
  switch (value.type()) {
    case Json::value_t::null:
      return "null";
    case Json::value_t::boolean:
      return "a boolean";
    case Json::value_t::string:
      return "a string";
    case Json::value_t::array:
      return "an array";
    case Json::value_t::object:
      return "an object";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
    case Json::value_t::number_float:
      return "a number";
    default:
      return "an unsupported value";
  }
}

// Converts a byte offset into "line L, column C" (1-based).
std::string Position(std::string_view text, size_t byte) {
  size_t line = 1;
  size_t column = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

}  // namespace

Error JsonError(const std::string& path, const std::string& what) {
  return MakeError(ErrorCode::kParse,
                   (path.empty() ? std::string("top level") : path) + ": " + what);
}

Result<Json> ParseJsonText(std::string_view text, const std::string& source) {
  try {
    return Json::parse(text.begin(), text.end());
  } catch (const Json::parse_error& e) {
    std::string what = e.what();
    // nlohmann's text is "[json.exception.parse_error.101] parse error at line 1, column 2: ...".
    const size_t colon = what.find(": ");
    const std::string detail = colon == std::string::npos ? what : what.substr(colon + 2);
    return MakeError(
        ErrorCode::kParse,
        source + ": " + Position(text, e.byte > 0 ? e.byte - 1 : 0) + ": invalid JSON: " + detail);
  } catch (const Json::exception& e) {
    // Not only parse_error: a number beyond a double's range (1e999) is out_of_range.406.
    const std::string what = e.what();
    const size_t bracket = what.find("] ");
    return MakeError(ErrorCode::kParse,
                     source + ": invalid JSON: " +
                         (bracket == std::string::npos ? what : what.substr(bracket + 2)));
  }
}

Result<JsonObjectReader> JsonObjectReader::From(const Json& value, std::string path) {
  if (!value.is_object()) {
    return JsonError(path, std::string("want an object, got ") + TypeName(value));
  }
  return JsonObjectReader(&value, std::move(path));
}

std::string JsonObjectReader::PathOf(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool JsonObjectReader::Has(std::string_view key) const {
  return object_->find(std::string(key)) != object_->end();
}

const Json* JsonObjectReader::Find(std::string_view key) {
  used_.emplace(key);
  auto it = object_->find(std::string(key));
  return it == object_->end() ? nullptr : &*it;
}

Result<const Json*> JsonObjectReader::Required(std::string_view key) {
  const Json* value = Find(key);
  if (value == nullptr) return JsonError(PathOf(key), "missing required key");
  return value;
}

Result<double> JsonNumber(const Json& value, const std::string& path) {
  if (!value.is_number())
    return JsonError(path, std::string("want a number, got ") + TypeName(value));
  const double number = value.get<double>();
  if (!std::isfinite(number)) return JsonError(path, "want a finite number");
  return number;
}

Result<double> JsonObjectReader::RequiredNumber(std::string_view key) {
  auto value = Required(key);
  if (!value) return value.error();
  return JsonNumber(**value, PathOf(key));
}

Result<std::optional<double>> JsonObjectReader::OptionalNumber(std::string_view key) {
  const Json* value = Find(key);
  if (value == nullptr) return std::optional<double>();
  auto number = JsonNumber(*value, PathOf(key));
  if (!number) return number.error();
  return std::optional<double>(*number);
}

namespace {
Result<int64_t> JsonInt(const Json& value, const std::string& path) {
  if (value.is_number_integer() || value.is_number_unsigned()) {
    if (value.is_number_unsigned() && value.get<uint64_t>() > static_cast<uint64_t>(INT64_MAX)) {
      return JsonError(path, "integer out of range");
    }
    return value.get<int64_t>();
  }
  if (value.is_number_float()) {
    const double number = value.get<double>();
    if (std::isfinite(number) && number == std::floor(number) && std::fabs(number) < 9e15) {
      return static_cast<int64_t>(number);
    }
  }
  return JsonError(path, std::string("want an integer, got ") + TypeName(value));
}
}  // namespace

Result<int64_t> JsonObjectReader::RequiredInt(std::string_view key) {
  auto value = Required(key);
  if (!value) return value.error();
  return JsonInt(**value, PathOf(key));
}

Result<std::optional<int64_t>> JsonObjectReader::OptionalInt(std::string_view key) {
  const Json* value = Find(key);
  if (value == nullptr) return std::optional<int64_t>();
  auto number = JsonInt(*value, PathOf(key));
  if (!number) return number.error();
  return std::optional<int64_t>(*number);
}

Result<std::string> JsonObjectReader::RequiredString(std::string_view key) {
  auto value = Required(key);
  if (!value) return value.error();
  if (!(*value)->is_string()) {
    return JsonError(PathOf(key), std::string("want a string, got ") + TypeName(**value));
  }
  return (*value)->get<std::string>();
}

Result<std::optional<std::string>> JsonObjectReader::OptionalString(std::string_view key) {
  const Json* value = Find(key);
  if (value == nullptr) return std::optional<std::string>();
  if (!value->is_string()) {
    return JsonError(PathOf(key), std::string("want a string, got ") + TypeName(*value));
  }
  return std::optional<std::string>(value->get<std::string>());
}

Result<std::optional<bool>> JsonObjectReader::OptionalBool(std::string_view key) {
  const Json* value = Find(key);
  if (value == nullptr) return std::optional<bool>();
  if (!value->is_boolean()) {
    return JsonError(PathOf(key), std::string("want true or false, got ") + TypeName(*value));
  }
  return std::optional<bool>(value->get<bool>());
}

Result<void> JsonObjectReader::CheckNoUnknownKeys() const {
  for (auto it = object_->begin(); it != object_->end(); ++it) {
    if (used_.find(it.key()) == used_.end()) return JsonError(PathOf(it.key()), "unknown key");
  }
  return Ok();
}

Result<Eigen::VectorXd> JsonNumberArray(const Json& value, const std::string& path, int size) {
  const std::string want = "want an array of " + std::to_string(size) + " numbers";
  if (!value.is_array()) return JsonError(path, want + ", got " + TypeName(value));
  if (static_cast<int>(value.size()) != size) {
    return JsonError(path, want + ", got " + std::to_string(value.size()) + " elements");
  }
  Eigen::VectorXd out(size);
  for (int i = 0; i < size; ++i) {
    auto number = JsonNumber(value[i], path + "[" + std::to_string(i) + "]");
    if (!number) return number.error();
    out[i] = *number;
  }
  return out;
}

Result<Eigen::Vector2d> JsonVec2(const Json& value, const std::string& path) {
  auto array = JsonNumberArray(value, path, 2);
  if (!array) return array.error();
  return Eigen::Vector2d((*array)[0], (*array)[1]);
}

Result<Eigen::Vector3d> JsonVec3(const Json& value, const std::string& path) {
  auto array = JsonNumberArray(value, path, 3);
  if (!array) return array.error();
  return Eigen::Vector3d((*array)[0], (*array)[1], (*array)[2]);
}

}  // namespace rttloc::core
