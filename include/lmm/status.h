// Errors are values: every fallible call returns a Status or a Result<T>. Nothing in lmm throws
// across its API, calls exit/abort, or reads out of bounds on bad input.
#pragma once

#include <new>
#include <string>
#include <type_traits>
#include <utility>
#include "lmm/error_code.h"
#include "lmm/export.h"

namespace lmm {

class LMM_API Status {
 public:
  Status() noexcept = default;
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status success() noexcept { return Status(); }

  bool ok() const noexcept { return code_ == ErrorCode::Ok; }
  explicit operator bool() const noexcept { return ok(); }
  ErrorCode code() const noexcept { return code_; }
  const std::string& message() const noexcept { return message_; }
  // "code_name: message", for logs.
  std::string to_string() const;

 private:
  ErrorCode code_ = ErrorCode::Ok;
  std::string message_;
};

// A value or the Status saying why there is none. T must be movable.
template <class T>
class Result {
 public:
  Result(T value) : has_value_(true) { new (&storage_.value) T(std::move(value)); }
  Result(Status status) : status_(std::move(status)) {
    if (status_.ok()) status_ = Status(ErrorCode::InvalidArgument, "Result built from an ok Status");
  }
  Result(Result&& other) noexcept(std::is_nothrow_move_constructible<T>::value)
      : status_(std::move(other.status_)), has_value_(other.has_value_) {
    if (has_value_) new (&storage_.value) T(std::move(*other.ptr()));
  }
  Result(const Result&) = delete;
  Result& operator=(const Result&) = delete;
  Result& operator=(Result&&) = delete;
  ~Result() {
    if (has_value_) ptr()->~T();
  }

  bool ok() const noexcept { return has_value_; }
  explicit operator bool() const noexcept { return has_value_; }
  const Status& status() const noexcept { return status_; }

  // Only valid when ok().
  T& value() & noexcept { return *ptr(); }
  const T& value() const& noexcept { return *ptr(); }
  T&& value() && noexcept { return std::move(*ptr()); }
  T* operator->() noexcept { return ptr(); }
  const T* operator->() const noexcept { return ptr(); }
  T& operator*() & noexcept { return *ptr(); }
  const T& operator*() const& noexcept { return *ptr(); }

 private:
  T* ptr() noexcept { return &storage_.value; }
  const T* ptr() const noexcept { return &storage_.value; }

  // A union member: constructed and destroyed by hand, only when has_value_.
  union Storage {
    Storage() noexcept {}
    ~Storage() {}
    T value;
  };
  Status status_;
  bool has_value_ = false;
  Storage storage_;
};

}  // namespace lmm
