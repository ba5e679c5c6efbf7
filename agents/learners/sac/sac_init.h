// The weight initialisations and parameter blending the SAC family's networks and learner share
// (sac_networks.cc). Internal to the SAC learner's files.
#pragma once

#include <torch/torch.h>

namespace eh::agents::sac {

/// Orthogonal weights and zero biases for a linear layer `m` (SAC-AE's initialisation).
void InitLinear(torch::nn::Module& m);

/// Delta-orthogonal weights for a conv or transposed conv `m` (CURL's and SAC-AE's weight_init).
void InitConvDeltaOrthogonal(torch::nn::Module& m);

/// The whole kernel of a conv `m` orthogonal with ReLU's gain, biases zero (DrQ's weight_init).
void InitConvOrthogonal(torch::nn::Module& m);

/// Copies (tau = 1) or blends `from`'s parameters into `to`'s, matched by registration order.
void Blend(torch::nn::Module& to, const torch::nn::Module& from, double tau);

}  // namespace eh::agents::sac
