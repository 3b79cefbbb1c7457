#pragma once
// Failed Cyclone DDS calls become deflash::dds::Error. The message says what was being done, Cyclone's own
// text for the return code, and where the cause is usually found, e.g.
//   creating topic 'deflash_job_status' of type deflash::bus::JobStatus: Precondition Not Met (-4): ...
#include <dds/dds.h>

#include <string>

#include "deflash/core/error.hpp"

namespace deflash::dds {

class Error : public deflash::Error {
 public:
  // doing: what the caller was doing, e.g. "writing to topic 'deflash_point_cloud'".
  // hint: optional likely cause for the person at the line; empty for none.
  Error(dds_return_t code, const std::string& doing, const std::string& hint = {});

  // The Cyclone DDS return code (DDS_RETCODE_...), negative.
  dds_return_t code() const noexcept { return code_; }

 private:
  dds_return_t code_;
};

// Throws Error for a negative return code; returns the value otherwise (Cyclone returns handles and counts
// through the same type). doing is only evaluated into a message on failure, so pass a string literal or a
// cheap string on hot paths.
inline dds_return_t check(dds_return_t rc, const char* doing) {
  if (rc < 0) throw Error(rc, doing);
  return rc;
}
inline dds_return_t check(dds_return_t rc, const std::string& doing) {
  if (rc < 0) throw Error(rc, doing);
  return rc;
}

}  // namespace deflash::dds
