// Errors as values: a small Result<T> with the std::expected surface (GCC 12 has <expected> only
// under -std=c++23). Every boundary with the outside (files, kernel, D-Bus, config) returns one.
#ifndef RTTLOC_CORE_RESULT_H_
#define RTTLOC_CORE_RESULT_H_

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace rttloc::core {

enum class ErrorCode {
  kInvalidArgument,  // a value is out of range or malformed
  kParse,            // a file or message could not be parsed
  kNotFound,         // a file, key or object does not exist
  kIo,               // reading or writing failed
  kUnsupported,      // the request is valid but cannot be served here
  kBusy,             // try again later
  kKernel,           // the kernel refused (sys_errno says why)
  kInternal,         // a bug: an invariant did not hold
};

const char* ErrorCodeName(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
  int sys_errno = 0;  // 0 when no errno applies

  // "parse error: site.json: key 'bounds': ..." style text for logs and stderr.
  std::string ToString() const;
};

inline Error MakeError(ErrorCode code, std::string message, int sys_errno = 0) {
  return Error{code, std::move(message), sys_errno};
}

// Prefixes the message with context, keeping the code: Wrap(e, "site.json") -> "site.json: ...".
inline Error Wrap(Error error, const std::string& context) {
  error.message = context + ": " + error.message;
  return error;
}

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : storage_(std::in_place_index<0>, std::move(value)) {}      // NOLINT
  Result(Error error) : storage_(std::in_place_index<1>, std::move(error)) {}  // NOLINT

  bool has_value() const { return storage_.index() == 0; }
  explicit operator bool() const { return has_value(); }

  T& value() & {
    assert(has_value());
    return std::get<0>(storage_);
  }
  const T& value() const& {
    assert(has_value());
    return std::get<0>(storage_);
  }
  T&& value() && {
    assert(has_value());
    return std::get<0>(std::move(storage_));
  }
  const Error& error() const {
    assert(!has_value());
    return std::get<1>(storage_);
  }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Error> storage_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT

  bool has_value() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const {
    assert(!ok_);
    return error_;
  }

 private:
  Error error_;
  bool ok_ = true;
};

inline Result<void> Ok() { return {}; }

#define RTTLOC_CONCAT_INNER_(a, b) a##b
#define RTTLOC_CONCAT_(a, b) RTTLOC_CONCAT_INNER_(a, b)

// `RTTLOC_ASSIGN_OR_RETURN(auto x, Parse(...));` declares x from the value or returns the error.
#define RTTLOC_ASSIGN_OR_RETURN(lhs, expr) \
  RTTLOC_ASSIGN_OR_RETURN_IMPL_(RTTLOC_CONCAT_(rttloc_result_, __LINE__), lhs, expr)
#define RTTLOC_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                  \
  if (!tmp.has_value()) return tmp.error();           \
  lhs = std::move(tmp).value()

// `RTTLOC_RETURN_IF_ERROR(Check(...));` returns the error of a failed Result<void> (or Result<T>).
#define RTTLOC_RETURN_IF_ERROR(expr)                                \
  do {                                                              \
    auto rttloc_status_ = (expr);                                   \
    if (!rttloc_status_.has_value()) return rttloc_status_.error(); \
  } while (false)

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_RESULT_H_
