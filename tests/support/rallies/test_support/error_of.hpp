#pragma once
// The message of the rallies::Error a piece of code throws (tests only).
#include <functional>
#include <string>

#include "rallies/core/error.hpp"

namespace rallies::test_support {

/// What `f` throws as a rallies::Error, or "" when it throws nothing (other exceptions pass).
inline std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace rallies::test_support
