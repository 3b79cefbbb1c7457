// The small shared helpers of core: grid cells, the median, FNV-1a.
#include <gtest/gtest.h>

#include "deflash/core/fnv1a.hpp"
#include "deflash/core/median.hpp"
#include "deflash/core/point_cloud.hpp"

namespace deflash {
namespace {

TEST(Grid, CellsAndRowsAndColumnsAreRowMajor) {
  Grid grid;
  grid.width = 4;
  grid.height = 3;
  EXPECT_EQ(grid.cell_at(2, 1), 9u);
  EXPECT_EQ(grid.row_of(9), 2u);
  EXPECT_EQ(grid.column_of(9), 1u);
  for (std::size_t cell = 0; cell < grid.cell_count(); ++cell)
    EXPECT_EQ(grid.cell_at(grid.row_of(cell), grid.column_of(cell)), cell);
}

TEST(Grid, PointIndexByCellMarksMissingCells) {
  PointCloud cloud;
  cloud.points = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  cloud.grid.width = 3;
  cloud.grid.height = 2;
  cloud.grid.cell = {0, 2, 4};
  EXPECT_EQ(point_index_by_cell(cloud), (std::vector<std::int32_t>{0, kNoPoint, 1, kNoPoint, 2, kNoPoint}));
  EXPECT_TRUE(point_index_by_cell(PointCloud{}).empty());
}

TEST(Median, UpperMiddleForAnEvenCountZeroForNone) {
  EXPECT_EQ(median_of({}), 0.0);
  EXPECT_EQ(median_of({3}), 3.0);
  EXPECT_EQ(median_of({5, 1, 3}), 3.0);
  EXPECT_EQ(median_of({4, 1, 3, 2}), 3.0);
}

TEST(Fnv1a64, MatchesThePublishedTestVectors) {
  EXPECT_EQ(Fnv1a64().value(), 0xcbf29ce484222325ull);
  Fnv1a64 a;
  a.add("a");
  EXPECT_EQ(a.value(), 0xaf63dc4c8601ec8cull);
  Fnv1a64 foobar;
  foobar.add("foo");
  foobar.add("bar");  // incremental: the same as one call
  EXPECT_EQ(foobar.value(), 0x85944171f73967e8ull);
}

}  // namespace
}  // namespace deflash
