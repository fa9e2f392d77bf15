#include "libfit/interp/path_error.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>

namespace libfit::interp {

double PathDistance(const std::vector<SegmentGeometry>& geometry, double x, double y, double* signed_mm,
                    const std::vector<bool>* mask) noexcept {
  double best = -1.0, best_signed = 0.0;
  for (std::size_t i = 0; i < geometry.size(); ++i) {
    const auto& g = geometry[i];
    if (g.type == SegmentType::kPtp) continue;
    if (mask && (i >= mask->size() || !(*mask)[i])) continue;
    const double d = g.SignedDistance(x, y);
    if (best < 0.0 || std::fabs(d) < best) {
      best = std::fabs(d);
      best_signed = d;
    }
  }
  if (signed_mm) *signed_mm = best_signed;
  return best;
}

void PathErrorStats::Add(double e) noexcept {
  if (samples == 0) {
    min_signed_mm = max_signed_mm = e;
  } else {
    min_signed_mm = std::fmin(min_signed_mm, e);
    max_signed_mm = std::fmax(max_signed_mm, e);
  }
  max_abs_mm = std::fmax(max_abs_mm, std::fabs(e));
  sum_sq += e * e;
  ++samples;
}

double PathErrorStats::Rms() const noexcept { return samples ? std::sqrt(sum_sq / samples) : 0.0; }

namespace {
// Everything SignedDistance reads, as bits: equal keys give equal distances.
using GeometryKey = std::array<std::uint64_t, 11>;
GeometryKey KeyOf(const SegmentGeometry& g) {
  const double v[11] = {static_cast<double>(g.type), g.p0.x_mm, g.p0.y_mm, g.p1.x_mm, g.p1.y_mm, g.cx, g.cy,
                        g.radius_mm, g.a0_rad, g.dir, g.type == SegmentType::kCp ? g.length : 0.0};
  GeometryKey k;
  std::memcpy(k.data(), v, sizeof v);
  return k;
}
constexpr int kLeafSize = 4;
}  // namespace

double PathIndex::BoxDistance(const Box& b, double x, double y) noexcept {
  const double dx = std::max({b.x0 - x, 0.0, x - b.x1}), dy = std::max({b.y0 - y, 0.0, y - b.y1});
  return std::hypot(dx, dy);
}

PathIndex::PathIndex(const std::vector<SegmentGeometry>& geometry, const std::vector<bool>* mask) {
  unique_of_.assign(geometry.size(), -1);
  std::map<GeometryKey, int> seen;
  for (std::size_t i = 0; i < geometry.size(); ++i) {
    const auto& g = geometry[i];
    if (g.type == SegmentType::kPtp) continue;
    if (mask && (i >= mask->size() || !(*mask)[i])) continue;
    const auto [it, fresh] = seen.emplace(KeyOf(g), static_cast<int>(segments_.size()));
    unique_of_[i] = it->second;
    if (!fresh) continue;
    segments_.push_back(g);
    index_.push_back(static_cast<int>(i));
    Box b;
    if (g.type == SegmentType::kLp) {
      b = {std::min(g.p0.x_mm, g.p1.x_mm), std::min(g.p0.y_mm, g.p1.y_mm), std::max(g.p0.x_mm, g.p1.x_mm),
           std::max(g.p0.y_mm, g.p1.y_mm)};
    } else {  // the arc lies on its circle
      b = {g.cx - g.radius_mm, g.cy - g.radius_mm, g.cx + g.radius_mm, g.cy + g.radius_mm};
    }
    boxes_.push_back(b);
  }
  order_.resize(segments_.size());
  for (std::size_t k = 0; k < order_.size(); ++k) order_[k] = static_cast<int>(k);
  if (segments_.empty()) return;
  // Median split on the longer side of the centres' extent, iteratively.
  struct Todo {
    int node, first, count;
  };
  std::vector<Todo> todo;
  nodes_.emplace_back();
  todo.push_back({0, 0, static_cast<int>(order_.size())});
  while (!todo.empty()) {
    const Todo t = todo.back();
    todo.pop_back();
    Box box{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
            -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    double cx0 = box.x0, cy0 = box.y0, cx1 = box.x1, cy1 = box.y1;
    for (int k = t.first; k < t.first + t.count; ++k) {
      const Box& b = boxes_[static_cast<std::size_t>(order_[static_cast<std::size_t>(k)])];
      box = {std::min(box.x0, b.x0), std::min(box.y0, b.y0), std::max(box.x1, b.x1), std::max(box.y1, b.y1)};
      const double mx = 0.5 * (b.x0 + b.x1), my = 0.5 * (b.y0 + b.y1);
      cx0 = std::min(cx0, mx), cx1 = std::max(cx1, mx), cy0 = std::min(cy0, my), cy1 = std::max(cy1, my);
    }
    nodes_[static_cast<std::size_t>(t.node)].box = box;
    if (t.count <= kLeafSize) {
      nodes_[static_cast<std::size_t>(t.node)].first = t.first;
      nodes_[static_cast<std::size_t>(t.node)].count = t.count;
      continue;
    }
    const bool by_x = cx1 - cx0 >= cy1 - cy0;
    auto centre = [&](int s) {
      const Box& b = boxes_[static_cast<std::size_t>(s)];
      return by_x ? b.x0 + b.x1 : b.y0 + b.y1;
    };
    const int half = t.count / 2;
    std::nth_element(order_.begin() + t.first, order_.begin() + t.first + half, order_.begin() + t.first + t.count,
                     [&](int a, int b) { return centre(a) < centre(b); });
    const int l = static_cast<int>(nodes_.size()), r = l + 1;
    nodes_.emplace_back();
    nodes_.emplace_back();
    nodes_[static_cast<std::size_t>(t.node)].left = l;
    nodes_[static_cast<std::size_t>(t.node)].right = r;
    todo.push_back({l, t.first, half});
    todo.push_back({r, t.first + half, t.count - half});
  }
}

double PathIndex::Distance(double x, double y, double* signed_mm, int hint_a, int hint_b) const noexcept {
  if (!std::isfinite(x) || !std::isfinite(y)) {  // as PathDistance: the first segment's (non-finite) value
    const double d = segments_.empty() ? 0.0 : segments_.front().SignedDistance(x, y);
    if (signed_mm) *signed_mm = d;
    return segments_.empty() ? -1.0 : std::fabs(d);
  }
  double best = std::numeric_limits<double>::infinity(), best_signed = 0.0;
  int best_index = std::numeric_limits<int>::max();
  auto consider = [&](int u) {
    const double d = segments_[static_cast<std::size_t>(u)].SignedDistance(x, y);
    const double a = std::fabs(d);
    const int i = index_[static_cast<std::size_t>(u)];
    if (a < best || (a == best && i < best_index)) best = a, best_signed = d, best_index = i;
  };
  for (const int h : {hint_a, hint_b})
    if (h >= 0 && static_cast<std::size_t>(h) < unique_of_.size() && unique_of_[static_cast<std::size_t>(h)] >= 0)
      consider(unique_of_[static_cast<std::size_t>(h)]);
  if (!nodes_.empty()) {
    // A box farther than the best distance cannot hold a nearer segment; the
    // margin keeps the rounding of the two computations from pruning a tie.
    auto prune = [&](const Node& n) { return BoxDistance(n.box, x, y) > best * (1.0 + 1e-12) + 1e-9; };
    int stack[128];  // median splits: depth <= log2(segments) + 1, one pending sibling a level
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[static_cast<std::size_t>(stack[--top])];
      if (prune(n)) continue;
      if (n.count > 0) {
        for (int k = n.first; k < n.first + n.count; ++k) consider(order_[static_cast<std::size_t>(k)]);
        continue;
      }
      const Node& l = nodes_[static_cast<std::size_t>(n.left)];
      const Node& r = nodes_[static_cast<std::size_t>(n.right)];
      const bool left_first = BoxDistance(l.box, x, y) <= BoxDistance(r.box, x, y);
      stack[top++] = left_first ? n.right : n.left;
      stack[top++] = left_first ? n.left : n.right;
    }
  }
  if (signed_mm) *signed_mm = best_index == std::numeric_limits<int>::max() ? 0.0 : best_signed;
  return best_index == std::numeric_limits<int>::max() ? -1.0 : best;
}

}  // namespace libfit::interp
