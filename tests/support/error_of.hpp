#pragma once
// The message of the deflash::Error a call throws, for tests that check what an error says.
#include <functional>
#include <string>

#include "deflash/core/error.hpp"

namespace deflash::testing {

// e.what() of the Error `call` throws; "no error" when it throws none (other exceptions pass through).
inline std::string error_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace deflash::testing
