// A learner's libtorch state as bytes for a checkpoint: named modules (parameters and buffers),
// optimisers (their moments and step counts), loose tensors, generators and counters, in one
// torch archive; torch's global CPU generator rides along. Said once for the sac and der families.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace eh::agents {

/// The parts of a learner a checkpoint holds, each under a name unique within its kind. Pointers
/// stay owned by the learner; null modules and optimisers and undefined tensors are left out
/// (the learner's variant decides which exist, and the loading learner has the same variant).
struct TorchParts {
  std::vector<std::pair<std::string, torch::nn::Module*>> modules;
  std::vector<std::pair<std::string, torch::optim::Optimizer*>> optimisers;
  std::vector<std::pair<std::string, torch::Tensor*>> tensors;
  std::vector<std::pair<std::string, at::Generator*>> generators;
  std::vector<std::pair<std::string, int64_t*>> counters;
};

/// `parts` serialised into one torch archive. Throws c10::Error as libtorch does.
std::string SaveTorchParts(const TorchParts& parts);

/// Loads SaveTorchParts' bytes into the same parts of a learner built with the same shapes,
/// variant and hyperparameters: tensors keep their identity (the optimisers still hold them)
/// and take the saved values. Throws c10::Error on any mismatch (a missing key, another shape).
void LoadTorchParts(const std::string& bytes, const TorchParts& parts);

}  // namespace eh::agents
