#include "deflash/dds/error.hpp"

#include <string>

namespace deflash::dds {
namespace {

std::string describe(dds_return_t code, const std::string& doing, const std::string& hint) {
  std::string message = doing + ": " + dds_strretcode(code) + " (" + std::to_string(code) + ")";
  if (!hint.empty()) message += ": " + hint;
  return message;
}

}  // namespace

Error::Error(dds_return_t code, const std::string& doing, const std::string& hint)
    : deflash::Error(describe(code, doing, hint)), code_(code) {}

}  // namespace deflash::dds
