#include "agents/learners/common/torch_state.h"

#include <ATen/CPUGeneratorImpl.h>

#include <mutex>
#include <sstream>

namespace eh::agents {
namespace {

// Keys inside the archive: one sub-archive per kind keeps a module named like an optimiser apart.
constexpr const char* kGlobalGenerator = "global_cpu_generator";

at::Generator GlobalGenerator() { return at::detail::getDefaultCPUGenerator(); }

}  // namespace

std::string SaveTorchParts(const TorchParts& parts) {
  torch::serialize::OutputArchive root;
  torch::serialize::OutputArchive modules, optimisers, tensors, generators, counters;
  for (const auto& [name, m] : parts.modules) {
    if (m == nullptr) continue;
    torch::serialize::OutputArchive a;
    m->save(a);
    modules.write(name, a);
  }
  for (const auto& [name, o] : parts.optimisers) {
    if (o == nullptr) continue;
    torch::serialize::OutputArchive a;
    o->save(a);
    optimisers.write(name, a);
  }
  for (const auto& [name, t] : parts.tensors) {
    if (t == nullptr || !t->defined()) continue;
    tensors.write(name, t->detach());
  }
  for (const auto& [name, g] : parts.generators) {
    std::lock_guard<std::mutex> lock(g->mutex());
    generators.write(name, g->get_state());
  }
  {
    at::Generator global = GlobalGenerator();
    std::lock_guard<std::mutex> lock(global.mutex());
    generators.write(kGlobalGenerator, global.get_state());
  }
  for (const auto& [name, c] : parts.counters) counters.write(name, c10::IValue(*c));
  root.write("modules", modules);
  root.write("optimisers", optimisers);
  root.write("tensors", tensors);
  root.write("generators", generators);
  root.write("counters", counters);
  std::ostringstream out;
  root.save_to(out);
  return std::move(out).str();
}

void LoadTorchParts(const std::string& bytes, const TorchParts& parts) {
  std::istringstream in(bytes);
  torch::serialize::InputArchive root;
  root.load_from(in);
  torch::serialize::InputArchive modules, optimisers, tensors, generators, counters;
  root.read("modules", modules);
  root.read("optimisers", optimisers);
  root.read("tensors", tensors);
  root.read("generators", generators);
  root.read("counters", counters);
  for (const auto& [name, m] : parts.modules) {
    if (m == nullptr) continue;
    torch::serialize::InputArchive a;
    modules.read(name, a);
    m->load(a);
  }
  for (const auto& [name, o] : parts.optimisers) {
    if (o == nullptr) continue;
    torch::serialize::InputArchive a;
    optimisers.read(name, a);
    o->load(a);
  }
  for (const auto& [name, t] : parts.tensors) {
    if (t == nullptr || !t->defined()) continue;
    torch::Tensor saved;
    tensors.read(name, saved);
    torch::NoGradGuard no_grad;
    TORCH_CHECK(saved.sizes() == t->sizes(), "checkpoint tensor ", name, " has another shape");
    t->copy_(saved);
  }
  for (const auto& [name, g] : parts.generators) {
    torch::Tensor state;
    generators.read(name, state);
    std::lock_guard<std::mutex> lock(g->mutex());
    g->set_state(state);
  }
  {
    torch::Tensor state;
    generators.read(kGlobalGenerator, state);
    at::Generator global = GlobalGenerator();
    std::lock_guard<std::mutex> lock(global.mutex());
    global.set_state(state);
  }
  for (const auto& [name, c] : parts.counters) {
    c10::IValue v;
    counters.read(name, v);
    *c = v.toInt();
  }
}

}  // namespace eh::agents
