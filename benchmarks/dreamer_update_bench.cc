// Times one update of a world-model learner (`dreamer`, `tia`) at its reference's sizes: batch 50
// sequences of 50 64×64 RGB frames (2 500 frames through encoder and decoder), horizon 15 from
// every posterior state, the flavour's networks and defaults, so its cost sits beside the sac and
// der benches' (docs/agents.md).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include "agents/dreamer/dreamer_settings.h"
#include "agents/learners/dreamer/dreamer_learner.h"
#include "bench_common.h"

namespace {

int Usage() {
  fmt::print(stderr,
             "usage: bench_dreamer_update [--flavour NAME] [--threads N] [--batch N] "
             "[--length N] [--updates N] [--warmup N] [--precision fp32|bf16] [--config JSON]\n"
             "  NAME: {}\n",
             fmt::join(eh::agents::kDreamerFlavourNames.Names(), ", "));
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  const char* malloc_setting = eh::bench::TuneAllocatorAsEvalharness();
  namespace dreamer = eh::agents::dreamer;
  eh::bench::UpdateFlags flags;
  flags.flavour = "dreamer";
  flags.batch = 50;
  flags.updates = 3;
  flags.warmup = 1;
  int length = 50;
  std::string config = "{}";  // more settings, as --agent-config gives them
  const bool parsed_flags =
      eh::bench::ParseUpdateFlags("bench_dreamer_update", argc, argv, "--updates", &flags,
                                  [&](const std::string& k, const std::string& v) {
                                    if (k == "--length") {
                                      length = std::atoi(v.c_str());
                                    } else if (k == "--config") {
                                      config = v;
                                    } else {
                                      return false;
                                    }
                                    return true;
                                  });
  if (!parsed_flags || length < 2) return Usage();
  const auto parsed =
      eh::bench::ParseFlavour("bench_dreamer_update", eh::agents::kDreamerFlavourNames, flags);
  if (!parsed) return Usage();
  const auto& [flavour, threads, batch, updates, warmup, precision] = flags;
  try {
    torch::set_num_threads(threads);
    dreamer::Shapes shapes;
    shapes.action_dim = 1;  // cartpole's
    dreamer::Hyper h = dreamer::InfoOf(*parsed).defaults();
    h.precision = precision;
    h.batch_size = batch;
    h.batch_length = length;
    const auto extra = nlohmann::json::parse(config, nullptr, false);
    if (auto st = dreamer::ApplyConfig(extra, &h, *parsed); !st) {
      fmt::print(stderr, "bench_dreamer_update: --config: {}\n", st.error().message);
      return Usage();
    }
    dreamer::Learner learner(shapes, *parsed, h, torch::kCPU, 0);
    dreamer::Batch b;
    b.obs = torch::randint(0, 256, {length, batch, 3, 64, 64}, torch::kUInt8);
    b.action = torch::rand({length, batch, 1}) * 2 - 1;
    b.reward = torch::rand({length, batch});
    b.discount = torch::ones({length, batch});
    const auto t = eh::bench::TimeCalls(warmup, updates, [&] { learner.Update(b); });
    // Per environment step, a run pays train_steps updates every train_every steps.
    const double per_env_step =
        t.median_cpu_ms * h.train_steps / static_cast<double>(h.train_every);
    fmt::print(
        "{{\"flavour\": \"{}\", \"config\": {}, \"threads\": {}, \"batch\": {}, \"length\": {}, "
        "\"precision\": \"{}\", \"median_ms\": {:.1f}, \"median_cpu_ms\": {:.1f}, "
        "\"cpu_ms_per_env_step\": {:.1f}, \"parameters\": {}, \"updates\": {}, "
        "\"malloc\": \"{}\"}}\n",
        flavour, extra.dump(), threads, batch, length,
        eh::agents::kPrecisionNames.ToString(precision), t.median_ms, t.median_cpu_ms, per_env_step,
        learner.ParameterCount(), updates, malloc_setting);
  } catch (const c10::Error& e) {
    fmt::print(stderr, "bench_dreamer_update: libtorch: {}\n", e.what_without_backtrace());
    return 1;
  }
  return 0;
}
