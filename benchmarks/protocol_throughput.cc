// Protocol agent throughput: act + observe round trips with 9x84x84 pixel observations, as the
// runner drives them (act on o_t, observe o_t -> o_{t+1}), for the Python random agent over the
// protocol and for the built-in random agent in-process. The bar: >= 5 000 steps/s, so
// a protocol agent is never the bottleneck (the environment renders far fewer frames per second).
// The environment role too: step round trips (action out, timestep with a 9x84x84 observation
// back) with the numpy point-reach test environment, beside an in-process arcade game stepping
// with observations of the same size.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <algorithm>
#include <cstdlib>
#include <string>

#include "agents/external/external_agent.h"
#include "agents/random/random_agent.h"
#include "suites/external/external_env.h"
#include "suites/registry.h"

namespace {

using eh::agents::Agent;
using eh::agents::AgentContext;
using eh::agents::Mode;

AgentContext PixelContext() {
  AgentContext ctx;
  ctx.env.task = "bench/pixels";
  ctx.env.observation.has_pixels = true;
  ctx.env.observation.channels = 9;
  ctx.env.observation.height = ctx.env.observation.width = 84;
  ctx.env.action.type = eh::categories::ActionType::kContinuous;
  ctx.env.action.dim = 6;
  ctx.env.action.low.assign(6, -1.0);
  ctx.env.action.high.assign(6, 1.0);
  ctx.seed = 1;
  return ctx;
}

// Steps the agent as the runner does; one iteration = one environment step's agent traffic.
void Drive(benchmark::State& state, Agent& agent) {
  eh::suites::Observation obs[2];
  for (int k = 0; k < 2; ++k) obs[k].pixels.assign(9 * 84 * 84, static_cast<uint8_t>(k + 1));
  if (!agent.BeginEpisode(3, Mode::kExplore)) {
    state.SkipWithError("BeginEpisode failed");
    return;
  }
  eh::suites::Action a;
  int cur = 0;
  for (auto _ : state) {
    // Make every observation distinct, as rendered frames are.
    obs[1 - cur].pixels[static_cast<size_t>(state.iterations()) % obs[0].pixels.size()] ^= 1;
    if (auto st = agent.Act(obs[cur], Mode::kExplore, &a); !st) {
      state.SkipWithError(st.error().message.c_str());
      return;
    }
    const eh::agents::Transition t{obs[cur], a, 0.5, 1.0, false, obs[1 - cur]};
    if (auto st = agent.Observe(t); !st) {
      state.SkipWithError(st.error().message.c_str());
      return;
    }
    cur = 1 - cur;
  }
  state.SetItemsProcessed(state.iterations());
  // Rates over wall-clock time (UseRealTime): the child's CPU time is not the benchmark
  // thread's, so a CPU-time rate would flatter the protocol.
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_InProcessRandom(benchmark::State& state) {
  auto agent = eh::agents::MakeRandomAgent(PixelContext());
  if (!agent) {
    state.SkipWithError(agent.error().message.c_str());
    return;
  }
  Drive(state, **agent);
}
BENCHMARK(BM_InProcessRandom)->Unit(benchmark::kMicrosecond)->UseRealTime();

// CPU seconds (user + system) of this process's reaped children.
double ChildrenCpuUs() {
  rusage r{};
  getrusage(RUSAGE_CHILDREN, &r);
  return 1e6 * static_cast<double>(r.ru_utime.tv_sec + r.ru_stime.tv_sec) +
         static_cast<double>(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
}

// Steps `env` as the runner does (reset at episode ends); one iteration = one step.
void DriveEnvironment(benchmark::State& state, eh::suites::Environment& env) {
  eh::suites::TimeStep ts;
  eh::suites::Action a;
  a.discrete = 1;
  uint64_t seed = 0;
  if (!env.Reset(seed, &ts)) {
    state.SkipWithError("Reset failed");
    return;
  }
  for (auto _ : state) {
    if (ts.last()) {
      if (auto st = env.Reset(++seed, &ts); !st) {
        state.SkipWithError(st.error().message.c_str());
        return;
      }
    }
    a.discrete = static_cast<int>(state.iterations() % 5);
    if (auto st = env.Step(a, &ts); !st) {
      state.SkipWithError(st.error().message.c_str());
      return;
    }
    benchmark::DoNotOptimize(ts.observation.pixels.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

eh::suites::EnvOptions PixelOptions() {
  eh::suites::EnvOptions o;
  o.pixels = true;
  o.state = false;
  o.render.width = o.render.height = 84;
  o.frame_stack = 3;
  return o;
}

void BM_InProcessArcadeEnvironment(benchmark::State& state) {
  auto env = eh::suites::MakeEnvironment("arcade/breakout", PixelOptions());
  if (!env) {
    state.SkipWithError(env.error().message.c_str());
    return;
  }
  DriveEnvironment(state, **env);
}
BENCHMARK(BM_InProcessArcadeEnvironment)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_ProtocolPythonEnvironment(benchmark::State& state) {
  const char* python = std::getenv("EVALHARNESS_BENCH_PYTHON");
  eh::suites::ExternalEnvSpec spec;
  spec.task = "bench/point-reach";
  spec.command = std::string(python && *python ? python : "/usr/bin/python3") + " " +
                 EVALHARNESS_SOURCE_DIR + "/tests/e2e/envs/point_reach_env.py --discrete";
  const double before = ChildrenCpuUs();
  auto env = eh::suites::MakeExternalEnvironment(spec, PixelOptions());
  if (!env) {
    state.SkipWithError(env.error().message.c_str());
    return;
  }
  DriveEnvironment(state, **env);
  env->reset();  // the child exits and is reaped: its CPU time joins RUSAGE_CHILDREN
  // The environment's CPU per step (start-up and its numpy rendering included).
  state.counters["child_cpu_us_per_step"] =
      (ChildrenCpuUs() - before) / static_cast<double>(std::max<int64_t>(state.iterations(), 1));
}
BENCHMARK(BM_ProtocolPythonEnvironment)->Unit(benchmark::kMicrosecond)->MinTime(2.0)->UseRealTime();

void BM_ProtocolPythonRandom(benchmark::State& state) {
  eh::agents::ExternalAgentSpec spec;
  spec.name = "py-random";
  const char* python = std::getenv("EVALHARNESS_BENCH_PYTHON");
  // The example imports the client package: the source tree's copy, unless one is installed
  // in the chosen interpreter (an existing PYTHONPATH is kept).
  setenv("PYTHONPATH", EVALHARNESS_SOURCE_DIR "/clients/python", /*overwrite=*/0);
  spec.command = std::string(python && *python ? python : "/usr/bin/python3") + " " +
                 EVALHARNESS_SOURCE_DIR + "/clients/python/examples/random_agent.py";
  rusage before{};
  getrusage(RUSAGE_CHILDREN, &before);
  auto agent = eh::agents::MakeProtocolAgent(spec, PixelContext());
  if (!agent) {
    state.SkipWithError(agent.error().message.c_str());
    return;
  }
  Drive(state, **agent);
  agent->reset();  // the child exits and is reaped: its CPU time joins RUSAGE_CHILDREN
  rusage after{};
  getrusage(RUSAGE_CHILDREN, &after);
  auto us = [](const rusage& r) {
    return 1e6 * static_cast<double>(r.ru_utime.tv_sec + r.ru_stime.tv_sec) +
           static_cast<double>(r.ru_utime.tv_usec + r.ru_stime.tv_usec);
  };
  // The agent's CPU per step (start-up included): on a loaded machine wall time mostly measures
  // waiting for a core, while harness CPU + child CPU per step bounds an idle machine's rate.
  state.counters["child_cpu_us_per_step"] =
      (us(after) - us(before)) / static_cast<double>(std::max<int64_t>(state.iterations(), 1));
}
BENCHMARK(BM_ProtocolPythonRandom)->Unit(benchmark::kMicrosecond)->MinTime(2.0)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
