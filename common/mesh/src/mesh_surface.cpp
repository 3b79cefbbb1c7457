#include "deflash/mesh/mesh_surface.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/mesh/mesh.hpp"

namespace deflash::mesh {
namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// What the inner loop reads per triangle: one corner and two edge vectors, 72 bytes, in BVH leaf order.
struct Triangle {
  double a[3];
  double ab[3];
  double ac[3];
};

// Bounds in float: the vertices are floats, so the float min/max is the exact box of the triangles.
// count == 0: inner node with children at `first` and `first + 1`; otherwise a leaf of triangles
// [first, first + count).
struct Node {
  float low[3];
  float high[3];
  std::uint32_t first;
  std::uint32_t count;
};

// Region of the closest point: 0 face, 1..3 edges (corners 0-1, 1-2, 2-0), 4..6 corners 0..2.
struct TriangleClosest {
  double point[3];
  double squared_distance;
  int region;
};

inline double dot3(const double* u, const double* v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; }

// Closest point of a triangle by its Voronoi regions (the classic barycentric case analysis, Ericson,
// Real-Time Collision Detection 5.1.5): corner regions first, then edges, else the face interior.
inline void closest_on_triangle(const Triangle& t, const double* p, TriangleClosest& out) {
  const double ap[3] = {p[0] - t.a[0], p[1] - t.a[1], p[2] - t.a[2]};
  auto finish = [&](double s, double r, int region) {  // point = a + s ab + r ac
    for (int k = 0; k < 3; ++k) out.point[k] = t.a[k] + s * t.ab[k] + r * t.ac[k];
    const double d[3] = {p[0] - out.point[0], p[1] - out.point[1], p[2] - out.point[2]};
    out.squared_distance = dot3(d, d);
    out.region = region;
  };
  const double d1 = dot3(t.ab, ap), d2 = dot3(t.ac, ap);
  if (d1 <= 0 && d2 <= 0) return finish(0, 0, 4);
  const double bp[3] = {ap[0] - t.ab[0], ap[1] - t.ab[1], ap[2] - t.ab[2]};
  const double d3 = dot3(t.ab, bp), d4 = dot3(t.ac, bp);
  if (d3 >= 0 && d4 <= d3) return finish(1, 0, 5);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return finish(d1 / (d1 - d3), 0, 1);
  const double cp[3] = {ap[0] - t.ac[0], ap[1] - t.ac[1], ap[2] - t.ac[2]};
  const double d5 = dot3(t.ab, cp), d6 = dot3(t.ac, cp);
  if (d6 >= 0 && d5 <= d6) return finish(0, 1, 6);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return finish(0, d2 / (d2 - d6), 3);
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return finish(1 - w, w, 2);
  }
  const double scale = 1 / (va + vb + vc);
  finish(vb * scale, vc * scale, 0);
}

// The search layout: each inner node holds the boxes of both its children, so one 64-byte line gives
// everything a step of the descent needs. child[k] is a node index when count[k] == 0, else the first
// slot of a leaf of count[k] triangles.
struct alignas(64) WideNode {
  float low[2][3];
  float high[2][3];
  std::uint32_t child[2];
  std::uint32_t count[2];
};

inline double box_squared_distance(const float* low, const float* high, const double* p) {
  double sum = 0;
  for (int k = 0; k < 3; ++k) {
    const double lo = low[k], hi = high[k];
    const double d = p[k] < lo ? lo - p[k] : (p[k] > hi ? p[k] - hi : 0.0);
    sum += d * d;
  }
  return sum;
}

// Cell key of integer cell coordinates (each < 2^21).
inline std::uint64_t cell_key(std::uint64_t x, std::uint64_t y, std::uint64_t z) { return x | y << 21 | z << 42; }

inline std::uint64_t hash_key(std::uint64_t key) {
  key ^= key >> 31;
  key *= 0x7FB5D329728EA185ull;
  key ^= key >> 27;
  key *= 0x81DADEF4BC2DD44Dull;
  return key ^ (key >> 33);
}

struct Box {
  Eigen::Vector3f low = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f high = Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity());
  void grow(const Box& b) {
    low = low.cwiseMin(b.low);
    high = high.cwiseMax(b.high);
  }
  void grow(const Eigen::Vector3f& p) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  float half_area() const {
    if (low.x() > high.x()) return 0;
    const Eigen::Vector3f e = high - low;
    return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
  }
};

// Top-down BVH over triangle boxes: binned surface-area heuristic, object-median split when SAH finds no
// useful cut or the tree gets deep (bounds the depth and so the query stack).
class BvhBuilder {
 public:
  static constexpr int kBins = 12;
  static constexpr std::uint32_t kMaxLeaf = 4;
  static constexpr int kSahDepth = 40;

  BvhBuilder(std::vector<Box> boxes, std::vector<Eigen::Vector3f> centroids)
      : boxes_(std::move(boxes)), centroids_(std::move(centroids)) {}

  void build(std::vector<std::uint32_t>& order, std::vector<Node>& nodes) {
    order_ = &order;
    nodes_ = &nodes;
    nodes.clear();
    nodes.reserve(2 * order.size() / kMaxLeaf + 2);
    nodes.push_back({});
    split(0, 0, static_cast<std::uint32_t>(order.size()), 0);
  }

  int depth() const { return max_depth_; }

 private:
  void make_leaf(std::size_t node, std::uint32_t begin, std::uint32_t end, const Box& box) {
    Node& n = (*nodes_)[node];
    for (int k = 0; k < 3; ++k) {
      n.low[k] = box.low[k];
      n.high[k] = box.high[k];
    }
    n.first = begin;
    n.count = end - begin;
  }

  void split(std::size_t node, std::uint32_t begin, std::uint32_t end, int depth) {
    max_depth_ = std::max(max_depth_, depth);
    std::vector<std::uint32_t>& order = *order_;
    Box box, centroid_box;
    for (std::uint32_t i = begin; i < end; ++i) {
      box.grow(boxes_[order[i]]);
      centroid_box.grow(centroids_[order[i]]);
    }
    const std::uint32_t count = end - begin;
    if (count <= kMaxLeaf) return make_leaf(node, begin, end, box);

    int axis = 0;
    const Eigen::Vector3f extent = centroid_box.high - centroid_box.low;
    extent.maxCoeff(&axis);
    std::uint32_t middle = begin + count / 2;
    bool use_median = depth >= kSahDepth || !(extent[axis] > 0);
    if (!use_median) {
      struct Bin {
        Box box;
        std::uint32_t count = 0;
      };
      std::array<Bin, kBins> bins{};
      const float scale = float(kBins) / extent[axis];
      auto bin_of = [&](std::uint32_t t) {
        return std::min(kBins - 1, static_cast<int>((centroids_[t][axis] - centroid_box.low[axis]) * scale));
      };
      for (std::uint32_t i = begin; i < end; ++i) {
        Bin& b = bins[static_cast<std::size_t>(bin_of(order[i]))];
        b.box.grow(boxes_[order[i]]);
        ++b.count;
      }
      std::array<float, kBins> right_cost{};
      Box right;
      std::uint32_t right_count = 0;
      for (int b = kBins - 1; b > 0; --b) {
        right.grow(bins[static_cast<std::size_t>(b)].box);
        right_count += bins[static_cast<std::size_t>(b)].count;
        right_cost[static_cast<std::size_t>(b)] = right.half_area() * float(right_count);
      }
      Box left;
      std::uint32_t left_count = 0;
      float best_cost = std::numeric_limits<float>::infinity();
      int best_cut = -1;
      for (int b = 1; b < kBins; ++b) {
        left.grow(bins[static_cast<std::size_t>(b - 1)].box);
        left_count += bins[static_cast<std::size_t>(b - 1)].count;
        if (left_count == 0 || left_count == count) continue;
        const float cost = left.half_area() * float(left_count) + right_cost[static_cast<std::size_t>(b)];
        if (cost < best_cost) {
          best_cost = cost;
          best_cut = b;
        }
      }
      if (best_cut < 0) {
        use_median = true;
      } else {
        const auto mid = std::partition(order.begin() + begin, order.begin() + end,
                                        [&](std::uint32_t t) { return bin_of(t) < best_cut; });
        middle = static_cast<std::uint32_t>(mid - order.begin());
      }
    }
    if (use_median) {
      middle = begin + count / 2;
      std::nth_element(order.begin() + begin, order.begin() + middle, order.begin() + end,
                       [&](std::uint32_t x, std::uint32_t y) {
                         const float cx = centroids_[x][axis], cy = centroids_[y][axis];
                         return cx < cy || (cx == cy && x < y);
                       });
    }
    const auto children = static_cast<std::uint32_t>(nodes_->size());
    nodes_->push_back({});
    nodes_->push_back({});
    {
      Node& n = (*nodes_)[node];
      for (int k = 0; k < 3; ++k) {
        n.low[k] = box.low[k];
        n.high[k] = box.high[k];
      }
      n.first = children;
      n.count = 0;
    }
    split(children, begin, middle, depth + 1);
    split(children + 1, middle, end, depth + 1);
  }

  std::vector<Box> boxes_;
  std::vector<Eigen::Vector3f> centroids_;
  std::vector<std::uint32_t>* order_ = nullptr;
  std::vector<Node>* nodes_ = nullptr;
  int max_depth_ = 0;
};

Eigen::Vector3d normalized_or(const Eigen::Vector3d& v, const Eigen::Vector3d& fallback) {
  const double length = v.norm();
  return length > 0 ? Eigen::Vector3d(v / length) : fallback;
}

}  // namespace

struct MeshSurface::Impl {
  std::vector<WideNode> nodes;
  std::vector<Triangle> triangles;                  // by slot (BVH leaf order)
  std::vector<std::uint32_t> mesh_index;            // slot -> index into the mesh's triangles
  std::vector<Eigen::Vector3d> face_normal;         // by slot
  std::vector<std::array<std::uint32_t, 3>> edges;  // by slot: edge ids of corners 0-1, 1-2, 2-0
  std::vector<std::array<std::uint32_t, 3>> corners;  // by slot: vertex ids
  std::vector<Eigen::Vector3d> edge_normal;         // angle-weighted pseudo-normal of each edge
  std::vector<Eigen::Vector3d> vertex_normal;       // ... and of each vertex

  // A sparse grid of cubic cells, each listing every triangle that touches it. A query whose closest
  // triangle in its own cell is nearer than the cell's walls needs nothing else: any closer triangle
  // would have to reach into the ball around the query, so into the cell, so be on its list. That
  // settles most scan points (they lie on the surface) without a descent of the BVH.
  struct Cell {
    std::uint64_t key = kEmptyKey;
    std::uint32_t first = 0;
    std::uint32_t count = 0;
  };
  static constexpr std::uint64_t kEmptyKey = std::numeric_limits<std::uint64_t>::max();
  static constexpr std::uint32_t kMaxCellTriangles = 48;  // busier cells: the BVH is cheaper
  static constexpr std::int64_t kMaxCellReach = 2;         // at most 3 x 3 x 3 cells per query
  // Cell edge over the side of a square of the mean triangle area: about 1.0 measured fastest for
  // scan points within the noise of the surface (4-6 triangles per cell).
  static constexpr double kCellScale = 1.0;
  double cell_mm = 0;
  double origin[3] = {0, 0, 0};
  std::uint64_t table_mask = 0;
  std::vector<Cell> table;                 // open addressing, linear probing
  std::vector<std::uint32_t> cell_slots;   // triangle slots of each cell, contiguous

  // Best triangle so far of one query.
  struct Best {
    double squared_distance = std::numeric_limits<double>::infinity();
    std::uint32_t slot = kNone;
    TriangleClosest closest{};
  };

  void test(std::uint32_t slot, const double* p, Best& best) const {
    TriangleClosest c;
    closest_on_triangle(triangles[slot], p, c);
    if (c.squared_distance < best.squared_distance) {
      best.squared_distance = c.squared_distance;
      best.slot = slot;
      best.closest = c;
    }
  }

  void test_leaf(std::uint32_t first, std::uint32_t count, const double* p, Best& best) const {
    for (std::uint32_t s = first; s < first + count; ++s) test(s, p, best);
  }

  const Cell* find_cell(std::uint64_t key) const {
    for (std::uint64_t i = hash_key(key) & table_mask;; i = (i + 1) & table_mask) {
      const Cell& cell = table[i];
      if (cell.key == key) return &cell;
      if (cell.key == kEmptyKey) return nullptr;
    }
  }

  // Tries to settle the query from the grid alone; true when `best` is then exact. The ball around the
  // query through the best triangle so far must lie within the cells whose triangles were all tested:
  // any closer triangle would reach into that ball, so into one of those cells, so be on its list.
  bool settle_in_grid(const double* p, Best& best) const {
    if (table.empty()) return false;
    std::int64_t own[3];
    for (int k = 0; k < 3; ++k) {
      const double u = (p[k] - origin[k]) / cell_mm;
      if (!(u >= 0 && u < double(1u << 21))) return false;
      own[k] = static_cast<std::int64_t>(u);
    }
    const Cell* home = find_cell(cell_key(std::uint64_t(own[0]), std::uint64_t(own[1]), std::uint64_t(own[2])));
    if (home != nullptr) {
      if (home->count > kMaxCellTriangles) return false;
      for (std::uint32_t i = home->first; i < home->first + home->count; ++i)
        if (cell_slots[i] != best.slot) test(cell_slots[i], p, best);
    }
    if (best.slot == kNone) return false;
    // The cells the ball reaches into; only a few around the query are worth it, beyond that the BVH is
    // quicker.
    const double radius = std::sqrt(best.squared_distance);
    std::int64_t from[3], to[3];
    for (int k = 0; k < 3; ++k) {
      from[k] = static_cast<std::int64_t>(std::floor((p[k] - radius - origin[k]) / cell_mm));
      to[k] = static_cast<std::int64_t>(std::floor((p[k] + radius - origin[k]) / cell_mm));
      if (to[k] - from[k] > kMaxCellReach || from[k] < 0 || to[k] >= std::int64_t(1) << 21) return false;
    }
    for (std::int64_t z = from[2]; z <= to[2]; ++z)
      for (std::int64_t y = from[1]; y <= to[1]; ++y)
        for (std::int64_t x = from[0]; x <= to[0]; ++x) {
          if (x == own[0] && y == own[1] && z == own[2]) continue;
          const Cell* cell = find_cell(cell_key(std::uint64_t(x), std::uint64_t(y), std::uint64_t(z)));
          if (cell == nullptr) continue;
          if (cell->count > kMaxCellTriangles) return false;
          for (std::uint32_t i = cell->first; i < cell->first + cell->count; ++i)
            if (cell_slots[i] != best.slot) test(cell_slots[i], p, best);
        }
    // The ball only shrank while testing, so it still lies within the cells tested. Rounding at the
    // walls is covered: cells were filled with a margin (see build_grid).
    return true;
  }

  // Exact search: a subtree is skipped only when its box is at least as far as the best triangle; the
  // nearer child is searched first so the bound tightens early.
  void search(const double* p, Best& best) const {
    struct Entry {
      std::uint32_t node;
      double squared_distance;
    };
    Entry stack[128];
    int top = 0;
    stack[top++] = {0, 0.0};
    while (top > 0) {
      const Entry entry = stack[--top];
      if (entry.squared_distance >= best.squared_distance) continue;
      const WideNode& node = nodes[entry.node];
      const double d0 = box_squared_distance(node.low[0], node.high[0], p);
      const double d1 = box_squared_distance(node.low[1], node.high[1], p);
      const int near = d1 < d0 ? 1 : 0, far = 1 - near;
      const double d_near = near ? d1 : d0, d_far = near ? d0 : d1;
      if (node.count[near] > 0 && d_near < best.squared_distance) test_leaf(node.child[near], node.count[near], p, best);
      if (node.count[far] > 0 && d_far < best.squared_distance) test_leaf(node.child[far], node.count[far], p, best);
      // Farther child below the nearer one on the stack, so the nearer is searched first.
      if (node.count[far] == 0 && d_far < best.squared_distance) stack[top++] = {node.child[far], d_far};
      if (node.count[near] == 0 && d_near < best.squared_distance) stack[top++] = {node.child[near], d_near};
    }
  }

  MeshHit hit(const Point3f& query, const Best& best) const {
    const TriangleClosest& c = best.closest;
    MeshHit h;
    h.triangle = mesh_index[best.slot];
    Eigen::Vector3d normal;
    if (c.region == 0) {
      h.feature = Feature::Face;
      normal = face_normal[best.slot];
    } else if (c.region <= 3) {
      h.feature = Feature::Edge;
      h.feature_index = static_cast<std::uint8_t>(c.region - 1);
      normal = edge_normal[edges[best.slot][h.feature_index]];
    } else {
      h.feature = Feature::Vertex;
      h.feature_index = static_cast<std::uint8_t>(c.region - 4);
      normal = vertex_normal[corners[best.slot][h.feature_index]];
    }
    h.surface.point = Eigen::Vector3d(c.point[0], c.point[1], c.point[2]);
    h.surface.normal = normal;
    const Eigen::Vector3d offset = geometry::to_eigen(query) - h.surface.point;
    const double distance = std::sqrt(c.squared_distance);
    h.surface.signed_distance_mm = offset.dot(normal) < 0 ? -distance : distance;
    return h;
  }

  // hint_slot: a triangle likely near the query (the previous query's), or kNone.
  MeshHit closest(const Point3f& query, std::uint32_t hint_slot, std::uint32_t* found_slot = nullptr) const {
    const double p[3] = {query.x, query.y, query.z};
    Best best;
    if (hint_slot != kNone) test(hint_slot, p, best);
    if (!settle_in_grid(p, best)) search(p, best);
    if (found_slot) *found_slot = best.slot;
    return hit(query, best);
  }

  void build_wide_nodes(const std::vector<Node>& binary);
  void build_grid(double surface_area);
};

// From the builder's binary tree (children at first, first + 1) to the search layout.
void MeshSurface::Impl::build_wide_nodes(const std::vector<Node>& binary) {
  nodes.clear();
  auto copy_box = [](const Node& from, WideNode& to, int k) {
    for (int a = 0; a < 3; ++a) {
      to.low[k][a] = from.low[a];
      to.high[k][a] = from.high[a];
    }
  };
  const Node& root = binary[0];
  if (root.count > 0) {  // one leaf: a root with that leaf and an empty box that is never entered
    WideNode w{};
    copy_box(root, w, 0);
    for (int a = 0; a < 3; ++a) {
      w.low[1][a] = std::numeric_limits<float>::infinity();
      w.high[1][a] = -std::numeric_limits<float>::infinity();
    }
    w.child[0] = root.first;
    w.count[0] = root.count;
    w.child[1] = 0;
    w.count[1] = 1;  // a leaf never entered: its box is farther than anything
    nodes.push_back(w);
    return;
  }
  // Inner binary nodes in order of discovery; wide node i describes the children of inner node inner[i].
  std::vector<std::uint32_t> inner = {0};
  for (std::size_t i = 0; i < inner.size(); ++i) {
    const Node& n = binary[inner[i]];
    WideNode w{};
    for (int k = 0; k < 2; ++k) {
      const Node& child = binary[n.first + static_cast<std::uint32_t>(k)];
      copy_box(child, w, k);
      if (child.count > 0) {
        w.child[k] = child.first;
        w.count[k] = child.count;
      } else {
        w.child[k] = static_cast<std::uint32_t>(inner.size());
        w.count[k] = 0;
        inner.push_back(n.first + static_cast<std::uint32_t>(k));
      }
    }
    nodes.push_back(w);
  }
}

void MeshSurface::Impl::build_grid(double surface_area) {
  const std::size_t slots = triangles.size();
  // Boxes of the triangles, and of everything.
  double low[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::infinity()};
  double high[3] = {-low[0], -low[1], -low[2]};
  std::vector<std::array<double, 6>> boxes(slots);
  for (std::size_t s = 0; s < slots; ++s) {
    const Triangle& t = triangles[s];
    for (int k = 0; k < 3; ++k) {
      const double b = t.a[k] + t.ab[k], c = t.a[k] + t.ac[k];
      boxes[s][static_cast<std::size_t>(k)] = std::min({t.a[k], b, c});
      boxes[s][static_cast<std::size_t>(k) + 3] = std::max({t.a[k], b, c});
      low[k] = std::min(low[k], boxes[s][static_cast<std::size_t>(k)]);
      high[k] = std::max(high[k], boxes[s][static_cast<std::size_t>(k) + 3]);
    }
  }
  const double extent = std::max({high[0] - low[0], high[1] - low[1], high[2] - low[2]});
  double cell = kCellScale * std::sqrt(surface_area / double(slots));
  cell = std::max(cell, extent / double(1u << 20));  // cell indices fit 21 bits, with room to spare
  // Bound the work (and memory) of filling: very large triangles cover many cells.
  auto cells_covered = [&](double size) {
    double total = 0;
    for (const auto& b : boxes)
      total += (std::floor((b[3] - low[0]) / size) - std::floor((b[0] - low[0]) / size) + 1) *
               (std::floor((b[4] - low[1]) / size) - std::floor((b[1] - low[1]) / size) + 1) *
               (std::floor((b[5] - low[2]) / size) - std::floor((b[2] - low[2]) / size) + 1);
    return total;
  };
  while (cells_covered(cell) > 16.0 * double(slots) + 1e6) cell *= 1.5;
  if (!(cell > 0) || !std::isfinite(cell)) return;  // no grid: every query goes to the BVH
  cell_mm = cell;
  for (int k = 0; k < 3; ++k) origin[k] = low[k] - cell;

  // (cell key, slot) for every cell a triangle touches (separating-axis test: the box axes, the
  // triangle's normal and the 9 edge-axis cross products). Cells are taken a little larger than they
  // are (margin), so rounding never leaves out a triangle that touches a cell.
  const double margin = cell * 1e-6;
  const double half = 0.5 * cell + margin;
  // In parallel blocks of triangles, joined in block order: the same lists for any thread count.
  using Entry = std::pair<std::uint64_t, std::uint32_t>;
  constexpr std::size_t kBlock = 2048;
  std::vector<std::vector<Entry>> block_entries(geometry::block_count(slots, kBlock));
  geometry::parallel_for(slots, [&](std::size_t begin, std::size_t end) {
  std::vector<Entry>& entries = block_entries[begin / kBlock];
  entries.reserve((end - begin) * 6);
  for (std::size_t s = begin; s < end; ++s) {
    const Triangle& t = triangles[s];
    const Eigen::Vector3d a(t.a[0], t.a[1], t.a[2]);
    const Eigen::Vector3d corner[3] = {a, a + Eigen::Vector3d(t.ab[0], t.ab[1], t.ab[2]),
                                       a + Eigen::Vector3d(t.ac[0], t.ac[1], t.ac[2])};
    const Eigen::Vector3d edge[3] = {corner[1] - corner[0], corner[2] - corner[1], corner[0] - corner[2]};
    Eigen::Vector3d axes[10];
    axes[0] = face_normal[s];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) axes[1 + 3 * i + j] = Eigen::Vector3d::Unit(i).cross(edge[j]);
    std::uint64_t from[3], to[3];
    for (int k = 0; k < 3; ++k) {
      from[k] = static_cast<std::uint64_t>(std::floor((boxes[s][static_cast<std::size_t>(k)] - margin - origin[k]) / cell));
      to[k] = static_cast<std::uint64_t>(std::floor((boxes[s][static_cast<std::size_t>(k) + 3] + margin - origin[k]) / cell));
    }
    const bool single = from[0] == to[0] && from[1] == to[1] && from[2] == to[2];
    for (std::uint64_t z = from[2]; z <= to[2]; ++z)
      for (std::uint64_t y = from[1]; y <= to[1]; ++y)
        for (std::uint64_t x = from[0]; x <= to[0]; ++x) {
          bool touches = true;
          if (!single) {  // within one cell's range the box test alone decides
            const Eigen::Vector3d centre(origin[0] + (double(x) + 0.5) * cell, origin[1] + (double(y) + 0.5) * cell,
                                         origin[2] + (double(z) + 0.5) * cell);
            const Eigen::Vector3d v[3] = {corner[0] - centre, corner[1] - centre, corner[2] - centre};
            for (const Eigen::Vector3d& axis : axes) {
              const double reach = half * axis.cwiseAbs().sum();
              const double p0 = axis.dot(v[0]), p1 = axis.dot(v[1]), p2 = axis.dot(v[2]);
              if (std::min({p0, p1, p2}) > reach || std::max({p0, p1, p2}) < -reach) {
                touches = false;
                break;
              }
            }
          }
          if (touches) entries.emplace_back(cell_key(x, y, z), static_cast<std::uint32_t>(s));
        }
  }
  }, kBlock);
  std::size_t total = 0;
  for (const auto& b : block_entries) total += b.size();
  std::vector<Entry> entries;
  entries.reserve(total);
  for (auto& b : block_entries) {
    entries.insert(entries.end(), b.begin(), b.end());
    std::vector<Entry>().swap(b);
  }
  if (entries.size() >= kNone) return;

  // Hash table of the occupied cells: count per cell, then offsets, then the slot lists.
  std::size_t capacity = 16;
  while (capacity < entries.size() / 2 + 16) capacity *= 2;  // at most ~entries/2 cells... grown below if needed
  auto rebuild_table = [&](std::size_t size) {
    table.assign(size, Cell{});
    table_mask = size - 1;
  };
  rebuild_table(capacity);
  std::size_t occupied = 0;
  std::vector<std::uint32_t> cell_of_entry(entries.size());
  for (std::size_t e = 0; e < entries.size(); ++e) {
    const std::uint64_t key = entries[e].first;
    std::uint64_t i = hash_key(key) & table_mask;
    while (table[i].key != key && table[i].key != kEmptyKey) i = (i + 1) & table_mask;
    if (table[i].key == kEmptyKey) {
      table[i].key = key;
      ++occupied;
      if (2 * occupied > table.size()) {
        // Too full for short probes: start over with a larger table.
        capacity *= 2;
        rebuild_table(capacity);
        occupied = 0;
        e = static_cast<std::size_t>(-1);
        for (auto& c : cell_of_entry) c = 0;
        continue;
      }
    }
    ++table[i].count;
    cell_of_entry[e] = static_cast<std::uint32_t>(i);
  }
  std::uint32_t offset = 0;
  for (Cell& c : table) {
    c.first = offset;
    offset += c.count;
    c.count = 0;
  }
  cell_slots.resize(entries.size());
  for (std::size_t e = 0; e < entries.size(); ++e) {
    Cell& c = table[cell_of_entry[e]];
    cell_slots[c.first + c.count++] = entries[e].second;
  }
}

MeshSurface::MeshSurface(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  validate(mesh, "MeshSurface: mesh");
  require(!mesh.triangles.empty(), "MeshSurface: the mesh has no triangles");
  Impl& m = *impl_;

  // Triangles of non-zero area only: a zero-area one has no normal and adds nothing to the surface.
  std::vector<std::uint32_t> kept;
  std::vector<Eigen::Vector3d> normal_of;  // by kept position
  kept.reserve(mesh.triangles.size());
  normal_of.reserve(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const TriangleIndices& tri = mesh.triangles[t];
    const Eigen::Vector3d a = geometry::to_eigen(mesh.vertices[tri[0]]);
    const Eigen::Vector3d n =
        (geometry::to_eigen(mesh.vertices[tri[1]]) - a).cross(geometry::to_eigen(mesh.vertices[tri[2]]) - a);
    const double length = n.norm();
    if (!(length > 0)) continue;
    kept.push_back(static_cast<std::uint32_t>(t));
    normal_of.push_back(n / length);
  }
  require(!kept.empty(), "MeshSurface: all " + std::to_string(mesh.triangles.size()) +
                             " triangles of the mesh have zero area");
  require(kept.size() < kNone, "MeshSurface: too many triangles");

  // BVH over the kept triangles; slots are the leaf order.
  std::vector<Box> boxes(kept.size());
  std::vector<Eigen::Vector3f> centroids(kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const TriangleIndices& tri = mesh.triangles[kept[i]];
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (std::uint32_t v : tri) {
      const Eigen::Vector3f p = geometry::to_eigenf(mesh.vertices[v]);
      boxes[i].grow(p);
      sum += p;
    }
    centroids[i] = sum / 3.0f;
  }
  std::vector<std::uint32_t> order(kept.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<std::uint32_t>(i);
  {
    std::vector<Node> binary;
    BvhBuilder(std::move(boxes), std::move(centroids)).build(order, binary);
    m.build_wide_nodes(binary);
  }

  const std::size_t slots = order.size();
  m.triangles.resize(slots);
  m.mesh_index.resize(slots);
  m.face_normal.resize(slots);
  m.corners.resize(slots);
  for (std::size_t s = 0; s < slots; ++s) {
    const std::uint32_t t = kept[order[s]];
    const TriangleIndices& tri = mesh.triangles[t];
    const Eigen::Vector3d a = geometry::to_eigen(mesh.vertices[tri[0]]);
    const Eigen::Vector3d ab = geometry::to_eigen(mesh.vertices[tri[1]]) - a;
    const Eigen::Vector3d ac = geometry::to_eigen(mesh.vertices[tri[2]]) - a;
    Triangle& out = m.triangles[s];
    for (int k = 0; k < 3; ++k) {
      out.a[k] = a[k];
      out.ab[k] = ab[k];
      out.ac[k] = ac[k];
    }
    m.mesh_index[s] = t;
    m.face_normal[s] = normal_of[order[s]];
    m.corners[s] = {tri[0], tri[1], tri[2]};
  }

  // Edges: every (lower, higher) vertex pair once, found by sorting the 3 half-edges of each triangle.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> half_edges;  // (vertex pair, slot * 4 + corner)
  half_edges.reserve(3 * slots);
  for (std::size_t s = 0; s < slots; ++s)
    for (std::uint32_t k = 0; k < 3; ++k) {
      const std::uint32_t u = m.corners[s][k], v = m.corners[s][(k + 1) % 3];
      half_edges.emplace_back(u < v ? std::uint64_t(u) << 32 | v : std::uint64_t(v) << 32 | u,
                              static_cast<std::uint32_t>(s) << 2 | k);
    }
  std::sort(half_edges.begin(), half_edges.end());
  m.edges.resize(slots);
  for (std::size_t i = 0; i < half_edges.size();) {
    std::size_t j = i;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    const auto id = static_cast<std::uint32_t>(m.edge_normal.size());
    for (; j < half_edges.size() && half_edges[j].first == half_edges[i].first; ++j) {
      const std::size_t s = half_edges[j].second >> 2;
      m.edges[s][half_edges[j].second & 3u] = id;
      // Each adjacent face subtends an angle of pi at an edge point: equal weights.
      sum += m.face_normal[s];
    }
    m.edge_normal.push_back(normalized_or(sum, m.face_normal[half_edges[i].second >> 2]));
    i = j;
  }

  // Vertices: each face normal weighted by the face's angle at that corner.
  std::vector<Eigen::Vector3d> vertex_sum(mesh.vertices.size(), Eigen::Vector3d::Zero());
  std::vector<std::uint32_t> any_slot(mesh.vertices.size(), kNone);
  for (std::size_t s = 0; s < slots; ++s)
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t v = m.corners[s][k];
      const Eigen::Vector3d p = geometry::to_eigen(mesh.vertices[v]);
      const Eigen::Vector3d u = geometry::to_eigen(mesh.vertices[m.corners[s][(k + 1) % 3]]) - p;
      const Eigen::Vector3d w = geometry::to_eigen(mesh.vertices[m.corners[s][(k + 2) % 3]]) - p;
      const double angle = std::atan2(u.cross(w).norm(), u.dot(w));
      vertex_sum[v] += angle * m.face_normal[s];
      if (any_slot[v] == kNone) any_slot[v] = static_cast<std::uint32_t>(s);
    }
  m.vertex_normal.resize(mesh.vertices.size(), Eigen::Vector3d::UnitZ());
  for (std::size_t v = 0; v < vertex_sum.size(); ++v)
    if (any_slot[v] != kNone) m.vertex_normal[v] = normalized_or(vertex_sum[v], m.face_normal[any_slot[v]]);

  double area = 0;
  for (std::size_t s = 0; s < slots; ++s) {
    const Triangle& t = m.triangles[s];
    area += 0.5 * Eigen::Vector3d(t.ab[0], t.ab[1], t.ab[2]).cross(Eigen::Vector3d(t.ac[0], t.ac[1], t.ac[2])).norm();
  }
  m.build_grid(area);
}

MeshSurface::~MeshSurface() = default;
MeshSurface::MeshSurface(MeshSurface&&) noexcept = default;
MeshSurface& MeshSurface::operator=(MeshSurface&&) noexcept = default;

geometry::SurfacePoint MeshSurface::closest(const Point3f& query) const { return impl_->closest(query, kNone).surface; }

MeshHit MeshSurface::closest_hit(const Point3f& query) const { return impl_->closest(query, kNone); }

std::optional<MeshHit> MeshSurface::closest_within(const Point3f& query, double max_distance_mm) const {
  require(max_distance_mm >= 0, "MeshSurface::closest_within: max_distance_mm must be >= 0, got " +
                                    std::to_string(max_distance_mm) + " mm");
  const double p[3] = {query.x, query.y, query.z};
  Impl::Best best;
  // Just above the bound, so a triangle exactly at max_distance_mm counts as within it.
  const double bound = std::nextafter(max_distance_mm * max_distance_mm, std::numeric_limits<double>::infinity());
  if (!impl_->settle_in_grid(p, best) || best.squared_distance > bound) {
    if (best.squared_distance > bound) best = Impl::Best{};
    best.squared_distance = std::min(best.squared_distance, bound);
    impl_->search(p, best);
  }
  if (best.slot == kNone) return std::nullopt;
  return impl_->hit(query, best);
}

std::vector<MeshHit> MeshSurface::closest_hits(const std::vector<Point3f>& queries) const {
  std::vector<MeshHit> hits(queries.size());
  geometry::parallel_for(queries.size(), [&](std::size_t begin, std::size_t end) {
    std::uint32_t hint = kNone;  // the previous query's triangle: scan neighbours are surface neighbours
    for (std::size_t i = begin; i < end; ++i) hits[i] = impl_->closest(queries[i], hint, &hint);
  });
  return hits;
}

std::vector<geometry::SurfacePoint> MeshSurface::closest_all(const std::vector<Point3f>& queries) const {
  std::vector<geometry::SurfacePoint> out(queries.size());
  geometry::parallel_for(queries.size(), [&](std::size_t begin, std::size_t end) {
    std::uint32_t hint = kNone;
    for (std::size_t i = begin; i < end; ++i) out[i] = impl_->closest(queries[i], hint, &hint).surface;
  });
  return out;
}

std::size_t MeshSurface::triangle_count() const { return impl_->triangles.size(); }

}  // namespace deflash::mesh
