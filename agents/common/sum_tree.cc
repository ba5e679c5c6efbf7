#include "agents/common/sum_tree.h"

namespace eh::agents {

SumTree::SumTree(int64_t capacity) : capacity_(capacity < 1 ? 1 : capacity), leaves_(1) {
  // A power-of-two leaf count keeps the tree complete, so Find can descend by halves.
  while (leaves_ < capacity_) leaves_ *= 2;
  nodes_.assign(static_cast<size_t>(2 * leaves_), 0.0);
}

void SumTree::Set(int64_t i, double priority) {
  auto k = static_cast<size_t>(leaves_ + i);
  nodes_[k] = priority < 0 ? 0.0 : priority;
  for (k /= 2; k >= 1; k /= 2) nodes_[k] = nodes_[2 * k] + nodes_[2 * k + 1];
}

int64_t SumTree::Find(double mass) const {
  size_t k = 1;
  const auto leaves = static_cast<size_t>(leaves_);
  while (k < leaves) {
    const double left = nodes_[2 * k];
    // Rounding can leave `mass` a hair above a subtree's sum; an empty right subtree is never
    // taken, so a zero-priority leaf is never returned.
    if (mass < left || nodes_[2 * k + 1] <= 0.0) {
      k = 2 * k;
    } else {
      mass -= left;
      k = 2 * k + 1;
    }
  }
  return static_cast<int64_t>(k - leaves);
}

bool SumTree::SetNodes(const std::vector<double>& nodes) {
  if (nodes.size() != nodes_.size()) return false;
  nodes_ = nodes;
  return true;
}

}  // namespace eh::agents
