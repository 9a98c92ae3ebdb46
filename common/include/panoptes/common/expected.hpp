#pragma once
// A value or the error that prevented it: what the cores return where a
// caller must handle a failure (docs/architecture.md, "Errors"). GCC 12 has
// no std::expected in C++20, so this is the small subset the project needs.
// "Nothing found" is not an error: that is an empty std::optional.

#include <optional>
#include <string>
#include <utility>

namespace panoptes {

struct Error {
  Error(std::string message_) : message(std::move(message_)) {}  // NOLINT: implicit on purpose
  Error(std::string field_, std::string message_) : field(std::move(field_)), message(std::move(message_)) {}
  Error(const char* message_) : message(message_) {}  // NOLINT

  std::string field;    // the setting at fault, as named in its .proto ("tracker.min_area"); may be empty
  std::string message;  // what is wrong and where: "cam1.yml: missing key 'camera_matrix'"
  std::string str() const { return field.empty() ? message : field + ": " + message; }
};

template <class T>
class Expected {
 public:
  Expected(T value) : value_(std::move(value)) {}  // NOLINT: implicit on purpose
  Expected(Error error) : error_(std::move(error)) {}  // NOLINT

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  T& value() & { return *value_; }
  const T& value() const& { return *value_; }
  T&& value() && { return std::move(*value_); }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }
  T& operator*() & { return *value_; }
  const T& operator*() const& { return *value_; }
  T&& operator*() && { return std::move(*value_); }
  const Error& error() const { return error_; }

 private:
  std::optional<T> value_;
  Error error_{""};
};

}  // namespace panoptes
