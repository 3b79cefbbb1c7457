#include <gtest/gtest.h>

#include "deflash/service/membership.hpp"

namespace deflash::service {
namespace {

TEST(Rendezvous, NoWorkersNoOwner) { EXPECT_EQ(rendezvous_owner("job", {}), ""); }

}  // namespace
}  // namespace deflash::service
