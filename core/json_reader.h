// Strict reading of JSON objects: every key must be known, every value of the right type, and every
// error names its path ("aps[3].position: want an array of 3 numbers").
#ifndef RTTLOC_CORE_JSON_READER_H_
#define RTTLOC_CORE_JSON_READER_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <string_view>

#include "core/result.h"

namespace rttloc::core {

using Json = nlohmann::json;

// Parses one JSON text; the error names `source` and the line and column of the problem.
Result<Json> ParseJsonText(std::string_view text, const std::string& source);

class JsonObjectReader {
 public:
  // `path` is how errors name this object, e.g. "aps[2]" (empty for the top level).
  static Result<JsonObjectReader> From(const Json& value, std::string path);

  bool Has(std::string_view key) const;
  // Marks `key` as known; returns nullptr when absent.
  const Json* Find(std::string_view key);

  Result<const Json*> Required(std::string_view key);
  Result<double> RequiredNumber(std::string_view key);
  Result<std::optional<double>> OptionalNumber(std::string_view key);
  Result<int64_t> RequiredInt(std::string_view key);
  Result<std::optional<int64_t>> OptionalInt(std::string_view key);
  Result<std::string> RequiredString(std::string_view key);
  Result<std::optional<std::string>> OptionalString(std::string_view key);
  Result<std::optional<bool>> OptionalBool(std::string_view key);

  // Errors on the first key that no getter asked for.
  Result<void> CheckNoUnknownKeys() const;

  std::string PathOf(std::string_view key) const;
  const std::string& path() const { return path_; }

 private:
  JsonObjectReader(const Json* object, std::string path)
      : object_(object), path_(std::move(path)) {}

  const Json* object_;
  std::string path_;
  std::set<std::string, std::less<>> used_;
};

// Reads a finite number; `path` names it in the error.
Result<double> JsonNumber(const Json& value, const std::string& path);
// Reads an array of exactly `size` finite numbers.
Result<Eigen::VectorXd> JsonNumberArray(const Json& value, const std::string& path, int size);
Result<Eigen::Vector2d> JsonVec2(const Json& value, const std::string& path);
Result<Eigen::Vector3d> JsonVec3(const Json& value, const std::string& path);

// Error helper: "<path>: <what>".
Error JsonError(const std::string& path, const std::string& what);

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_JSON_READER_H_
