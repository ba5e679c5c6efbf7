#include "agents/learners/common/autocast.h"

#include <ATen/autocast_mode.h>

namespace eh::agents {

ConvAutocast::ConvAutocast(Precision precision) : active_(precision == Precision::kBf16) {
  if (!active_) return;
  prev_cpu_ = at::autocast::is_cpu_enabled();
  prev_gpu_ = at::autocast::is_enabled();
  prev_cpu_dtype_ = at::autocast::get_autocast_cpu_dtype();
  prev_gpu_dtype_ = at::autocast::get_autocast_gpu_dtype();
  at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
  at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
  at::autocast::set_cpu_enabled(true);
  at::autocast::set_enabled(true);
  at::autocast::increment_nesting();
}

ConvAutocast::~ConvAutocast() {
  if (!active_) return;
  // The cache keeps bf16 copies of leaf weights for the scope's lifetime; the optimiser updates
  // the fp32 weights in place between scopes, so the copies must not outlive the outermost one.
  if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
  at::autocast::set_cpu_enabled(prev_cpu_);
  at::autocast::set_enabled(prev_gpu_);
  at::autocast::set_autocast_cpu_dtype(prev_cpu_dtype_);
  at::autocast::set_autocast_gpu_dtype(prev_gpu_dtype_);
}

}  // namespace eh::agents
