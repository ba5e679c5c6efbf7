// Times one update of a libtorch DER-family learner (`der`, `baseline-discrete`, `otr`, `drq`,
// `curl-discrete`, `spr-discrete`, `spr-no-aug-discrete`) at
// the Atari-100k sizes: batch 32, 9×84×84 pixels, each flavour's networks and defaults as its
// agent builds them, so the flavours' update costs compare in one table (docs/agents.md).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include "agents/der/der_flavours.h"
#include "agents/learners/der/der_learner.h"
#include "bench_common.h"

namespace {

int Usage() {
  fmt::print(stderr,
             "usage: bench_der_update [--flavour NAME] [--threads N] [--batch N] [--updates N] "
             "[--warmup N] [--actions N] [--precision fp32|bf16]\n  NAME: {}\n",
             fmt::join(eh::agents::kDerFlavourNames.Names(), ", "));
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  const char* malloc_setting = eh::bench::TuneAllocatorAsEvalharness();
  eh::bench::UpdateFlags flags;
  flags.flavour = "der";
  flags.batch = 32;
  flags.updates = 20;
  flags.warmup = 3;
  int actions = 4;
  const bool parsed_flags =
      eh::bench::ParseUpdateFlags("bench_der_update", argc, argv, "--updates", &flags,
                                  [&](const std::string& k, const std::string& v) {
                                    if (k != "--actions") return false;
                                    actions = std::atoi(v.c_str());
                                    return true;
                                  });
  if (!parsed_flags || actions < 2) return Usage();
  const auto parsed =
      eh::bench::ParseFlavour("bench_der_update", eh::agents::kDerFlavourNames, flags);
  if (!parsed) return Usage();
  const auto& [flavour, threads, batch, updates, warmup, precision] = flags;
  try {
    torch::set_num_threads(threads);
    namespace der = eh::agents::der;
    der::Shapes shapes;
    shapes.num_actions = actions;
    der::Hyper h = der::HyperFor(*parsed);
    h.precision = precision;
    const auto loss = der::InfoOf(*parsed).encoder_loss;
    const bool heads = loss == der::EncoderLoss::kHeads;
    der::Learner learner(shapes, *parsed, h, torch::kCPU, 0);
    der::Batch b;
    b.obs = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
    b.next_obs = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
    b.action = torch::randint(0, actions, {batch}, torch::kLong);
    b.reward = torch::rand({batch});
    b.discount = torch::full({batch}, 0.9);
    b.weight = torch::ones({batch});
    if (eh::agents::der::UsesSpr(*parsed)) {
      // SPR's K observations after each sample, their actions, all in the episode.
      b.seq_obs = torch::randint(0, 256, {h.jumps, batch, 9, 84, 84}, torch::kUInt8);
      b.seq_action = torch::randint(0, actions, {h.jumps, batch}, torch::kLong);
      b.seq_mask = torch::ones({h.jumps, batch});
    }
    if (loss == der::EncoderLoss::kContrastive) {
      b.view_q = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
      b.view_k = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
    }
    if (heads) {
      b.next1_obs = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
      b.reward1 = torch::rand({batch});
    }
    const auto t = eh::bench::TimeCalls(warmup, updates, [&] { learner.Update(b); });
    // Per agent step, a flavour pays its updates_per_step updates.
    fmt::print(
        "{{\"flavour\": \"{}\", \"threads\": {}, \"batch\": {}, \"precision\": \"{}\", "
        "\"median_ms\": {:.2f}, "
        "\"median_cpu_ms\": {:.2f}, \"updates_per_step\": {}, \"cpu_ms_per_agent_step\": {:.2f}, "
        "\"updates\": {}, \"malloc\": \"{}\"}}\n",
        flavour, threads, batch, eh::agents::kPrecisionNames.ToString(precision), t.median_ms,
        t.median_cpu_ms, h.updates_per_step, t.median_cpu_ms * h.updates_per_step, updates,
        malloc_setting);
  } catch (const c10::Error& e) {
    fmt::print(stderr, "bench_der_update: libtorch: {}\n", e.what_without_backtrace());
    return 1;
  }
  return 0;
}
