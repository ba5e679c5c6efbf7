// Times a learner's checkpoint at the size of a pixel run (its replay buffer full of 9×84×84
// observations, the paper's networks and Adam moments) against the disk's own speed: the same
// number of bytes written and fsync'ed in one piece, in the same run. Restoring is timed too.
//   bench_checkpoint [--agent sac|baseline|der] [--steps N] [--reps N] [--dir DIR]
// --steps is agent steps stored (default 12 500: 100k env steps of cartpole at action repeat 8).
#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "agents/learners/der/der_agent.h"
#include "agents/learners/sac/sac_agent.h"
#include "bench_common.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace agents = eh::agents;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The disk's speed for one file of `bytes`: write in 1 MiB pieces, fsync, close.
double RawWrite(const std::string& path, size_t bytes) {
  std::vector<char> chunk(size_t{1} << 20, 'x');
  const auto start = Clock::now();
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return -1;
  for (size_t done = 0; done < bytes;) {
    const size_t n = std::min(chunk.size(), bytes - done);
    if (::write(fd, chunk.data(), n) != static_cast<ssize_t>(n)) break;
    done += n;
  }
  ::fsync(fd);
  ::close(fd);
  return Seconds(start);
}

eh::Result<std::unique_ptr<agents::Agent>> Make(const std::string& name,
                                                const agents::AgentContext& ctx) {
  if (name == "der") return agents::MakeDerAgent(ctx, agents::DerFlavour::kDer);
  auto flavour = agents::kSacFlavourNames.Parse(name);
  if (!flavour) return tl::unexpected(flavour.error());
  return agents::MakeSacAgent(ctx, *flavour);
}

// The context of a pixel run of `agent` (der: discrete, else cartpole's continuous action)
// that stores `steps` agent steps and never updates.
agents::AgentContext Context(const std::string& agent, int64_t steps) {
  const bool discrete = agent == "der";
  agents::AgentContext ctx;
  ctx.env.task = discrete ? "bench/discrete" : "dmc/cartpole-swingup";
  ctx.env.observation.has_pixels = true;
  ctx.env.observation.frame_stack = 3;
  ctx.env.observation.channels = 9;
  ctx.env.observation.height = ctx.env.observation.width = 84;
  ctx.env.action_repeat = discrete ? 4 : 8;
  ctx.env.max_env_steps = discrete ? 108000 : 1000;
  if (discrete) {
    ctx.env.action.type = eh::categories::ActionType::kDiscrete;
    ctx.env.action.num_actions = 4;
  } else {
    ctx.env.action.type = eh::categories::ActionType::kContinuous;
    ctx.env.action.dim = 1;
    ctx.env.action.low = {-1};
    ctx.env.action.high = {1};
  }
  ctx.augmentation = eh::categories::Augmentation::kNone;
  ctx.budget_steps = steps * ctx.env.action_repeat;
  ctx.run_key = "bench:0";
  // No update: the bench measures the state a run has, not training.
  ctx.config = {{"init_steps", steps + 10}};
  return ctx;
}

// Plays `steps` agent steps of random frames into `a`'s replay, in episodes of the task's length.
eh::Status Fill(agents::Agent& a, const agents::AgentContext& ctx, int64_t steps) {
  std::mt19937_64 rng(1);
  eh::suites::Observation obs, next;
  obs.pixels.resize(9 * 84 * 84);
  next.pixels.resize(obs.pixels.size());
  eh::suites::Action act;
  const int64_t per_episode = std::max(1, ctx.env.max_env_steps / ctx.env.action_repeat);
  for (int64_t t = 0; t < steps; ++t) {
    if (t % per_episode == 0)
      (void)a.BeginEpisode(static_cast<uint64_t>(t), agents::Mode::kExplore);
    for (auto& p : next.pixels) p = static_cast<uint8_t>(rng());
    (void)a.Act(obs, agents::Mode::kExplore, &act);
    const bool last = (t + 1) % per_episode == 0;
    auto st = a.Observe(agents::Transition{obs, act, 0.5, 1.0, last, next});
    if (!st) return st;
    std::swap(obs, next);
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  const char* malloc_setting = eh::bench::TuneAllocatorAsEvalharness();
  std::string agent = "sac", dir = std::filesystem::temp_directory_path().string();
  int64_t steps = 12500;
  int reps = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--agent") {
      agent = v;
    } else if (k == "--steps") {
      steps = std::atoll(v.c_str());
    } else if (k == "--reps") {
      reps = std::atoi(v.c_str());
    } else if (k == "--dir") {
      dir = v;
    } else {
      fmt::print(stderr,
                 "usage: bench_checkpoint [--agent sac|baseline|der] [--steps N] "
                 "[--reps N] [--dir DIR]\n");
      return 2;
    }
  }
  const agents::AgentContext ctx = Context(agent, steps);
  auto made = Make(agent, ctx);
  if (!made) {
    fmt::print(stderr, "bench_checkpoint: {}\n", made.error().message);
    return 2;
  }
  agents::Agent& a = **made;
  auto* cp = dynamic_cast<agents::Checkpointing*>(&a);
  if (auto st = Fill(a, ctx, steps); !st) {
    fmt::print(stderr, "bench_checkpoint: {}\n", st.error().message);
    return 1;
  }
  const std::string path = dir + "/bench-checkpoint";
  std::vector<double> save_s, raw_s, restore_s;
  int64_t bytes = 0;
  for (int r = 0; r < reps; ++r) {
    const auto start = Clock::now();
    auto saved = cp->Checkpoint(path);
    save_s.push_back(Seconds(start));
    if (!saved) {
      fmt::print(stderr, "bench_checkpoint: {}\n", saved.error().message);
      return 1;
    }
    bytes = static_cast<int64_t>(std::filesystem::file_size(path));
    raw_s.push_back(RawWrite(path + ".raw", static_cast<size_t>(bytes)));
    auto fresh = Make(agent, ctx);
    const auto restore_start = Clock::now();
    auto restored = dynamic_cast<agents::Checkpointing*>(fresh->get())->Restore(path);
    restore_s.push_back(Seconds(restore_start));
    if (!restored) {
      fmt::print(stderr, "bench_checkpoint: {}\n", restored.error().message);
      return 1;
    }
  }
  std::filesystem::remove(path);
  std::filesystem::remove(path + ".raw");
  const double save = Median(save_s), raw = Median(raw_s);
  fmt::print("agent {}: {} agent steps stored, checkpoint {:.1f} MB (malloc: {})\n", agent, steps,
             bytes / 1e6, malloc_setting);
  fmt::print("  write (serialise, checksum, write, fsync): median {:.2f} s of {}\n", save, reps);
  fmt::print("  the disk alone (same bytes, write + fsync): median {:.2f} s -> ratio {:.2f}\n", raw,
             save / raw);
  fmt::print("  restore (read, check, load): median {:.2f} s\n", Median(restore_s));
  return 0;
}
