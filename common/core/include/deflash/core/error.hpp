#pragma once
// The one exception type of the deflash libraries. Its message is written for the person at the line:
// it names the thing (file, payload, parameter) and what is wrong with it.
#include <stdexcept>
#include <string>

namespace deflash {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws Error(message) when the condition does not hold.
inline void require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

}  // namespace deflash
