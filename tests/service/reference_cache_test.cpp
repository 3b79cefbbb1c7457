// The reference cache's keying and eviction (no bus: the key function and the LRU map it uses).
#include <gtest/gtest.h>

#include "deflash/service/recently_used.hpp"
#include "deflash/service/reference_cache.hpp"

namespace deflash::service {
namespace {

TEST(PreparationKey, EveryParameterTellsPreparationsApart) {
  // The old key kept only parameters named reference.*, registration.* or surface.*: these two jobs got the
  // same preparation, so an option under another name that shaped the model would have reused a stale one.
  EXPECT_NE(preparation_key("part@1", {{"segmentation.tolerance_mm", "0.3"}}), preparation_key("part@1", {}));
  EXPECT_NE(preparation_key("part@1", {{"segmentation.tolerance_mm", "0.3"}}),
            preparation_key("part@1", {{"segmentation.tolerance_mm", "0.4"}}));
  EXPECT_NE(preparation_key("part@1", {{"reference.mesh_sample_points", "1000"}}), preparation_key("part@1", {}));
}

TEST(PreparationKey, SameModelAndParametersShareAPreparation) {
  const Parameters parameters{{"registration.ransac.seed", "7"}, {"surface.plane_neighbours", "8"}};
  EXPECT_EQ(preparation_key("part@1", parameters), preparation_key("part@1", parameters));
  EXPECT_EQ(preparation_key("part@1", {}), preparation_key("part@1", {}));
  EXPECT_NE(preparation_key("part@1", parameters), preparation_key("part@2", parameters));
}

TEST(PreparationKey, OrderCountsBecauseALaterParameterWins) {
  const Parameters a{{"registration.ransac.seed", "7"}, {"registration.ransac.seed", "8"}};
  const Parameters b{{"registration.ransac.seed", "8"}, {"registration.ransac.seed", "7"}};
  EXPECT_NE(preparation_key("part@1", a), preparation_key("part@1", b));
}

TEST(PreparationKey, NoValueCanImitateASeparator) {
  EXPECT_NE(preparation_key("m", {{"a", "1|b=2"}}), preparation_key("m", {{"a", "1"}, {"b", "2"}}));
  EXPECT_NE(preparation_key("m|a", {}), preparation_key("m", {{"a", ""}}));
}

TEST(RecentlyUsed, KeepsAtMostItsCapacityAndDropsTheLeastRecentlyUsed) {
  RecentlyUsed<int> cache(2);
  cache.put("a", 1);
  cache.put("b", 2);
  ASSERT_NE(cache.find("a"), nullptr);  // a is now more recent than b
  cache.put("c", 3);
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_TRUE(cache.contains("a"));
  EXPECT_FALSE(cache.contains("b"));
  EXPECT_EQ(*cache.find("c"), 3);
}

TEST(RecentlyUsed, ReplacingAnEntryKeepsOneCopyOfItsKey) {
  RecentlyUsed<int> cache(2);
  cache.put("a", 1);
  cache.put("a", 2);
  cache.put("b", 3);
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_EQ(*cache.find("a"), 2);
  EXPECT_EQ(*cache.find("b"), 3);
}

TEST(RecentlyUsed, ACapacityOfZeroStillKeepsOne) {
  RecentlyUsed<int> cache(0);
  cache.put("a", 1);
  cache.put("b", 2);
  EXPECT_EQ(cache.size(), 1u);
  EXPECT_EQ(cache.find("a"), nullptr);
  EXPECT_EQ(*cache.find("b"), 2);
}

}  // namespace
}  // namespace deflash::service
