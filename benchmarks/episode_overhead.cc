// The harness's per-episode cost against the episodes themselves, in one run: the random agent
// on arcade/breakout in state mode (about 10 env steps, 0.1 ms an episode), stored in a file
// database exactly as `run-cell` stores it. `episode_s` is the sum of the episodes' own wall
// times (the physical limit: the game and the agent), `overhead_s` everything else (opening
// and claiming the run, scheduling, the journal write per episode, the batched SQLite commits,
// the heartbeat); the target is overhead ≤ episode time, and a per-episode overhead that stays
// flat from 1 000 to 100 000 episodes.
//   build/benchmarks/bench_episode_overhead --benchmark_repetitions=3
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "categories/category.h"
#include "harness/run/plan.h"
#include "harness/run/runner.h"
#include "results_db/database.h"
#include "suites/builtin_tasks.h"

namespace {

using eh::harness::RunConfig;

// One random-agent breakout run whose budget gives about `episodes` train episodes.
RunConfig BreakoutRun(int64_t episodes) {
  eh::harness::PlanRequest r;
  r.category = "C1";
  r.suite = "arcade";
  r.tasks = {"arcade/breakout"};
  r.agents = {"random"};
  r.observation = eh::suites::ObservationMode::kState;
  r.seeds = 1;
  r.steps = episodes * 10;  // random breakout: about 10 env steps an episode
  r.eval_every = 0;
  r.eval_episodes = 1;
  auto plan = eh::harness::MakePlan(
      *eh::categories::CategorySet::Builtin(eh::suites::BuiltinTaskTable()), r);
  if (!plan) std::abort();
  return plan->runs.at(0);
}

void BM_EpisodeOverhead(benchmark::State& state) {
  const RunConfig config = BreakoutRun(state.range(0));
  double total_s = 0, episode_s = 0;
  int64_t episodes = 0;
  for (auto _ : state) {
    state.PauseTiming();
    char tmpl[] = "/tmp/eh_bench_overhead_XXXXXX";
    if (!mkdtemp(tmpl)) std::abort();
    const std::string path = std::string(tmpl) + "/b.db";
    int64_t id = 0;
    {
      auto db = eh::db::Database::Open(path);
      if (!db) std::abort();
      auto reg = eh::harness::RegisterRun(*db, config);
      if (!reg) std::abort();
      id = *reg;
    }
    double played = 0;
    int64_t n = 0;
    std::string failure;
    state.ResumeTiming();
    const auto start = std::chrono::steady_clock::now();
    auto out = eh::harness::ExecuteRun(path, id, {eh::harness::HostName(), getpid(), "{}"},
                                       eh::harness::ExecuteOptions{}, &failure,
                                       [&](const eh::db::EpisodeRecord& e) {
                                         played += e.wall_s;
                                         ++n;
                                       });
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.PauseTiming();
    if (!out || *out != eh::harness::RunOutcome::kCompleted) std::abort();
    total_s += s, episode_s += played, episodes += n;
    std::filesystem::remove_all(tmpl);
    state.ResumeTiming();
  }
  const double overhead_s = total_s - episode_s;
  state.counters["episodes"] = static_cast<double>(episodes) / state.iterations();
  state.counters["episode_us"] = 1e6 * episode_s / static_cast<double>(episodes);
  state.counters["overhead_us"] = 1e6 * overhead_s / static_cast<double>(episodes);
  state.counters["overhead/episode"] = overhead_s / episode_s;
}
BENCHMARK(BM_EpisodeOverhead)
    ->Arg(1'000)
    ->Arg(10'000)
    ->Arg(100'000)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
