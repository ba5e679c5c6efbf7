// A sum tree over non-negative priorities: O(log n) updates and proportional sampling, the data
// structure of prioritised experience replay (Schaul et al. 2016). No torch dependency.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace eh::agents {

/// Leaves 0..capacity-1 hold priorities; inner nodes hold the sums of their children.
class SumTree {
 public:
  /// A tree of `capacity` leaves, all zero (capacity >= 1).
  explicit SumTree(int64_t capacity);

  /// Sets leaf `i` to `priority` (>= 0) and recomputes its ancestors from their children, so
  /// sums never drift however many updates there are.
  void Set(int64_t i, double priority);

  /// The priority of leaf `i`.
  double Get(int64_t i) const { return nodes_[static_cast<size_t>(leaves_ + i)]; }

  /// The sum of all priorities.
  double Total() const { return nodes_[1]; }

  /// The leaf whose prefix-sum interval [sum of leaves before it, that + its priority) holds
  /// `mass`, for 0 <= mass < Total(); a uniform `mass` picks leaf i with probability p_i / Total.
  /// Never returns a zero-priority leaf while Total() > 0.
  int64_t Find(double mass) const;

  /// Number of leaves.
  int64_t capacity() const { return capacity_; }

  /// Every node, root to leaves (for checkpoints: restoring the sums as they were keeps the
  /// floating-point rounding of the sums, so sampling continues bit for bit).
  const std::vector<double>& nodes() const { return nodes_; }

  /// Replaces every node with `nodes` (a nodes() of a tree of the same capacity); false if the
  /// size differs.
  bool SetNodes(const std::vector<double>& nodes);

 private:
  int64_t capacity_;
  int64_t leaves_;             ///< capacity rounded up to a power of two
  std::vector<double> nodes_;  ///< 1-based heap layout: node k has children 2k and 2k+1
};

}  // namespace eh::agents
