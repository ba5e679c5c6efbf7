// Mixed precision for the learners' convolutions: an RAII scope that runs libtorch's CPU (and
// CUDA) autocast in bfloat16, so convs, transposed convs and the linear projection of the conv
// features compute in bf16 while everything outside the scope (LayerNorms, heads, losses,
// targets, optimiser state) stays fp32.
#pragma once

#include <torch/torch.h>

#include "agents/precision.h"

namespace eh::agents {

/// While alive, and only when constructed with Precision::kBf16, the autocast-eligible ops
/// (convolutions, transposed convolutions, matmuls) on CPU and CUDA tensors run in bfloat16.
/// Restores the previous autocast state on exit and, when the outermost scope closes, drops
/// autocast's cache of cast weights, so a weight the optimiser changed in place is cast again.
class ConvAutocast {
 public:
  /// Enters bf16 autocast when `precision` is kBf16; does nothing for kFp32.
  explicit ConvAutocast(Precision precision);
  ~ConvAutocast();
  ConvAutocast(const ConvAutocast&) = delete;
  ConvAutocast& operator=(const ConvAutocast&) = delete;

 private:
  bool active_;
  bool prev_cpu_ = false, prev_gpu_ = false;
  at::ScalarType prev_cpu_dtype_ = at::kBFloat16, prev_gpu_dtype_ = at::kHalf;
};

/// `x` under ConvAutocast(precision) through `net`, cast back to fp32: the one way the learners
/// run a conv stack (or the projection of its features), so its output meets the fp32 layers
/// after it whatever the precision. In bf16 a 4-D input goes in channels-last: oneDNN's bf16
/// kernels work in that layout, and an NCHW input is reordered at every layer (measured: 4 convs
/// of 32 filters on 256 9×84×84 frames, forward and backward, one thread, 0.28 s NCHW against
/// 0.25 s channels-last; fp32 0.59 s). The values are the same in either layout.
template <class Net>
torch::Tensor RunInPrecision(Net& net, const torch::Tensor& x, Precision precision) {
  if (precision == Precision::kFp32) return net->forward(x);
  torch::Tensor out;
  {
    ConvAutocast scope(precision);
    out = net->forward(x.dim() == 4 ? x.contiguous(torch::MemoryFormat::ChannelsLast) : x);
  }
  return out.to(torch::kFloat);
}

}  // namespace eh::agents
