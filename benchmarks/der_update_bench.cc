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
  std::string flavour = "der";
  int threads = 1, batch = 32, updates = 20, warmup = 3, actions = 4;
  auto precision = eh::agents::Precision::kFp32;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const int v = std::atoi(argv[i + 1]);
    if (k == "--flavour") {
      flavour = argv[i + 1];
    } else if (k == "--threads") {
      threads = v;
    } else if (k == "--batch") {
      batch = v;
    } else if (k == "--updates") {
      updates = v;
    } else if (k == "--warmup") {
      warmup = v;
    } else if (k == "--actions") {
      actions = v;
    } else if (k == "--precision") {
      if (!eh::bench::ParsePrecision("bench_der_update", argv[i + 1], &precision)) return Usage();
    } else {
      return Usage();
    }
  }
  const auto parsed = eh::agents::kDerFlavourNames.Parse(flavour);
  if (!parsed) {
    fmt::print(stderr, "bench_der_update: {}\n", parsed.error().message);
    return Usage();
  }
  if ((argc - 1) % 2 != 0 || threads < 1 || batch < 1 || updates < 1 || actions < 2) {
    return Usage();
  }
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
