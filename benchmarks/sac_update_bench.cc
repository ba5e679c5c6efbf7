// Times one update of a libtorch SAC-family learner (`sac`, `baseline`, its ablations, `curl`,
// `sac-ae`, `baseline-reconstruction`, `dbc`; paper sizes: batch 128, 9×84×84 pixels, 1024-wide
// MLPs, each flavour's pixel networks and defaults as its agent builds them) for the comparison
// with the same networks in PyTorch (benchmarks/compare_update_speed.py runs both in one go) and
// between flavours.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include "agents/learners/sac/sac_agent.h"
#include "agents/learners/sac/sac_learner.h"
#include "bench_common.h"

namespace {

int Usage() {
  fmt::print(stderr,
             "usage: bench_sac_update [--flavour NAME] [--threads N] [--batch N] [--pairs N] "
             "[--warmup N] [--action-dim N] [--precision fp32|bf16]\n  NAME: {}\n",
             fmt::join(eh::agents::kSacFlavourNames.Names(), ", "));
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  const char* malloc_setting = eh::bench::TuneAllocatorAsEvalharness();
  eh::bench::UpdateFlags flags;
  flags.flavour = "sac";
  flags.batch = 128;
  flags.updates = 10;
  flags.warmup = 2;
  int action_dim = 6;
  const bool parsed_flags =
      eh::bench::ParseUpdateFlags("bench_sac_update", argc, argv, "--pairs", &flags,
                                  [&](const std::string& k, const std::string& v) {
                                    if (k != "--action-dim") return false;
                                    action_dim = std::atoi(v.c_str());
                                    return true;
                                  });
  if (!parsed_flags) return Usage();
  const auto parsed =
      eh::bench::ParseFlavour("bench_sac_update", eh::agents::kSacFlavourNames, flags);
  if (!parsed) return Usage();
  const auto& [flavour, threads, batch, pairs, warmup, precision] = flags;
  try {
    torch::set_num_threads(threads);
    namespace sac = eh::agents::sac;
    sac::Shapes shapes;
    shapes.action_dim = action_dim;
    sac::Hyper h = sac::HyperFor(*parsed, "");
    h.precision = precision;
    const sac::Variant variant = sac::VariantFor(*parsed, true, h);
    sac::Learner learner(shapes, variant, h, torch::kCPU, 0);
    eh::agents::sac::Batch b;
    b.obs = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
    b.next_obs = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
    b.action = torch::rand({batch, action_dim}) * 2 - 1;
    b.reward = torch::rand({batch, 1});
    if (variant.horizon > 1) {
      // The rollout learners' K future steps, laid out as the agent hands them over.
      const int64_t k = variant.horizon;
      b.future_obs = torch::randint(0, 256, {k, batch, 9, 84, 84}, torch::kUInt8);
      b.future_action = torch::rand({k, batch, action_dim}) * 2 - 1;
      b.future_reward = torch::rand({k, batch, 1});
      b.next_obs = b.future_obs[0];
      b.action = b.future_action[0];
      b.reward = b.future_reward[0];
    }
    b.discount = torch::full({batch, 1}, 0.99);
    if (variant.relevant_only) {
      // A relevance mask per stacked frame, about a fifth of the pixels marked.
      b.next_mask = torch::rand({batch, 3, 84, 84}).lt(0.2).to(torch::kFloat);
    }
    if (variant.drq) {
      // DrQ's second views of s and s'.
      b.obs_aug = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
      b.next_obs_aug = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
    }
    if (variant.contrastive) b.obs_pos = torch::randint(0, 256, {batch, 9, 84, 84}, torch::kUInt8);
    // An update pair is one critic-only and one critic+actor+α+target step (both run every
    // other step), so a pair's half is the mean cost of one update.
    const auto t = eh::bench::TimeCalls(
        warmup, pairs,
        [&] {
          learner.Update(b);
          learner.Update(b);
        },
        2);
    fmt::print(
        "{{\"impl\": \"libtorch-cpp\", \"flavour\": \"{}\", \"threads\": {}, \"batch\": {}, "
        "\"precision\": \"{}\", \"median_ms\": {:.2f}, \"min_ms\": {:.2f}, \"median_cpu_ms\": "
        "{:.2f}, "
        "\"pairs\": {}, \"malloc\": \"{}\"}}\n",
        flavour, threads, batch, eh::agents::kPrecisionNames.ToString(precision), t.median_ms,
        t.min_ms, t.median_cpu_ms, pairs, malloc_setting);
  } catch (const c10::Error& e) {
    fmt::print(stderr, "bench_sac_update: libtorch: {}\n", e.what_without_backtrace());
    return 1;
  }
  return 0;
}
