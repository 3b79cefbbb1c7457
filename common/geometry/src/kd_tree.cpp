#include "deflash/geometry/kd_tree.hpp"

#include <limits>

#include <nanoflann.hpp>

#include "deflash/core/error.hpp"

namespace deflash::geometry {
namespace {

// nanoflann reads the points through this adaptor; it owns them so the tree can never dangle.
struct PointSet {
  std::vector<Point3f> points;
  std::size_t kdtree_get_point_count() const { return points.size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const {
    const Point3f& p = points[i];
    return dim == 0 ? p.x : (dim == 1 ? p.y : p.z);
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointSet, float, std::uint32_t>,
                                                 PointSet, 3, std::uint32_t>;

// Leaves of ~10 points: the usual sweet spot for 3D queries of a few to a few dozen neighbours.
constexpr std::size_t kLeafSize = 10;

}  // namespace

struct KdTree::Index {
  PointSet set;
  Tree tree;
  explicit Index(std::vector<Point3f> points)
      : set{std::move(points)}, tree(3, set, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize)) {
    tree.buildIndex();
  }
};

KdTree::KdTree(std::vector<Point3f> points) {
  require(!points.empty(), "KD-tree: no points to build from");
  require(points.size() < std::numeric_limits<std::uint32_t>::max(), "KD-tree: more than 2^32 - 1 points");
  index_ = std::make_unique<Index>(std::move(points));
}

KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

std::size_t KdTree::size() const { return index_->set.points.size(); }
const std::vector<Point3f>& KdTree::points() const { return index_->set.points; }

Neighbour KdTree::nearest(const Point3f& query) const {
  Neighbour n;
  k_nearest(query, 1, &n);
  return n;
}

std::size_t KdTree::k_nearest(const Point3f& query, std::size_t k, Neighbour* out) const {
  constexpr std::size_t kStack = 64;
  std::uint32_t indices_stack[kStack];
  float distances_stack[kStack];
  std::vector<std::uint32_t> indices_heap;
  std::vector<float> distances_heap;
  std::uint32_t* indices = indices_stack;
  float* distances = distances_stack;
  if (k > kStack) {
    indices_heap.resize(k);
    distances_heap.resize(k);
    indices = indices_heap.data();
    distances = distances_heap.data();
  }
  const float q[3] = {query.x, query.y, query.z};
  nanoflann::KNNResultSet<float, std::uint32_t, std::size_t> result(k);
  result.init(indices, distances);
  index_->tree.findNeighbors(result, q, nanoflann::SearchParams());
  const std::size_t n = result.size();
  for (std::size_t i = 0; i < n; ++i) out[i] = Neighbour{indices[i], distances[i]};
  return n;
}

std::vector<Neighbour> KdTree::k_nearest(const Point3f& query, std::size_t k) const {
  std::vector<Neighbour> out(k);
  out.resize(k_nearest(query, k, out.data()));
  return out;
}

void KdTree::within_radius(const Point3f& query, float radius_mm, std::vector<Neighbour>& out) const {
  out.clear();
  thread_local std::vector<std::pair<std::uint32_t, float>> found;
  found.clear();
  const float q[3] = {query.x, query.y, query.z};
  index_->tree.radiusSearch(q, radius_mm * radius_mm, found, nanoflann::SearchParams(32, 0.0f, true));
  out.reserve(found.size());
  for (const auto& [index, d2] : found) out.push_back(Neighbour{index, d2});
}

}  // namespace deflash::geometry
