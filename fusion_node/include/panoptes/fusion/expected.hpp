#pragma once
// A value or an error message: what the fusion core returns where a caller
// must handle a failure (STYLE.md, Interfaces and errors). GCC 12 has no
// std::expected in C++20, so this is the small subset the core needs.

#include <optional>
#include <string>
#include <utility>

namespace panoptes::fusion {

struct Error {
  std::string message;  // says what and where: "cam1.yml: missing key 'camera_matrix'"
};

template <class T>
class Expected {
 public:
  Expected(T value) : value_(std::move(value)) {}           // NOLINT: implicit on purpose
  Expected(Error error) : error_(std::move(error.message)) {}  // NOLINT

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }
  T& operator*() { return *value_; }
  const T& operator*() const { return *value_; }
  const std::string& error() const { return error_; }

 private:
  std::optional<T> value_;
  std::string error_;
};

}  // namespace panoptes::fusion
