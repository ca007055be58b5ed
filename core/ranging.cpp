#include "core/ranging.h"

#include <string>

namespace rttloc::core {

std::string_view RangingModeName(RangingMode mode) {
  return mode == RangingMode::kOneSided ? "one_sided" : "two_sided";
}

Result<RangingMode> ParseRangingMode(std::string_view name) {
  if (name == "one_sided") return RangingMode::kOneSided;
  if (name == "two_sided") return RangingMode::kTwoSided;
  return MakeError(ErrorCode::kParse,
                   "unknown mode '" + std::string(name) + "' (want one_sided or two_sided)");
}

std::string_view RangeStatusName(RangeStatus status) {
  switch (status) {
    case RangeStatus::kSuccess:
      return "success";
    case RangeStatus::kNoResponse:
      return "no_response";
    case RangeStatus::kFailed:
      return "failed";
  }
  return "?";
}

Result<RangeStatus> ParseRangeStatus(std::string_view name) {
  if (name == "success") return RangeStatus::kSuccess;
  if (name == "no_response") return RangeStatus::kNoResponse;
  if (name == "failed") return RangeStatus::kFailed;
  return MakeError(ErrorCode::kParse, "unknown status '" + std::string(name) +
                                          "' (want success, no_response or failed)");
}

}  // namespace rttloc::core
